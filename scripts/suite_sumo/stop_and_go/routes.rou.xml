<routes>
    <vType id="car" vClass="passenger" length="5.0" width="1.8" accel="2.6" decel="4.5"
           sigma="0" speedDev="0" minGap="2.5" tau="1.0"/>
    <vType id="slow" vClass="passenger" length="5.0" width="1.8" accel="2.0" decel="4.5"
           sigma="0" speedDev="0" maxSpeed="14"/>

    <route id="r" edges="road"/>
    <vehicle id="lead" type="car" route="r" depart="0" departPos="40" departSpeed="12">
        <stop lane="road_0" endPos="150" duration="4"/>
        <stop lane="road_0" endPos="330" duration="4"/>
    </vehicle>
    <vehicle id="ego" type="car" route="r" depart="0" departPos="10" departSpeed="12"/>
</routes>
