<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicles sorted by depart time (SUMO reads route files in order). -->
<routes>
    <!-- The stopped car: the paper's Table 1 IDM (a_max 2 m/s^2, b_safe 4 m/s^2, b_max
         8 m/s^2, v_desired 29.17 m/s), 5 m long, 1.8 m wide, no lane changes. -->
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
    <route id="main" edges="approach curve exit"/>
    <!-- ego front at s = 100 on lane 0, 25 m/s -->
    <vehicle id="ego" type="ego" route="main" depart="0" departLane="0" departPos="100"
             departSpeed="25"/>
    <!-- the stopped car: front 120 m into the curve on lane 0 (35 degrees round it),
         a stop for the whole episode -->
    <vehicle id="stopped" type="idm" depart="0" departLane="0" departPos="120"
             departSpeed="0" color="0.5,0.5,0.5">
        <route edges="curve exit"/>
        <stop lane="curve_0" endPos="120" duration="1000000"/>
    </vehicle>
</routes>
