<?xml version="1.0" encoding="UTF-8"?>
<!-- The ramp joins main lane 0. Unlike highway-ramp, the ramp's connection has no
     pass="true": the main road has priority at M (edge priority 2 vs 1), so the ramp's link
     is minor and a vehicle coming from the ramp must give way to main-road traffic, unless
     its vehicle type ignores the right of way (type merger-go in the route file). -->
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <connection from="main_in" to="main_out" fromLane="0" toLane="0"/>
    <connection from="main_in" to="main_out" fromLane="1" toLane="1"/>
    <connection from="ramp" to="main_out" fromLane="0" toLane="0" visibility="200"/>
</connections>
