<nodes>
    <node id="m0" x="0" y="0"/> <node id="j" x="300" y="0" type="priority"/>
    <node id="m1" x="700" y="0"/> <node id="r0" x="60" y="-45"/>
</nodes>
