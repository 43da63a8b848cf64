<nodes>
    <node id="a" x="0" y="0"/> <node id="b" x="250" y="0"/>
    <node id="c" x="400" y="0"/> <node id="d" x="900" y="0"/>
</nodes>
