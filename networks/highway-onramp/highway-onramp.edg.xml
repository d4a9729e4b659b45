<edges>
    <!-- 3-lane main road, a 1-lane on-ramp joining a 300 m acceleration lane, then 3 lanes again -->
    <edge id="up" from="in" to="merge" numLanes="3" speed="33.33" priority="3"/>
    <edge id="ramp" from="rampStart" to="merge" numLanes="1" speed="22.22" priority="1"/>
    <edge id="acc" from="merge" to="accelEnd" numLanes="4" speed="33.33" priority="3"/>
    <edge id="down" from="accelEnd" to="out" numLanes="3" speed="33.33" priority="3"/>
</edges>
