<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight 3-lane highway along the x axis, from x = 0 to x = 4000. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="start" x="0.00" y="0.00" type="priority"/>
    <node id="end" x="4000.00" y="0.00" type="priority"/>
</nodes>
