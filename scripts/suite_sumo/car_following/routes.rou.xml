<routes>
    <vType id="car" vClass="passenger" length="5.0" width="1.8" accel="2.6" decel="4.5"
           sigma="0" speedDev="0" minGap="2.5" tau="1.0"/>
    <vType id="slow" vClass="passenger" length="5.0" width="1.8" accel="2.0" decel="4.5"
           sigma="0" speedDev="0" maxSpeed="14"/>

    <vType id="leader" vClass="passenger" length="5.0" width="1.8" accel="1.5" decel="3.0"
           sigma="0" speedDev="0" maxSpeed="14"/>
    <route id="r" edges="e1 e2 e3"/>
    <vehicle id="lead" type="leader" route="r" depart="0" departPos="60" departSpeed="12">
        <param key="note" value="slows to 8 m/s on e2"/>
    </vehicle>
    <vehicle id="ego" type="car" route="r" depart="0" departPos="10" departSpeed="18"/>
</routes>
