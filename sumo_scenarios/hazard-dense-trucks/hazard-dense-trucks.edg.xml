<?xml version="1.0" encoding="UTF-8"?>
<!-- One edge, 3 lanes of 3.2 m: lane 0 the rightmost, lane 2 the leftmost; 33.33 m/s. -->
<edges>
    <edge id="main" from="start" to="end" numLanes="3" speed="33.33" priority="2"/>
</edges>
