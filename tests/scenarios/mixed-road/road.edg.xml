<edges>
    <!-- a 25 m/s (90 km/h) stretch, then 33.33 m/s (120 km/h): two speed limits for the laws' v_max -->
    <edge id="in" from="A" to="B" numLanes="2" speed="25.0"/>
    <edge id="out" from="B" to="C" numLanes="2" speed="33.33"/>
</edges>
