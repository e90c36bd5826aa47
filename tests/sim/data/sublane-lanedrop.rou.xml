<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicles for tests/sim/sublane_test.cpp on networks/lanedrop (ld3: 3 lanes, the rightmost,
     lane 0, ends at x = 1496). No flows: each test adds its own vehicles. Default lateral
     behaviour (maxSpeedLat 1 m/s, latAlignment center, minGapLat 0.6 m). -->
<routes>
    <vType id="car" length="4.5" width="1.8" minGap="2.5" accel="2.6" decel="4.5" emergencyDecel="9"
           sigma="0" speedFactor="1" speedDev="0" maxSpeed="30"/>
    <vType id="slow_truck" vClass="truck" length="12" width="2.5" minGap="3" accel="1.0" decel="3.5"
           emergencyDecel="7" sigma="0" speedFactor="1" speedDev="0" maxSpeed="20"/>
    <vType id="ego" length="4.5" width="1.8" minGap="2.5" accel="2.6" decel="4.5" emergencyDecel="9"
           sigma="0" speedFactor="1" speedDev="0" maxSpeed="40"/>
    <route id="r" edges="ld3 ld2"/>
</routes>
