<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T21:51:58.443643+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="straight.nod.xml"/>
        <edge-files value="straight.edg.xml"/>
    </input>

    <output>
        <precision value="6"/>
        <output-file value="straight.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <building_defaults>
        <default.lanewidth value="3.2"/>
    </building_defaults>

    <junctions>
        <no-turnarounds value="true"/>
        <junctions.limit-turn-speed value="-1"/>
    </junctions>

    <report>
        <no-warnings value="true"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.000000,0.000000" convBoundary="0.000000,0.000000,6000.000000,0.000000" origBoundary="0.000000,0.000000,6000.000000,0.000000" projParameter="!"/>

    <edge id="E0" from="J0" to="J1" priority="-1">
        <lane id="E0_0" index="0" speed="50.000000" length="6000.000000" width="3.200000" shape="0.000000,-1.600000 6000.000000,-1.600000"/>
    </edge>

    <junction id="J0" type="dead_end" x="0.000000" y="0.000000" incLanes="" intLanes="" shape="0.000000,0.000000 0.000000,-3.200000"/>
    <junction id="J1" type="dead_end" x="6000.000000" y="0.000000" incLanes="E0_0" intLanes="" shape="6000.000000,-3.200000 6000.000000,0.000000"/>

</net>
