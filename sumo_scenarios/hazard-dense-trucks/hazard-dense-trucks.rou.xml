<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicles sorted by depart time (SUMO reads route files in order). The traffic on
     lane 0 is generated at episode start from scenario.toml [traffic]
     (raqmdp/cosim/traffic.py) into a copy of this file: vehicles of the
     vTypeDistribution "traffic" on route "main". -->
<routes>
    <!-- Traffic: 40 % trucks, 60 % cars, every one the paper's Table 1 IDM limits
         (accel 2 m/s^2 for cars, 1 m/s^2 for trucks; decel 4, emergencyDecel 8 m/s^2;
         delta 4) and no lane changes (lcStrategic -1, every other eagerness 0), so the
         lanes beside the ego stay as placed and only the ego moves between lanes.
         Trucks: 12 m long, 2.55 m wide (the EU maximum width), at most 22.22 m/s
         (80 km/h, the trucks' limit on a motorway). Cars: 5 m x 1.8 m, at most 27.78 m/s
         (100 km/h) with speedFactor normc(1, 0.05, 0.9, 1.1) of the lane limit 33.33 m/s,
         capped by maxSpeed; SUMO draws the type and the factor from the episode's seed. -->
    <vTypeDistribution id="traffic">
        <vType id="truck" vClass="truck" length="12" width="2.55" minGap="2.5"
               carFollowModel="IDM" accel="1" decel="4" emergencyDecel="8" delta="4"
               maxSpeed="22.22" speedFactor="1" speedDev="0"
               laneChangeModel="LC2013" lcStrategic="-1" lcCooperative="0" lcSpeedGain="0"
               lcKeepRight="0" probability="0.4" color="0.8,0.8,0"/>
        <vType id="car" vClass="passenger" length="5" width="1.8" minGap="2"
               carFollowModel="IDM" accel="2" decel="4" emergencyDecel="8" delta="4"
               maxSpeed="27.78" speedFactor="normc(1,0.05,0.9,1.1)"
               laneChangeModel="LC2013" lcStrategic="-1" lcCooperative="0" lcSpeedGain="0"
               lcKeepRight="0" probability="0.6" color="0.2,0.6,0.8"/>
    </vTypeDistribution>
    <!-- The broken-down car: Table 1 IDM, 5 m x 1.8 m, held by a stop. -->
    <vType id="idm" vClass="passenger" length="5" width="1.8" minGap="2"
           carFollowModel="IDM" accel="2" decel="4" emergencyDecel="8" delta="4"
           maxSpeed="29.17" speedFactor="1" speedDev="0"
           laneChangeModel="LC2013" lcStrategic="-1" lcCooperative="0" lcSpeedGain="0"
           lcKeepRight="0" color="0,0,1"/>
    <!-- The ego is commanded by the testbed every step (speed mode 32, lane change mode 0);
         its limits here are only wide enough not to clip the commands (m/s^2, m/s). -->
    <vType id="ego" vClass="passenger" length="5" width="1.8" minGap="2"
           carFollowModel="IDM" accel="10" decel="10" emergencyDecel="10" delta="4"
           maxSpeed="40" speedFactor="1" speedDev="0" color="1,0,0"/>
    <route id="main" edges="main"/>
    <!-- The slow lead truck on the ego's lane: the traffic's truck type held at 18 m/s
         (maxSpeed 18 m/s = 65 km/h: a heavy truck on a grade), no lane changes. -->
    <vType id="slowTruck" vClass="truck" length="12" width="2.55" minGap="2.5"
           carFollowModel="IDM" accel="1" decel="4" emergencyDecel="8" delta="4"
           maxSpeed="18" speedFactor="1" speedDev="0"
           laneChangeModel="LC2013" lcStrategic="-1" lcCooperative="0" lcSpeedGain="0"
           lcKeepRight="0" color="0.9,0.5,0"/>
    <!-- the slow truck, first in the file so that SUMO inserts it before the ego: front at
         x = 135 (its rear 23 m ahead of the ego's front), 18 m/s -->
    <vehicle id="lead" type="slowTruck" route="main" depart="0" departLane="1"
             departPos="135" departSpeed="18"/>
    <!-- ego front at x = 100 on the middle lane, 18 m/s: following the truck -->
    <vehicle id="ego" type="ego" route="main" depart="0" departLane="1" departPos="100"
             departSpeed="18"/>
    <!-- the broken-down car: front at x = 185 on the left lane 2, beyond the truck, in its
         shadow (README.md); a stop for the whole episode -->
    <vehicle id="obstacle" type="idm" route="main" depart="0" departLane="2"
             departPos="185" departSpeed="0" color="0.5,0.5,0.5">
        <stop lane="main_2" endPos="185" duration="1000000"/>
    </vehicle>
</routes>
