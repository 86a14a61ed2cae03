<?xml version="1.0" encoding="UTF-8"?>
<!-- 2-lane main road (lane 0 = rightmost) and a 1-lane on-ramp. The ramp's last stretch
     runs parallel to main lane 0, right beside it, so junction M is short (x 296..304). -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="main_in" from="start" to="M" numLanes="2" speed="33.33" priority="2"/>
    <edge id="main_out" from="M" to="end" numLanes="2" speed="33.33" priority="2"/>
    <edge id="ramp" from="rampStart" to="M" numLanes="1" speed="33.33" priority="1"
          shape="185.00,-24.00 215.00,-12.00 245.00,-7.00 300.00,-6.40"/>
</edges>
