<?xml version="1.0" encoding="UTF-8"?>
<!-- A straight 2-lane road along x, 0 .. 1500; node "gate" at x = 520 splits it where the
     truck must have left lane 0 (see README.md). -->
<nodes>
    <node id="start" x="0.00" y="0.00" type="priority"/>
    <node id="gate" x="520.00" y="0.00" type="priority"/>
    <node id="end" x="1500.00" y="0.00" type="priority"/>
</nodes>
