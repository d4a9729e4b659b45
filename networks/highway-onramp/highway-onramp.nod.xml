<nodes>
    <node id="in" x="0.0" y="0.0"/>
    <node id="merge" x="2500.0" y="0.0" type="priority"/>
    <node id="accelEnd" x="2800.0" y="0.0" type="priority"/>
    <node id="out" x="4000.0" y="0.0"/>
    <node id="rampStart" x="2000.0" y="-150.0"/>
</nodes>
