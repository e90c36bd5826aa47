<?xml version="1.0" encoding="UTF-8"?>
<!-- lanedrop: 3 lanes for 1.5 km, then 2 lanes for 1.5 km; the rightmost lane ends at x = 1500. -->
<nodes>
  <node id="ld_start" x="0" y="0"/>
  <node id="ld_drop" x="1500" y="0"/>
  <node id="ld_end" x="3000" y="0"/>
</nodes>
