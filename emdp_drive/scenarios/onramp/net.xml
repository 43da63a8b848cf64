<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T16:24:14.594448+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="/tmp/tmpqjb1n4nt/n.nod.xml"/>
        <edge-files value="/tmp/tmpqjb1n4nt/e.edg.xml"/>
        <connection-files value="/tmp/tmpqjb1n4nt/c.con.xml"/>
    </input>

    <output>
        <output-file value="/work/main/emdp_drive/scenarios/onramp/net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,-70.00,1200.00,0.00" origBoundary="0.00,-70.00,1200.00,0.00" projParameter="!"/>

    <edge id=":lane_drop_0" function="internal">
        <lane id=":lane_drop_0_0" index="0" speed="33.33" length="8.00" shape="696.00,-4.80 704.00,-4.80"/>
        <lane id=":lane_drop_0_1" index="1" speed="33.33" length="8.00" shape="696.00,-1.60 704.00,-1.60"/>
    </edge>
    <edge id=":merge_0" function="internal">
        <lane id=":merge_0_0" index="0" speed="27.77" length="3.38" shape="472.95,-8.41 473.93,-8.17 474.60,-8.05 475.29,-8.01 476.29,-8.00"/>
    </edge>
    <edge id=":merge_1" function="internal">
        <lane id=":merge_1_0" index="0" speed="33.33" length="3.39" shape="472.90,-4.80 476.29,-4.80"/>
        <lane id=":merge_1_1" index="1" speed="33.33" length="3.39" shape="472.90,-1.60 476.29,-1.60"/>
    </edge>

    <edge id="accel" from="merge" to="lane_drop" priority="-1">
        <lane id="accel_0" index="0" speed="33.33" length="219.71" acceleration="1" shape="476.29,-8.00 696.00,-8.00"/>
        <lane id="accel_1" index="1" speed="33.33" length="219.71" shape="476.29,-4.80 696.00,-4.80"/>
        <lane id="accel_2" index="2" speed="33.33" length="219.71" shape="476.29,-1.60 696.00,-1.60"/>
    </edge>
    <edge id="main_in" from="west" to="merge" priority="-1">
        <lane id="main_in_0" index="0" speed="33.33" length="472.90" shape="0.00,-4.80 472.90,-4.80"/>
        <lane id="main_in_1" index="1" speed="33.33" length="472.90" shape="0.00,-1.60 472.90,-1.60"/>
    </edge>
    <edge id="main_out" from="lane_drop" to="east" priority="-1">
        <lane id="main_out_0" index="0" speed="33.33" length="496.00" shape="704.00,-4.80 1200.00,-4.80"/>
        <lane id="main_out_1" index="1" speed="33.33" length="496.00" shape="704.00,-1.60 1200.00,-1.60"/>
    </edge>
    <edge id="ramp" from="ramp_start" to="merge" priority="-1">
        <lane id="ramp_0" index="0" speed="22.22" length="260.34" shape="220.39,-71.55 472.95,-8.41"/>
    </edge>

    <junction id="east" type="dead_end" x="1200.00" y="0.00" incLanes="main_out_0 main_out_1" intLanes="" shape="1200.00,-6.40 1200.00,0.00"/>
    <junction id="lane_drop" type="priority" x="700.00" y="0.00" incLanes="accel_0 accel_1 accel_2" intLanes=":lane_drop_0_0 :lane_drop_0_1" shape="704.00,0.00 704.00,-6.40 700.97,-7.23 699.03,-8.77 697.79,-9.36 696.00,-9.60 696.00,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="merge" type="priority" x="500.00" y="0.00" incLanes="ramp_0 main_in_0 main_in_1" intLanes=":merge_0_0 :merge_1_0 :merge_1_1" shape="476.29,0.00 476.29,-9.60 475.19,-9.61 474.80,-9.65 474.42,-9.71 473.96,-9.81 473.34,-9.96 472.56,-6.86 472.90,-6.40 472.90,0.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="ramp_start" type="dead_end" x="220.00" y="-70.00" incLanes="" intLanes="" shape="220.00,-70.00 220.78,-73.10"/>
    <junction id="west" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-6.40"/>

    <connection from="accel" to="main_out" fromLane="1" toLane="0" via=":lane_drop_0_0" dir="s" state="M"/>
    <connection from="accel" to="main_out" fromLane="2" toLane="1" via=":lane_drop_0_1" dir="s" state="M"/>
    <connection from="main_in" to="accel" fromLane="0" toLane="1" via=":merge_1_0" dir="s" state="M"/>
    <connection from="main_in" to="accel" fromLane="1" toLane="2" via=":merge_1_1" dir="s" state="M"/>
    <connection from="ramp" to="accel" fromLane="0" toLane="0" via=":merge_0_0" dir="s" state="M"/>

    <connection from=":lane_drop_0" to="main_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":lane_drop_0" to="main_out" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":merge_0" to="accel" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":merge_1" to="accel" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":merge_1" to="accel" fromLane="1" toLane="2" dir="s" state="M"/>

</net>
