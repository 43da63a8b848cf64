<nodes>
    <node id="a" x="0" y="0"/> <node id="b" x="260" y="0"/> <node id="c" x="700" y="0"/>
</nodes>
