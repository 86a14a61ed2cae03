<!-- sumo-gui's view settings for `raqmdp run --gui` (raqmdp.cosim.gui): vehicles in
     their vType's colour (the ego red, the scenarios' others blue), drawn 1.5 times their
     size so that they read at the follow zoom, on a white background. The window size comes from
     sumo-gui's window-size option and the delay from its delay option
     (raqmdp.cosim.session.SumoBackend). -->
<viewsettings>
    <scheme name="raqmdp">
        <background backgroundColor="white" showGrid="0"/>
        <vehicles vehicleQuality="2" vehicle_exaggeration="1.5" vehicle_minSize="1.00"/>
    </scheme>
    <delay value="50"/>
</viewsettings>
