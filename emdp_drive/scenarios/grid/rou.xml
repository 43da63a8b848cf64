<routes>
    <vType id="car" vClass="passenger" length="4.5" width="1.8" accel="2.6" decel="4.5" sigma="0.5"/>
    <vType id="ego_type" vClass="passenger" length="4.6" width="1.8" accel="2.6" decel="4.5" sigma="0.0" speedDev="0"/>
    <flow id="f0" type="car" begin="0" end="3600" vehsPerHour="300" from="left0A0" to="C0right0" departLane="best" departSpeed="max"/>
    <flow id="f1" type="car" begin="0" end="3600" vehsPerHour="300" from="left1A1" to="C1right1" departLane="best" departSpeed="max"/>
    <flow id="f2" type="car" begin="0" end="3600" vehsPerHour="300" from="left2A2" to="C2right2" departLane="best" departSpeed="max"/>
    <flow id="f3" type="car" begin="0" end="3600" vehsPerHour="300" from="right1C1" to="A1left1" departLane="best" departSpeed="max"/>
    <flow id="f4" type="car" begin="0" end="3600" vehsPerHour="300" from="bottom0A0" to="A2top0" departLane="best" departSpeed="max"/>
    <flow id="f5" type="car" begin="0" end="3600" vehsPerHour="300" from="bottom1B0" to="B2top1" departLane="best" departSpeed="max"/>
    <flow id="f6" type="car" begin="0" end="3600" vehsPerHour="300" from="top2C2" to="C0bottom2" departLane="best" departSpeed="max"/>
    <flow id="f7" type="car" begin="0" end="3600" vehsPerHour="300" from="top1B2" to="B0bottom1" departLane="best" departSpeed="max"/>
    <flow id="f8" type="car" begin="0" end="3600" vehsPerHour="300" from="left1A1" to="B2top1" departLane="best" departSpeed="max"/>
    <flow id="f9" type="car" begin="0" end="3600" vehsPerHour="300" from="bottom2C0" to="A1left1" departLane="best" departSpeed="max"/>
    <vehicle id="ego" type="ego_type" depart="2" departLane="best" departSpeed="max" color="1,0,0">
        <route edges="left0A0 A0B0 B0B1 B1B2 B2top1"/>
    </vehicle>
</routes>
