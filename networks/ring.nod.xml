<nodes>
    <node id="J0" x="107.408951" y="0.000000" type="priority"/>
    <node id="J1" x="0.000000" y="107.408951" type="priority"/>
    <node id="J2" x="-107.408951" y="0.000000" type="priority"/>
    <node id="J3" x="0.000000" y="-107.408951" type="priority"/>
</nodes>
