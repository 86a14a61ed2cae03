<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-12T07:25:43.180703+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="dense-highway.nod.xml"/>
        <edge-files value="dense-highway.edg.xml"/>
    </input>

    <output>
        <output-file value="dense-highway.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,4000.00,0.00" origBoundary="0.00,0.00,4000.00,0.00" projParameter="!"/>

    <edge id="main" from="start" to="end" priority="2">
        <lane id="main_0" index="0" speed="33.33" length="4000.00" shape="0.00,-8.00 4000.00,-8.00"/>
        <lane id="main_1" index="1" speed="33.33" length="4000.00" shape="0.00,-4.80 4000.00,-4.80"/>
        <lane id="main_2" index="2" speed="33.33" length="4000.00" shape="0.00,-1.60 4000.00,-1.60"/>
    </edge>

    <junction id="end" type="dead_end" x="4000.00" y="0.00" incLanes="main_0 main_1 main_2" intLanes="" shape="4000.00,-9.60 4000.00,0.00"/>
    <junction id="start" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-9.60"/>

</net>
