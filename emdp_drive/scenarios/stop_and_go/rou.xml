<routes>
    <vType id="car" vClass="passenger" length="4.8" width="1.8" accel="2.6" decel="4.5"
           sigma="0.3" speedFactor="normc(1,0.1,0.7,1.2)"/>
    <vType id="bus" vClass="bus" length="12.0" width="2.5" accel="1.2" decel="4.0"
           sigma="0.1" speedFactor="0.9" speedDev="0"/>
    <vType id="ego_type" vClass="passenger" length="4.6" width="1.8" accel="2.6" decel="4.5"
           sigma="0.0" speedFactor="1.0" speedDev="0"/>
    <route id="main" edges="approach zone exit"/>
    <flow id="car" type="car" route="main" begin="0" end="3600" vehsPerHour="1300"
          departSpeed="desired"/>
    <flow id="bus" type="bus" route="main" begin="1" end="3600" period="25"
          departSpeed="desired">
        <stop lane="approach_0" endPos="300" duration="4"/>
        <stop lane="approach_0" endPos="600" duration="4"/>
        <stop lane="exit_0" endPos="300" duration="4"/>
    </flow>
    <vehicle id="ego" type="ego_type" route="main" depart="3" departSpeed="15" color="1,0,0"/>
</routes>
