<?xml version="1.0" encoding="UTF-8"?>
<!-- curved: road-frame test network. A 200 m straight approach heading east, a left quarter circle
     (radius 250 m), a right quarter circle (radius 250 m), and a 200 m straight exit heading east. -->
<nodes>
  <node id="cv_start" x="-200" y="0"/>
  <node id="cv_arc1_start" x="0" y="0"/>
  <node id="cv_arc_mid" x="250" y="250"/>
  <node id="cv_arc2_end" x="500" y="500"/>
  <node id="cv_end" x="700" y="500"/>
</nodes>
