<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicles sorted by depart time (SUMO reads route files in order). The traffic is
     generated at episode start from scenario.toml [traffic] (raqmdp/cosim/traffic.py)
     into a copy of this file: vehicles of the vTypeDistribution "traffic" on route
     "main", on all three lanes. -->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <!-- Traffic: the paper's Table 1 IDM (a_max 2, b_safe 4, b_max 8, delta 4, 5 m long)
         with three desired speeds, two of them below the ego's v_desired (29.17 m/s), and
         a spread around each (speedFactor: mean 1, std 0.05, clipped to 0.9 .. 1.1, of the
         lane limit 33.33 m/s, capped by maxSpeed). SUMO draws the type and the speed
         factor of each vehicle from its own seed (the episode's sumo_seed). They change
         lanes with SUMO's LC2013 defaults (keep right, overtake slower vehicles), so they
         may move into the ego's lane. -->
    <vTypeDistribution id="traffic">
        <vType id="slow" vClass="passenger" length="5" width="1.8" minGap="2"
               carFollowModel="IDM" accel="2" decel="4" emergencyDecel="8" delta="4"
               maxSpeed="22.22" speedFactor="normc(1,0.05,0.9,1.1)"
               laneChangeModel="LC2013" probability="0.3" color="0.2,0.2,0.8"/>
        <vType id="medium" vClass="passenger" length="5" width="1.8" minGap="2"
               carFollowModel="IDM" accel="2" decel="4" emergencyDecel="8" delta="4"
               maxSpeed="26.39" speedFactor="normc(1,0.05,0.9,1.1)"
               laneChangeModel="LC2013" probability="0.5" color="0.2,0.6,0.8"/>
        <vType id="fast" vClass="passenger" length="5" width="1.8" minGap="2"
               carFollowModel="IDM" accel="2" decel="4" emergencyDecel="8" delta="4"
               maxSpeed="31.94" speedFactor="normc(1,0.05,0.9,1.1)"
               laneChangeModel="LC2013" probability="0.2" color="0.2,0.8,0.2"/>
    </vTypeDistribution>
    <!-- The ego is commanded by the testbed every step (speed mode 32, lane change mode 0);
         its limits here are only wide enough not to clip the commands. -->
    <vType id="ego" vClass="passenger" length="5" width="1.8" minGap="2"
           carFollowModel="IDM" accel="10" decel="10" emergencyDecel="10" delta="4"
           maxSpeed="40" speedFactor="1" speedDev="0" color="1,0,0"/>
    <route id="main" edges="main"/>
    <!-- ego front bumper at x = 200 on the middle lane, at the desired speed -->
    <vehicle id="ego" type="ego" route="main" depart="0" departLane="1" departPos="200"
             departSpeed="29.17"/>
</routes>
