<edges>
    <edge id="road" from="a" to="b" numLanes="1" speed="15"/>
</edges>
