<?xml version="1.0" encoding="UTF-8"?>
<!-- lanedrop: ld3 lane 0 (rightmost) has no successor: vehicles must change lanes before x = 1500. -->
<connections>
  <connection from="ld3" to="ld2" fromLane="1" toLane="0"/>
  <connection from="ld3" to="ld2" fromLane="2" toLane="1"/>
</connections>
