<?xml version="1.0" encoding="UTF-8"?>
<!-- Highway with a 1-lane on-ramp merging into main lane 0 at node M (x = 300).
     The main road lies on the x axis, straight, from x = 0; see README.md. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="start" x="0.00" y="0.00" type="priority"/>
    <node id="M" x="300.00" y="0.00" type="priority"/>
    <node id="end" x="1300.00" y="0.00" type="priority"/>
    <node id="rampStart" x="185.00" y="-24.00" type="priority"/>
</nodes>
