<?xml version="1.0" encoding="UTF-8"?>
<!-- The slip road joins lane 0 of the merge zone at M; pass="true": the merging vehicle
     never waits for main-road traffic there (as in highway-ramp). After D an auxiliary
     lane on the right (onward lane 0) leads to the exit at X; the two through lanes
     continue as the mainline's. -->
<connections>
    <connection from="approach_1" to="approach_2" fromLane="0" toLane="0"/>
    <connection from="approach_1" to="approach_2" fromLane="1" toLane="1"/>
    <connection from="approach_2" to="merge_zone" fromLane="0" toLane="0"/>
    <connection from="approach_2" to="merge_zone" fromLane="1" toLane="1"/>
    <connection from="slip_1" to="slip_2" fromLane="0" toLane="0"/>
    <connection from="slip_2" to="merge_zone" fromLane="0" toLane="0" pass="true"/>
    <connection from="merge_zone" to="onward" fromLane="0" toLane="1"/>
    <connection from="merge_zone" to="onward" fromLane="0" toLane="0"/>
    <connection from="merge_zone" to="onward" fromLane="1" toLane="2"/>
    <connection from="onward" to="mainline" fromLane="1" toLane="0"/>
    <connection from="onward" to="mainline" fromLane="2" toLane="1"/>
    <connection from="onward" to="exit" fromLane="0" toLane="0"/>
</connections>
