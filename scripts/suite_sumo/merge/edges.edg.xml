<edges>
    <edge id="main_in" from="m0" to="j" numLanes="1" speed="22" priority="2"/>
    <edge id="ramp" from="r0" to="j" numLanes="1" speed="22" priority="1"/>
    <edge id="main_out" from="j" to="m1" numLanes="1" speed="22" priority="2"/>
</edges>
