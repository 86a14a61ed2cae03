<?xml version="1.0" encoding="UTF-8"?>
<!-- The embankment between the on-ramp and the main road (the paper's "trees or
     elevation along the ramp"): its crest drawn as a polyline (fill 0) 3 m left of the
     ramp's lane centre, parallel to the ramp's first stretch, from far upstream to
     x = 194.0. The line of sight is 2-D (every occluder taller than the sensor), so the
     crest hides whatever on the ramp lies behind it; a merger whose outline is beyond
     its end is seen. With the ego 3 m behind the merger (as at the start) the merger's
     visible share passes 0.4 (min_visible_share) where its road coordinate is 194.5:
     the first-sight point of highway-ramp's visible_from_m = 195 (README.md). -->
<additional xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/additional_file.xsd">
    <poly id="embankment" type="embankment" color="0.45,0.35,0.2" fill="0" lineWidth="1.5"
          layer="1" shape="150.00,-36.00 184.50,-22.70 194.00,-18.90"/>
</additional>
