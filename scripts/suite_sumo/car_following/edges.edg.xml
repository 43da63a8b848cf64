<edges>
    <edge id="e1" from="a" to="b" numLanes="1" speed="20"/>
    <edge id="e2" from="b" to="c" numLanes="1" speed="20"/>
    <edge id="e3" from="c" to="d" numLanes="1" speed="20"/>
</edges>
