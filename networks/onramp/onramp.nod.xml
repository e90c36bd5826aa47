<?xml version="1.0" encoding="UTF-8"?>
<!-- onramp: 2-lane highway along the x axis; a 1-lane ramp joins from the south at x = 800 and
     becomes an acceleration lane that ends at x = 1100. -->
<nodes>
  <node id="or_start" x="0" y="0"/>
  <node id="or_ramp_start" x="300" y="-78"/>
  <node id="or_merge_start" x="800" y="0"/>
  <node id="or_merge_end" x="1100" y="0"/>
  <node id="or_end" x="2500" y="0"/>
</nodes>
