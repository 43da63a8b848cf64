<routes>
    <vType id="car" vClass="passenger" length="5.0" width="1.8" accel="2.6" decel="4.5"
           sigma="0" speedDev="0" minGap="2.5" tau="1.0"/>
    <vType id="slow" vClass="passenger" length="5.0" width="1.8" accel="2.0" decel="4.5"
           sigma="0" speedDev="0" maxSpeed="14"/>

    <route id="main" edges="main_in main_out"/>
    <route id="ramp" edges="ramp main_out"/>
    <vehicle id="main_car" type="car" route="main" depart="0" departPos="40" departSpeed="18"/>
    <vehicle id="ego" type="car" route="ramp" depart="0" departPos="5" departSpeed="17"/>
    <vehicle id="follower" type="car" route="main" depart="2" departPos="0" departSpeed="18"/>
</routes>
