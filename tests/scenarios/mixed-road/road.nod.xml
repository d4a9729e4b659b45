<nodes>
    <node id="A" x="0" y="0" type="priority"/>
    <node id="B" x="600" y="0" type="priority"/>
    <node id="C" x="1500" y="0" type="priority"/>
</nodes>
