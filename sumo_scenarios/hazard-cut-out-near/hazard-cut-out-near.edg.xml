<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane 0 of "hazard" is closed to trucks: the lead truck changes to lane 1 before the
     gate, late (its lcStrategic 0.2), and reveals the stopped car 100 m beyond it. -->
<edges>
    <edge id="approach" from="start" to="gate" numLanes="2" speed="33.33" priority="2"/>
    <edge id="hazard" from="gate" to="end" numLanes="2" speed="33.33" priority="2">
        <lane index="0" disallow="truck"/>
    </edge>
</edges>
