<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicles sorted by depart time (SUMO reads route files in order). The traffic on
     lanes 0 and 2 is generated at episode start from scenario.toml [traffic]
     (raqmdp/cosim/traffic.py) into a copy of this file; it uses vType "idm" and route
     "main" below. -->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <!-- Every non-ego vehicle: the paper's Table 1 (IDM, a_max 2, b_safe 4, b_max 8,
         v_desired 29.17 m/s), 5 m long, no lane changes (lcStrategic -1, every other
         eagerness 0): traffic never moves into the ego's lane. -->
    <vType id="idm" vClass="passenger" length="5" width="1.8" minGap="2"
           carFollowModel="IDM" accel="2" decel="4" emergencyDecel="8" delta="4"
           maxSpeed="29.17" speedFactor="1" speedDev="0"
           laneChangeModel="LC2013" lcStrategic="-1" lcCooperative="0" lcSpeedGain="0"
           lcKeepRight="0" color="0,0,1"/>
    <!-- The ego is commanded by the testbed every step (speed mode 32, lane change mode 0);
         its limits here are only wide enough not to clip the commands. -->
    <vType id="ego" vClass="passenger" length="5" width="1.8" minGap="2"
           carFollowModel="IDM" accel="10" decel="10" emergencyDecel="10" delta="4"
           maxSpeed="40" speedFactor="1" speedDev="0" color="1,0,0"/>
    <route id="main" edges="main"/>
    <!-- ego front bumper at x = 100 on the middle lane, at the desired speed -->
    <vehicle id="ego" type="ego" route="main" depart="0" departLane="1" departPos="100"
             departSpeed="29.17"/>
    <!-- stationary object: front at x = 505, rear at 500 = 400 m ahead of the ego's front,
         on the middle lane; stopped on the lane for the whole episode -->
    <vehicle id="obstacle" type="idm" route="main" depart="0" departLane="1"
             departPos="505" departSpeed="0" color="0.5,0.5,0.5">
        <stop lane="main_1" endPos="505" duration="1000000"/>
    </vehicle>
</routes>
