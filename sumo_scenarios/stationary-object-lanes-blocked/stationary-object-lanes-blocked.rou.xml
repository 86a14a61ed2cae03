<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicles sorted by depart time (SUMO reads route files in order). As
     stationary-object-lanes, plus a standing queue on each of lanes 0 and 2 beside the
     obstacle (front x = 425 .. 585, one vehicle every 8 m, each held by its own stop):
     both lanes next to the ego are blocked where it meets the object, so it must stop
     behind the object; a lane change there goes into a standing vehicle. Traffic from
     scenario.toml [traffic] (none by default) is added at episode start. -->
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
    <!-- the standing queues beside the obstacle, lane 0 then lane 2 -->
    <vehicle id="queue.0.0" type="idm" route="main" depart="0" departLane="0"
             departPos="425" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="425" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.1" type="idm" route="main" depart="0" departLane="0"
             departPos="433" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="433" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.2" type="idm" route="main" depart="0" departLane="0"
             departPos="441" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="441" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.3" type="idm" route="main" depart="0" departLane="0"
             departPos="449" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="449" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.4" type="idm" route="main" depart="0" departLane="0"
             departPos="457" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="457" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.5" type="idm" route="main" depart="0" departLane="0"
             departPos="465" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="465" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.6" type="idm" route="main" depart="0" departLane="0"
             departPos="473" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="473" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.7" type="idm" route="main" depart="0" departLane="0"
             departPos="481" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="481" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.8" type="idm" route="main" depart="0" departLane="0"
             departPos="489" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="489" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.9" type="idm" route="main" depart="0" departLane="0"
             departPos="497" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="497" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.10" type="idm" route="main" depart="0" departLane="0"
             departPos="505" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="505" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.11" type="idm" route="main" depart="0" departLane="0"
             departPos="513" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="513" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.12" type="idm" route="main" depart="0" departLane="0"
             departPos="521" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="521" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.13" type="idm" route="main" depart="0" departLane="0"
             departPos="529" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="529" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.14" type="idm" route="main" depart="0" departLane="0"
             departPos="537" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="537" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.15" type="idm" route="main" depart="0" departLane="0"
             departPos="545" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="545" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.16" type="idm" route="main" depart="0" departLane="0"
             departPos="553" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="553" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.17" type="idm" route="main" depart="0" departLane="0"
             departPos="561" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="561" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.18" type="idm" route="main" depart="0" departLane="0"
             departPos="569" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="569" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.19" type="idm" route="main" depart="0" departLane="0"
             departPos="577" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="577" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.0.20" type="idm" route="main" depart="0" departLane="0"
             departPos="585" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_0" endPos="585" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.0" type="idm" route="main" depart="0" departLane="2"
             departPos="425" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="425" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.1" type="idm" route="main" depart="0" departLane="2"
             departPos="433" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="433" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.2" type="idm" route="main" depart="0" departLane="2"
             departPos="441" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="441" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.3" type="idm" route="main" depart="0" departLane="2"
             departPos="449" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="449" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.4" type="idm" route="main" depart="0" departLane="2"
             departPos="457" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="457" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.5" type="idm" route="main" depart="0" departLane="2"
             departPos="465" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="465" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.6" type="idm" route="main" depart="0" departLane="2"
             departPos="473" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="473" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.7" type="idm" route="main" depart="0" departLane="2"
             departPos="481" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="481" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.8" type="idm" route="main" depart="0" departLane="2"
             departPos="489" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="489" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.9" type="idm" route="main" depart="0" departLane="2"
             departPos="497" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="497" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.10" type="idm" route="main" depart="0" departLane="2"
             departPos="505" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="505" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.11" type="idm" route="main" depart="0" departLane="2"
             departPos="513" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="513" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.12" type="idm" route="main" depart="0" departLane="2"
             departPos="521" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="521" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.13" type="idm" route="main" depart="0" departLane="2"
             departPos="529" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="529" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.14" type="idm" route="main" depart="0" departLane="2"
             departPos="537" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="537" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.15" type="idm" route="main" depart="0" departLane="2"
             departPos="545" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="545" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.16" type="idm" route="main" depart="0" departLane="2"
             departPos="553" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="553" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.17" type="idm" route="main" depart="0" departLane="2"
             departPos="561" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="561" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.18" type="idm" route="main" depart="0" departLane="2"
             departPos="569" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="569" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.19" type="idm" route="main" depart="0" departLane="2"
             departPos="577" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="577" duration="1000000"/>
    </vehicle>
    <vehicle id="queue.2.20" type="idm" route="main" depart="0" departLane="2"
             departPos="585" departSpeed="0" color="0.6,0.6,0.9">
        <stop lane="main_2" endPos="585" duration="1000000"/>
    </vehicle>
</routes>
