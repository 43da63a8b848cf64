<routes>
    <vType id="car" vClass="passenger" length="5.0" width="1.8" accel="2.6" decel="4.5"
           sigma="0" speedDev="0" minGap="2.5" tau="1.0"/>
    <vType id="slow" vClass="passenger" length="5.0" width="1.8" accel="2.0" decel="4.5"
           sigma="0" speedDev="0" maxSpeed="14"/>

    <route id="r" edges="wide narrow"/>
    <vehicle id="cutter" type="slow" route="r" depart="0" departLane="0" departPos="45"
             departSpeed="14"/>
    <vehicle id="ego" type="car" route="r" depart="0" departLane="1" departPos="5"
             departSpeed="22"/>
</routes>
