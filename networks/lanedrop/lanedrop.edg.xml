<?xml version="1.0" encoding="UTF-8"?>
<!-- lanedrop: lanes are spread to the right of y = 0, so the two left lanes continue straight. -->
<edges>
  <edge id="ld3" from="ld_start" to="ld_drop" numLanes="3" speed="33.33" width="3.5"/>
  <edge id="ld2" from="ld_drop" to="ld_end" numLanes="2" speed="33.33" width="3.5"/>
</edges>
