<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-15T04:19:56.784313+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmp0_dv57cr/n.nod.xml"/>
        <edge-files value="/tmp/tmp0_dv57cr/e.edg.xml"/>
    </input>

    <output>
        <output-file value="/work/wt_h13/emdp_drive/scenarios/stop_and_go/net.xml"/>
        <output.original-names value="false"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-internal-links value="false"/>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,1500.00,0.00" origBoundary="0.00,0.00,1500.00,0.00" projParameter="!"/>

    <edge id=":zone_end_0" function="internal">
        <lane id=":zone_end_0_0" index="0" speed="13.89" length="0.10" shape="1100.00,-1.60 1100.00,-1.60"/>
    </edge>
    <edge id=":zone_start_0" function="internal">
        <lane id=":zone_start_0_0" index="0" speed="13.89" length="0.10" shape="900.00,-1.60 900.00,-1.60"/>
    </edge>

    <edge id="approach" from="west" to="zone_start" priority="-1">
        <lane id="approach_0" index="0" speed="19.44" length="900.00" shape="0.00,-1.60 900.00,-1.60"/>
    </edge>
    <edge id="exit" from="zone_end" to="east" priority="-1">
        <lane id="exit_0" index="0" speed="19.44" length="400.00" shape="1100.00,-1.60 1500.00,-1.60"/>
    </edge>
    <edge id="zone" from="zone_start" to="zone_end" priority="-1">
        <lane id="zone_0" index="0" speed="8.33" length="200.00" shape="900.00,-1.60 1100.00,-1.60"/>
    </edge>

    <junction id="east" type="dead_end" x="1500.00" y="0.00" incLanes="exit_0" intLanes="" shape="1500.00,-3.20 1500.00,0.00"/>
    <junction id="west" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-3.20"/>
    <junction id="zone_end" type="priority" x="1100.00" y="0.00" incLanes="zone_0" intLanes=":zone_end_0_0" shape="1100.00,0.00 1100.00,-3.20 1100.00,0.00">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="zone_start" type="priority" x="900.00" y="0.00" incLanes="approach_0" intLanes=":zone_start_0_0" shape="900.00,0.00 900.00,-3.20 900.00,0.00">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>

    <connection from="approach" to="zone" fromLane="0" toLane="0" via=":zone_start_0_0" dir="s" state="M"/>
    <connection from="zone" to="exit" fromLane="0" toLane="0" via=":zone_end_0_0" dir="s" state="M"/>

    <connection from=":zone_end_0" to="exit" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":zone_start_0" to="zone" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
