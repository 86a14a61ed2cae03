<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicles sorted by depart time (SUMO reads route files in order). -->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <!-- Every non-ego vehicle: the paper's Table 1 (IDM, a_max 2, b_safe 4, b_max 8,
         v_desired 29.17 m/s), 5 m long, no lane changes. -->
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
    <route id="main" edges="main_in main_out"/>
    <route id="from_ramp" edges="ramp main_out"/>
    <!-- ego front at road x = 192: 3 m behind the merger's projected coordinate 195 -->
    <vehicle id="ego" type="ego" route="main" depart="0" departLane="0" departPos="192"
             departSpeed="20"/>
    <!-- merger front at ramp position 12.54 m: 105.00 m of driving to the merge point x = 300 -->
    <vehicle id="merger" type="idm" route="from_ramp" depart="0" departLane="0"
             departPos="12.54" departSpeed="20"/>
</routes>
