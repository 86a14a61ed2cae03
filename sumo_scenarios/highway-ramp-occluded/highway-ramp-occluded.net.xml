<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-12T00:20:59.375221+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="highway-ramp-occluded.nod.xml"/>
        <edge-files value="highway-ramp-occluded.edg.xml"/>
        <connection-files value="highway-ramp-occluded.con.xml"/>
    </input>

    <output>
        <output-file value="highway-ramp-occluded.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,-24.00,1300.00,0.00" origBoundary="0.00,-24.00,1300.00,0.00" projParameter="!"/>

    <edge id=":M_0" function="internal">
        <lane id=":M_0_0" index="0" speed="33.33" length="8.82" shape="296.00,-8.04 298.46,-7.52 300.00,-6.40 301.53,-5.30 304.00,-4.80"/>
    </edge>
    <edge id=":M_1" function="internal">
        <lane id=":M_1_0" index="0" speed="33.33" length="8.00" shape="296.00,-4.80 304.00,-4.80"/>
        <lane id=":M_1_1" index="1" speed="33.33" length="8.00" shape="296.00,-1.60 304.00,-1.60"/>
    </edge>

    <edge id="main_in" from="start" to="M" priority="2">
        <lane id="main_in_0" index="0" speed="33.33" length="296.00" shape="0.00,-4.80 296.00,-4.80"/>
        <lane id="main_in_1" index="1" speed="33.33" length="296.00" shape="0.00,-1.60 296.00,-1.60"/>
    </edge>
    <edge id="main_out" from="M" to="end" priority="2">
        <lane id="main_out_0" index="0" speed="33.33" length="996.00" shape="304.00,-4.80 1300.00,-4.80"/>
        <lane id="main_out_1" index="1" speed="33.33" length="996.00" shape="304.00,-1.60 1300.00,-1.60"/>
    </edge>
    <edge id="ramp" from="rampStart" to="M" priority="1" shape="185.00,-24.00 215.00,-12.00 245.00,-7.00 300.00,-6.40">
        <lane id="ramp_0" index="0" speed="33.33" length="113.12" shape="185.59,-25.49 215.43,-13.55 245.14,-8.60 296.00,-8.04"/>
    </edge>

    <junction id="M" type="priority" x="300.00" y="0.00" incLanes="ramp_0 main_in_0 main_in_1" intLanes=":M_0_0 :M_1_0 :M_1_1" shape="304.00,0.00 304.00,-6.40 300.97,-7.23 300.00,-8.00 299.03,-8.78 297.79,-9.39 296.00,-9.64 296.00,0.00">
        <request index="0" response="000" foes="110" cont="0"/>
        <request index="1" response="000" foes="001" cont="0"/>
        <request index="2" response="000" foes="001" cont="0"/>
    </junction>
    <junction id="end" type="dead_end" x="1300.00" y="0.00" incLanes="main_out_0 main_out_1" intLanes="" shape="1300.00,-6.40 1300.00,0.00"/>
    <junction id="rampStart" type="dead_end" x="185.00" y="-24.00" incLanes="" intLanes="" shape="185.00,-24.00 186.19,-26.97"/>
    <junction id="start" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-6.40"/>

    <connection from="main_in" to="main_out" fromLane="0" toLane="0" via=":M_1_0" dir="s" state="M"/>
    <connection from="main_in" to="main_out" fromLane="1" toLane="1" via=":M_1_1" dir="s" state="M"/>
    <connection from="ramp" to="main_out" fromLane="0" toLane="0" pass="1" via=":M_0_0" dir="s" state="M"/>

    <connection from=":M_0" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_1" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_1" to="main_out" fromLane="1" toLane="1" dir="s" state="M"/>

</net>
