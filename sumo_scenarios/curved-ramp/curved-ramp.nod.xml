<?xml version="1.0" encoding="UTF-8"?>
<!-- written by make_geometry.py -->
<nodes>
    <node id="start" x="200.00" y="-150.00" type="priority"/>
    <node id="A" x="411.98" y="-38.99" type="priority"/>
    <node id="M" x="459.77" y="-2.73" type="priority"/>
    <node id="D" x="765.19" y="254.91" type="priority"/>
    <node id="X" x="1032.92" y="388.54" type="priority"/>
    <node id="end" x="1418.86" y="493.29" type="priority"/>
    <node id="rampStart" x="346.65" y="-127.11" type="priority"/>
    <node id="S" x="378.78" y="-89.77" type="priority"/>
    <node id="exitEnd" x="1192.03" y="372.26" type="priority"/>
</nodes>
