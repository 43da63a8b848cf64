<edges>
    <edge id="wide" from="a" to="b" numLanes="2" speed="25"/>
    <edge id="narrow" from="b" to="c" numLanes="1" speed="25"/>
</edges>
