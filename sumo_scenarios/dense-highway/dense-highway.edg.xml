<?xml version="1.0" encoding="UTF-8"?>
<!-- One edge, 3 lanes: lane 0 the rightmost, lane 2 the leftmost. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="main" from="start" to="end" numLanes="3" speed="33.33" priority="2"/>
</edges>
