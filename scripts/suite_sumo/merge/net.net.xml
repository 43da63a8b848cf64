<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T16:31:47.540351+00:00 by Eclipse SUMO netconvert 1.28.0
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

    <location netOffset="0.00,0.00" convBoundary="0.00,-45.00,700.00,0.00" origBoundary="0.00,-45.00,700.00,0.00" projParameter="!"/>

    <edge id=":j_0" function="internal">
        <lane id=":j_0_0" index="0" speed="22.00" length="20.36" shape="281.75,-5.05 286.26,-4.12 291.74,-2.98 297.25,-2.01 301.80,-1.60"/>
    </edge>
    <edge id=":j_1" function="internal">
        <lane id=":j_1_0" index="0" speed="22.00" length="20.36" shape="281.43,-1.60 301.80,-1.60"/>
    </edge>

    <edge id="main_in" from="m0" to="j" priority="2">
        <lane id="main_in_0" index="0" speed="22.00" length="281.43" shape="0.00,-1.60 281.43,-1.60"/>
    </edge>
    <edge id="main_out" from="j" to="m1" priority="2">
        <lane id="main_out_0" index="0" speed="22.00" length="398.20" shape="301.80,-1.60 700.00,-1.60"/>
    </edge>
    <edge id="ramp" from="r0" to="j" priority="1">
        <lane id="ramp_0" index="0" speed="22.00" length="225.32" shape="60.29,-46.57 281.75,-5.05"/>
    </edge>

    <junction id="j" type="priority" x="300.00" y="0.00" incLanes="ramp_0 main_in_0" intLanes=":j_0_0 :j_1_0" shape="301.80,0.00 301.80,-3.20 297.54,-3.33 294.41,-3.68 291.86,-4.22 289.32,-4.91 286.24,-5.73 282.05,-6.62 281.46,-3.48 281.43,-3.20 281.43,0.00">
        <request index="0" response="10" foes="10" cont="0"/>
        <request index="1" response="00" foes="01" cont="0"/>
    </junction>
    <junction id="m0" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-3.20"/>
    <junction id="m1" type="dead_end" x="700.00" y="0.00" incLanes="main_out_0" intLanes="" shape="700.00,-3.20 700.00,0.00"/>
    <junction id="r0" type="dead_end" x="60.00" y="-45.00" incLanes="" intLanes="" shape="60.00,-45.00 60.59,-48.15"/>

    <connection from="main_in" to="main_out" fromLane="0" toLane="0" via=":j_1_0" dir="s" state="M"/>
    <connection from="ramp" to="main_out" fromLane="0" toLane="0" via=":j_0_0" dir="s" state="m"/>

    <connection from=":j_0" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":j_1" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
