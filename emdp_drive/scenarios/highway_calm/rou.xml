<routes>
    <vType id="car" vClass="passenger" length="4.8" width="1.8" accel="2.6" decel="4.5"
           sigma="0.05" speedFactor="normc(1,0.1,0.6,1.3)" lcSpeedGain="1.5"/>
    <vType id="truck" vClass="truck" length="12.0" width="2.5" accel="1.2" decel="4.0"
           sigma="0.05" maxSpeed="23" speedFactor="normc(0.7,0.05,0.6,0.8)"/>
    <vType id="ego_type" vClass="passenger" length="4.6" width="1.8" accel="2.6" decel="4.5"
           sigma="0.0" speedFactor="1.15" speedDev="0" lcSpeedGain="3" lcKeepRight="0.2"/>
    <route id="main" edges="highway"/>
    <flow id="truck" type="truck" route="main" begin="0" end="3600" vehsPerHour="500"
          departLane="0" departSpeed="desired"/>
    <flow id="car" type="car" route="main" begin="0" end="3600" vehsPerHour="2700"
          departLane="random" departSpeed="desired"/>
    <vehicle id="ego" type="ego_type" route="main" depart="3" departLane="0"
             departSpeed="20" color="1,0,0"/>
</routes>
