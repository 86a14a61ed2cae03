<?xml version="1.0" encoding="UTF-8"?>
<!-- An embankment between the on-ramp and the main road along the whole first part of
     the ramp: its crest drawn as a polyline (fill 0), 3 m left of the ramp lane's centre
     line along its first straight (to x = 184.5), then 2.3 m left of it along the second
     (x = 215.05 .. 243.0), ending at (243.0, -6.62), 0.22 m right of main lane 0's right
     edge (y = -6.40) and 0.73 m left of the ramp lane's left edge. The line of sight is
     2-D (every occluder taller than the sensor). A merger becomes visible (share >= 0.4)
     where its road coordinate is about 244.5 .. 250 m with the ego beside or up to 10 m
     behind it: 50 .. 55 m before the merge point (s = 300), against 105 m in highway-ramp
     (README.md). -->
<additional xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/additional_file.xsd">
    <poly id="embankment" type="embankment" color="0.45,0.35,0.2" fill="0" lineWidth="1.5"
          layer="1" shape="150.00,-36.00 184.50,-22.70 215.05,-11.28 243.00,-6.62"/>
</additional>
