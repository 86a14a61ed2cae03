<?xml version="1.0" encoding="UTF-8"?>
<!-- The ramp joins main lane 0. pass="true": a vehicle coming from the ramp never waits
     for main-road traffic at M, so the merging vehicle drives its free IDM up to the
     merge point whatever the ego does (the ego itself is commanded and ignores M too). -->
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <connection from="main_in" to="main_out" fromLane="0" toLane="0"/>
    <connection from="main_in" to="main_out" fromLane="1" toLane="1"/>
    <connection from="ramp" to="main_out" fromLane="0" toLane="0" pass="true"/>
</connections>
