<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.000000,0.000000" convBoundary="0.000000,-150.000000,4000.000000,0.000000" origBoundary="0.000000,-150.000000,4000.000000,0.000000" projParameter="!"/>

    <edge id=":accelEnd_0" function="internal">
        <lane id=":accelEnd_0_0" index="0" speed="33.330000" length="8.000000" width="3.200000" shape="2796.000000,-8.000000 2804.000000,-8.000000"/>
        <lane id=":accelEnd_0_1" index="1" speed="33.330000" length="8.000000" width="3.200000" shape="2796.000000,-4.800000 2804.000000,-4.800000"/>
        <lane id=":accelEnd_0_2" index="2" speed="33.330000" length="8.000000" width="3.200000" shape="2796.000000,-1.600000 2804.000000,-1.600000"/>
    </edge>
    <edge id=":merge_0" function="internal">
        <lane id=":merge_0_0" index="0" speed="27.775000" length="3.455283" width="3.200000" shape="2466.573164,-11.698500 2467.556077,-11.412534 2468.244266,-11.264294 2468.946029,-11.208532 2469.969660,-11.200000"/>
    </edge>
    <edge id=":merge_1" function="internal">
        <lane id=":merge_1_0" index="0" speed="33.330000" length="3.469660" width="3.200000" shape="2466.500000,-8.000000 2469.969660,-8.000000"/>
        <lane id=":merge_1_1" index="1" speed="33.330000" length="3.469660" width="3.200000" shape="2466.500000,-4.800000 2469.969660,-4.800000"/>
        <lane id=":merge_1_2" index="2" speed="33.330000" length="3.469660" width="3.200000" shape="2466.500000,-1.600000 2469.969660,-1.600000"/>
    </edge>

    <edge id="acc" from="merge" to="accelEnd" priority="3">
        <lane id="acc_0" index="0" speed="33.330000" length="326.030340" width="3.200000" acceleration="1" shape="2469.969660,-11.200000 2796.000000,-11.200000"/>
        <lane id="acc_1" index="1" speed="33.330000" length="326.030340" width="3.200000" shape="2469.969660,-8.000000 2796.000000,-8.000000"/>
        <lane id="acc_2" index="2" speed="33.330000" length="326.030340" width="3.200000" shape="2469.969660,-4.800000 2796.000000,-4.800000"/>
        <lane id="acc_3" index="3" speed="33.330000" length="326.030340" width="3.200000" shape="2469.969660,-1.600000 2796.000000,-1.600000"/>
    </edge>
    <edge id="down" from="accelEnd" to="out" priority="3">
        <lane id="down_0" index="0" speed="33.330000" length="1196.000000" width="3.200000" shape="2804.000000,-8.000000 4000.000000,-8.000000"/>
        <lane id="down_1" index="1" speed="33.330000" length="1196.000000" width="3.200000" shape="2804.000000,-4.800000 4000.000000,-4.800000"/>
        <lane id="down_2" index="2" speed="33.330000" length="1196.000000" width="3.200000" shape="2804.000000,-1.600000 4000.000000,-1.600000"/>
    </edge>
    <edge id="ramp" from="rampStart" to="merge" priority="1">
        <lane id="ramp_0" index="0" speed="22.220000" length="486.636684" width="3.200000" shape="2000.459757,-151.532522 2466.573164,-11.698500"/>
    </edge>
    <edge id="up" from="in" to="merge" priority="3">
        <lane id="up_0" index="0" speed="33.330000" length="2466.500000" width="3.200000" shape="0.000000,-8.000000 2466.500000,-8.000000"/>
        <lane id="up_1" index="1" speed="33.330000" length="2466.500000" width="3.200000" shape="0.000000,-4.800000 2466.500000,-4.800000"/>
        <lane id="up_2" index="2" speed="33.330000" length="2466.500000" width="3.200000" shape="0.000000,-1.600000 2466.500000,-1.600000"/>
    </edge>

    <junction id="accelEnd" type="priority" x="2800.000000" y="0.000000" incLanes="acc_0 acc_1 acc_2 acc_3" intLanes=":accelEnd_0_0 :accelEnd_0_1 :accelEnd_0_2" shape="2804.000000,0.000000 2804.000000,-9.600000 2800.968563,-10.429630 2799.031437,-11.970370 2797.789296,-12.562963 2796.000000,-12.800000 2796.000000,0.000000">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="in" type="dead_end" x="0.000000" y="0.000000" incLanes="" intLanes="" shape="0.000000,0.000000 0.000000,-9.600000"/>
    <junction id="merge" type="priority" x="2500.000000" y="0.000000" incLanes="ramp_0 up_0 up_1 up_2" intLanes=":merge_0_0 :merge_1_0 :merge_1_1 :merge_1_2" shape="2469.969660,0.000000 2469.969660,-12.800000 2468.864574,-12.816979 2468.477819,-12.855591 2468.096280,-12.929741 2467.640975,-13.051020 2467.032921,-13.231022 2466.113408,-10.165978 2466.500000,-9.600000 2466.500000,0.000000">
        <request index="0" response="0000" foes="0000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="out" type="dead_end" x="4000.000000" y="0.000000" incLanes="down_0 down_1 down_2" intLanes="" shape="4000.000000,-9.600000 4000.000000,0.000000"/>
    <junction id="rampStart" type="dead_end" x="2000.000000" y="-150.000000" incLanes="" intLanes="" shape="2000.000000,-150.000000 2000.919513,-153.065044"/>

    <connection from="acc" to="down" fromLane="1" toLane="0" via=":accelEnd_0_0" dir="s" state="M"/>
    <connection from="acc" to="down" fromLane="2" toLane="1" via=":accelEnd_0_1" dir="s" state="M"/>
    <connection from="acc" to="down" fromLane="3" toLane="2" via=":accelEnd_0_2" dir="s" state="M"/>
    <connection from="ramp" to="acc" fromLane="0" toLane="0" via=":merge_0_0" dir="s" state="M"/>
    <connection from="up" to="acc" fromLane="0" toLane="1" via=":merge_1_0" dir="s" state="M"/>
    <connection from="up" to="acc" fromLane="1" toLane="2" via=":merge_1_1" dir="s" state="M"/>
    <connection from="up" to="acc" fromLane="2" toLane="3" via=":merge_1_2" dir="s" state="M"/>

    <connection from=":accelEnd_0" to="down" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":accelEnd_0" to="down" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":accelEnd_0" to="down" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":merge_0" to="acc" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":merge_1" to="acc" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":merge_1" to="acc" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":merge_1" to="acc" fromLane="2" toLane="3" dir="s" state="M"/>

</net>
