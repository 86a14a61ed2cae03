<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicles sorted by depart time (SUMO reads route files in order). -->
<routes>
    <!-- The lead truck: 12 m long, 2.5 m wide, IDM, at most 25 m/s; it changes lanes only
         where it must (lcStrategic 0.01: late), never for speed. -->
    <vType id="truck" vClass="truck" length="12" width="2.5" minGap="2"
           carFollowModel="IDM" accel="1" decel="4" emergencyDecel="8" delta="4"
           maxSpeed="25" speedFactor="1" speedDev="0" laneChangeModel="LC2013"
           lcStrategic="0.01" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"
           color="0.8,0.8,0"/>
    <!-- The stopped car and every other car: the paper's Table 1, no lane changes. -->
    <vType id="idm" vClass="passenger" length="5" width="1.8" minGap="2"
           carFollowModel="IDM" accel="2" decel="4" emergencyDecel="8" delta="4"
           maxSpeed="29.17" speedFactor="1" speedDev="0"
           laneChangeModel="LC2013" lcStrategic="-1" lcCooperative="0" lcSpeedGain="0"
           lcKeepRight="0" color="0,0,1"/>
    <vType id="ego" vClass="passenger" length="5" width="1.8" minGap="2"
           carFollowModel="IDM" accel="10" decel="10" emergencyDecel="10" delta="4"
           maxSpeed="40" speedFactor="1" speedDev="0" color="1,0,0"/>
    <route id="main" edges="approach hazard"/>
    <!-- ego front at s = 100, the truck's 50 m ahead, both at 25 m/s -->
    <vehicle id="ego" type="ego" route="main" depart="0" departLane="0" departPos="100"
             departSpeed="25"/>
    <vehicle id="truck" type="truck" route="main" depart="0" departLane="0" departPos="150"
             departSpeed="25"/>
    <!-- the stopped car: front at s = 525.1 (5 m into "hazard"), on lane 0 all along -->
    <vehicle id="stopped" type="idm" depart="0" departLane="0" departPos="5"
             departSpeed="0" color="0.5,0.5,0.5">
        <route edges="hazard"/>
        <stop lane="hazard_0" endPos="5" duration="1000000"/>
    </vehicle>
</routes>
