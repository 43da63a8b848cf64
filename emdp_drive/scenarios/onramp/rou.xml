<routes>
    <vType id="car" vClass="passenger" length="4.8" width="1.8" accel="2.6" decel="4.5"
           sigma="0.5" speedFactor="normc(1,0.1,0.6,1.3)"/>
    <vType id="ego_type" vClass="passenger" length="4.6" width="1.8" accel="2.6" decel="4.5"
           sigma="0.0" speedFactor="1.0" speedDev="0"/>
    <route id="through" edges="main_in accel main_out"/>
    <route id="merging" edges="ramp accel main_out"/>
    <flow id="main" type="car" route="through" begin="0" end="3600" vehsPerHour="2600"
          departLane="random" departSpeed="desired"/>
    <flow id="ramp" type="car" route="merging" begin="0" end="3600" vehsPerHour="500"
          departLane="0" departSpeed="desired"/>
    <vehicle id="ego" type="ego_type" route="merging" depart="4" departLane="0"
             departSpeed="15" color="1,0,0"/>
</routes>
