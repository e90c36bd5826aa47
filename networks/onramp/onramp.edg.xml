<?xml version="1.0" encoding="UTF-8"?>
<!-- onramp: hw_up (2 lanes) and ramp (1 lane) feed merge (3 lanes, lane 0 = acceleration lane),
     which continues as hw_down (2 lanes). -->
<edges>
  <edge id="hw_up" from="or_start" to="or_merge_start" numLanes="2" speed="33.33" width="3.5"/>
  <edge id="ramp" from="or_ramp_start" to="or_merge_start" numLanes="1" speed="22.22" width="3.5"
        shape="300.00,-78.00 500.00,-36.00 650.00,-14.00 800.00,-7.00"/>
  <edge id="merge" from="or_merge_start" to="or_merge_end" numLanes="3" speed="33.33" width="3.5"/>
  <edge id="hw_down" from="or_merge_end" to="or_end" numLanes="2" speed="33.33" width="3.5"/>
</edges>
