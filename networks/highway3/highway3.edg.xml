<?xml version="1.0" encoding="UTF-8"?>
<!-- highway3: one 3-lane edge, 3.5 m lanes, 33.33 m/s (120 km/h). Lane 0 is the rightmost. -->
<edges>
  <edge id="hw" from="hw_start" to="hw_end" numLanes="3" speed="33.33" width="3.5"/>
</edges>
