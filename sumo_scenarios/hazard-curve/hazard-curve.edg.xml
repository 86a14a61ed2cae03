<?xml version="1.0" encoding="UTF-8"?>
<!-- The curve's shape line: radius 200 m about (200, -200), a point every 2.5 degrees
     (8.7 m); lane 0 (the ego's, the right lane, inside the curve) has its centre at
     radius 195.2 m, lane 1 at 198.4 m (lanes 3.2 m wide). -->
<edges>
    <edge id="approach" from="start" to="curveIn" numLanes="2" speed="33.33" priority="2"/>
    <edge id="curve" from="curveIn" to="curveOut" numLanes="2" speed="33.33" priority="2"
          shape="208.72,-0.19 217.43,-0.76 226.11,-1.71 234.73,-3.04 243.29,-4.74 251.76,-6.81 260.14,-9.26 268.40,-12.06 276.54,-15.22 284.52,-18.74 292.35,-22.60 300.00,-26.79 307.46,-31.32 314.72,-36.17 321.75,-41.33 328.56,-46.79 335.12,-52.54 341.42,-58.58 347.46,-64.88 353.21,-71.44 358.67,-78.25 363.83,-85.28 368.68,-92.54 373.21,-100.00 377.40,-107.65 381.26,-115.48 384.78,-123.46 387.94,-131.60 390.74,-139.86 393.19,-148.24 395.26,-156.71 396.96,-165.27 398.29,-173.89 399.24,-182.57 399.81,-191.28"/>
    <edge id="exit" from="curveOut" to="end" numLanes="2" speed="33.33" priority="2"/>
</edges>
