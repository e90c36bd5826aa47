<?xml version="1.0" encoding="UTF-8"?>
<!-- onramp dense background traffic (configs/sumo/onramp-dense.yaml): about 2900 veh/h on the
     2-lane highway and 360 veh/h from the ramp; onramp.rou.xml has 1800 and 300. The ego (ego_route) starts on the ramp and must merge before the acceleration lane
     ends at x = 1096. -->
<routes>
    <!-- Background vehicle mix (Krauss car following unless noted; LC2013 lane changing, SL2015 under
         the sublane model, option lateral-resolution, which mhgame runs by default). Desired
         speed = lane limit x speedFactor (sampled per vehicle from normc(mean, dev, min, max) with
         the seed given to SUMO). Lane limits here are 22.22 to 33.33 m/s. -->
    <vTypeDistribution id="mix">
        <vType id="car_normal" probability="0.45" vClass="passenger" length="4.5" width="1.8" minGap="2.5"
               accel="2.6" decel="4.5" emergencyDecel="9" sigma="0.5" tau="1.0" maxSpeed="33.33"
               speedFactor="normc(0.92,0.05,0.80,1.00)" lcAssertive="1.0" lcCooperative="1.0" lcSpeedGain="1.0"/>
        <vType id="car_calm" probability="0.20" vClass="passenger" length="4.3" width="1.75" minGap="3.0"
               accel="2.0" decel="4.0" emergencyDecel="9" sigma="0.2" tau="1.4" maxSpeed="33.33"
               speedFactor="normc(0.80,0.05,0.65,0.95)" lcAssertive="0.7" lcCooperative="1.0" lcSpeedGain="0.5"/>
        <vType id="car_aggressive" probability="0.15" vClass="passenger" length="4.7" width="1.85" minGap="2.0"
               accel="3.5" decel="5.0" emergencyDecel="9" sigma="0.3" tau="0.8" maxSpeed="33.33"
               speedFactor="normc(0.98,0.02,0.92,1.00)" lcAssertive="2.0" lcCooperative="0.3" lcSpeedGain="2.0"/>
        <vType id="car_idm" probability="0.10" vClass="passenger" length="4.6" width="1.8" minGap="2.5"
               carFollowModel="IDM" accel="2.0" decel="3.0" emergencyDecel="9" sigma="0" tau="1.2" maxSpeed="33.33"
               speedFactor="normc(0.90,0.05,0.75,1.00)" lcAssertive="1.2" lcCooperative="0.7"/>
        <vType id="truck" probability="0.10" vClass="truck" length="12.0" width="2.5" minGap="3.0"
               accel="1.0" decel="3.5" emergencyDecel="7" sigma="0.1" tau="1.5" maxSpeed="25.0"
               speedFactor="normc(0.75,0.02,0.70,0.80)" lcAssertive="0.5" lcCooperative="1.0" lcSpeedGain="0.3"/>
    </vTypeDistribution>
    <!-- The controlled vehicle. The co-simulator adds it with Vehicle::add(id, "ego_route", "ego")
         and then commands it with moveToXY; sigma 0 and speedDev 0 (SUMO's default speedDev is 0.1)
         so that SUMO's own driving before the first command has desired speed = lane limit. -->
    <vType id="ego" vClass="passenger" length="4.5" width="1.8" minGap="2.5" accel="2.6" decel="4.5"
           emergencyDecel="9" sigma="0" maxSpeed="40" speedFactor="1" speedDev="0" color="1,0,0"/>

    <route id="r_main" edges="hw_up merge hw_down"/>
    <route id="r_down" edges="hw_down"/>
    <route id="r_ramp" edges="ramp merge hw_down"/>
    <route id="ego_route" edges="ramp merge hw_down"/>
    <flow id="prefill_up" type="mix" route="r_main" begin="0" end="1" number="18"
          departPos="random_free" departLane="random" departSpeed="max"/>
    <flow id="prefill_down" type="mix" route="r_down" begin="0" end="1" number="30"
          departPos="random_free" departLane="random" departSpeed="max"/>
    <flow id="main" type="mix" route="r_main" begin="0" end="7200" probability="0.8"
          departPos="base" departLane="random" departSpeed="max"/>
    <flow id="ramp" type="mix" route="r_ramp" begin="0" end="7200" probability="0.1"
          departPos="base" departLane="0" departSpeed="max"/>
</routes>
