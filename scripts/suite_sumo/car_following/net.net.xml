<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T16:31:46.008384+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="nodes.nod.xml"/>
        <edge-files value="edges.edg.xml"/>
    </input>

    <output>
        <output-file value="net.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,900.00,0.00" origBoundary="0.00,0.00,900.00,0.00" projParameter="!"/>

    <edge id=":b_0" function="internal">
        <lane id=":b_0_0" index="0" speed="20.00" length="0.10" shape="250.00,-1.60 250.00,-1.60"/>
    </edge>
    <edge id=":c_0" function="internal">
        <lane id=":c_0_0" index="0" speed="20.00" length="0.10" shape="400.00,-1.60 400.00,-1.60"/>
    </edge>

    <edge id="e1" from="a" to="b" priority="-1">
        <lane id="e1_0" index="0" speed="20.00" length="250.00" shape="0.00,-1.60 250.00,-1.60"/>
    </edge>
    <edge id="e2" from="b" to="c" priority="-1">
        <lane id="e2_0" index="0" speed="20.00" length="150.00" shape="250.00,-1.60 400.00,-1.60"/>
    </edge>
    <edge id="e3" from="c" to="d" priority="-1">
        <lane id="e3_0" index="0" speed="20.00" length="500.00" shape="400.00,-1.60 900.00,-1.60"/>
    </edge>

    <junction id="a" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-3.20"/>
    <junction id="b" type="priority" x="250.00" y="0.00" incLanes="e1_0" intLanes=":b_0_0" shape="250.00,0.00 250.00,-3.20 250.00,0.00">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="c" type="priority" x="400.00" y="0.00" incLanes="e2_0" intLanes=":c_0_0" shape="400.00,0.00 400.00,-3.20 400.00,0.00">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="d" type="dead_end" x="900.00" y="0.00" incLanes="e3_0" intLanes="" shape="900.00,-3.20 900.00,0.00"/>

    <connection from="e1" to="e2" fromLane="0" toLane="0" via=":b_0_0" dir="s" state="M"/>
    <connection from="e2" to="e3" fromLane="0" toLane="0" via=":c_0_0" dir="s" state="M"/>

    <connection from=":b_0" to="e2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":c_0" to="e3" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
