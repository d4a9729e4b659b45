<edges>
    <edge id="E0" from="J0" to="J1" numLanes="1" speed="50.000000"/>
</edges>
