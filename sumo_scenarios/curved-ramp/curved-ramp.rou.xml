<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicles sorted by depart time (SUMO reads route files in order). Types as in
     highway-ramp (the paper's Table 1). -->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <vType id="idm" vClass="passenger" length="5" width="1.8" minGap="2"
           carFollowModel="IDM" accel="2" decel="4" emergencyDecel="8" delta="4"
           maxSpeed="29.17" speedFactor="1" speedDev="0"
           laneChangeModel="LC2013" lcStrategic="-1" lcCooperative="0" lcSpeedGain="0"
           lcKeepRight="0" color="0,0,1"/>
    <vType id="ego" vClass="passenger" length="5" width="1.8" minGap="2"
           carFollowModel="IDM" accel="10" decel="10" emergencyDecel="10" delta="4"
           maxSpeed="40" speedFactor="1" speedDev="0" color="1,0,0"/>
    <route id="main" edges="approach_1 approach_2 merge_zone onward mainline"/>
    <route id="from_ramp" edges="slip_2 merge_zone onward mainline"/>
    <!-- ego front at s = 193.05 m (108 m before the merge point s = 301.05, the centre of
         junction M): 3 m behind the merger, as in highway-ramp -->
    <vehicle id="ego" type="ego" route="main" depart="0" departLane="0" departPos="193.05"
             departSpeed="20"/>
    <!-- merger front at s = 196.05 m: 105.00 m of driving to the merge point -->
    <vehicle id="merger" type="idm" route="from_ramp" depart="0" departLane="0"
             departPos="14.02" departSpeed="20"/>
</routes>
