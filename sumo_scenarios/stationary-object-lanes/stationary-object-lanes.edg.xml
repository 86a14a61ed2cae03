<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane 0 is the rightmost lane, lane 1 the middle one (the ego's and the obstacle's),
     lane 2 the leftmost. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="main" from="start" to="end" numLanes="3" speed="33.33" priority="2"/>
</edges>
