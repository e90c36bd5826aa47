<?xml version="1.0" encoding="UTF-8"?>
<!-- highway3: straight 3-lane highway, 3 km, driving east along the x axis (y = 0 is the median). -->
<nodes>
  <node id="hw_start" x="0" y="0"/>
  <node id="hw_end" x="3000" y="0"/>
</nodes>
