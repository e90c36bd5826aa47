<?xml version="1.0" encoding="UTF-8"?>
<!-- onramp: the ramp feeds only the acceleration lane (merge lane 0), which has no successor. -->
<connections>
  <connection from="hw_up" to="merge" fromLane="0" toLane="1"/>
  <connection from="hw_up" to="merge" fromLane="1" toLane="2"/>
  <connection from="ramp" to="merge" fromLane="0" toLane="0"/>
  <connection from="merge" to="hw_down" fromLane="1" toLane="0"/>
  <connection from="merge" to="hw_down" fromLane="2" toLane="1"/>
</connections>
