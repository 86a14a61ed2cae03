<?xml version="1.0" encoding="UTF-8"?>
<!-- A 2-lane road: a straight along +x from (0, 0) to (200, 0), a right curve (a quarter
     circle about (200, -200)) to (400, -200), a straight south to (400, -700). The nodes'
     positions are the edges' shape line, which SUMO takes as the road's left edge (lanes
     spread to the right of it); see README.md. -->
<nodes>
    <node id="start" x="0.00" y="0.00" type="priority"/>
    <node id="curveIn" x="200.00" y="0.00" type="priority"/>
    <node id="curveOut" x="400.00" y="-200.00" type="priority"/>
    <node id="end" x="400.00" y="-700.00" type="priority"/>
</nodes>
