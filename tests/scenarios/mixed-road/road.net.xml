<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-19T00:24:43.949085+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="road.nod.xml"/>
        <edge-files value="road.edg.xml"/>
    </input>

    <output>
        <output-file value="road.net.xml"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,1500.00,0.00" origBoundary="0.00,0.00,1500.00,0.00" projParameter="!"/>

    <edge id=":B_0" function="internal">
        <lane id=":B_0_0" index="0" speed="29.16" length="0.10" shape="600.00,-4.80 600.00,-4.80"/>
        <lane id=":B_0_1" index="1" speed="29.16" length="0.10" shape="600.00,-1.60 600.00,-1.60"/>
    </edge>

    <edge id="in" from="A" to="B" priority="-1">
        <lane id="in_0" index="0" speed="25.00" length="600.00" shape="0.00,-4.80 600.00,-4.80"/>
        <lane id="in_1" index="1" speed="25.00" length="600.00" shape="0.00,-1.60 600.00,-1.60"/>
    </edge>
    <edge id="out" from="B" to="C" priority="-1">
        <lane id="out_0" index="0" speed="33.33" length="900.00" shape="600.00,-4.80 1500.00,-4.80"/>
        <lane id="out_1" index="1" speed="33.33" length="900.00" shape="600.00,-1.60 1500.00,-1.60"/>
    </edge>

    <junction id="A" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-6.40"/>
    <junction id="B" type="priority" x="600.00" y="0.00" incLanes="in_0 in_1" intLanes=":B_0_0 :B_0_1" shape="600.00,0.00 600.00,-6.40 600.00,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="C" type="dead_end" x="1500.00" y="0.00" incLanes="out_0 out_1" intLanes="" shape="1500.00,-6.40 1500.00,0.00"/>

    <connection from="in" to="out" fromLane="0" toLane="0" via=":B_0_0" dir="s" state="M"/>
    <connection from="in" to="out" fromLane="1" toLane="1" via=":B_0_1" dir="s" state="M"/>

    <connection from=":B_0" to="out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_0" to="out" fromLane="1" toLane="1" dir="s" state="M"/>

</net>
