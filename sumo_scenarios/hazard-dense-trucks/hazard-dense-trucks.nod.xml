<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight 3-lane road along the x axis, from x = 0 to x = 1500 (README.md). -->
<nodes>
    <node id="start" x="0.00" y="0.00" type="priority"/>
    <node id="end" x="1500.00" y="0.00" type="priority"/>
</nodes>
