<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T16:31:47.076394+00:00 by Eclipse SUMO netconvert 1.28.0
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

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,700.00,0.00" origBoundary="0.00,0.00,700.00,0.00" projParameter="!"/>

    <edge id=":b_0" function="internal">
        <lane id=":b_0_0" index="0" speed="25.00" length="8.00" shape="256.00,-1.60 264.00,-1.60"/>
    </edge>

    <edge id="narrow" from="b" to="c" priority="-1">
        <lane id="narrow_0" index="0" speed="25.00" length="436.00" shape="264.00,-1.60 700.00,-1.60"/>
    </edge>
    <edge id="wide" from="a" to="b" priority="-1">
        <lane id="wide_0" index="0" speed="25.00" length="256.00" shape="0.00,-4.80 256.00,-4.80"/>
        <lane id="wide_1" index="1" speed="25.00" length="256.00" shape="0.00,-1.60 256.00,-1.60"/>
    </edge>

    <junction id="a" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-6.40"/>
    <junction id="b" type="priority" x="260.00" y="0.00" incLanes="wide_0 wide_1" intLanes=":b_0_0" shape="264.00,0.00 264.00,-3.20 260.97,-4.03 259.03,-5.57 257.79,-6.16 256.00,-6.40 256.00,0.00">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="c" type="dead_end" x="700.00" y="0.00" incLanes="narrow_0" intLanes="" shape="700.00,-3.20 700.00,0.00"/>

    <connection from="wide" to="narrow" fromLane="1" toLane="0" via=":b_0_0" dir="s" state="M"/>

    <connection from=":b_0" to="narrow" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
