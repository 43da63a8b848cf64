"""Regenerate the SUMO scenarios shipped in ``emdp_drive/scenarios/`` with SUMO's own tools.

Each scenario folder holds ``net.xml`` (built by ``netconvert`` from plain node/edge/connection
files, or by ``netgenerate``), ``rou.xml`` (vehicle types, flows and the ego-candidate vehicle
``ego``) and ``scenario.sumocfg`` (so ``sumo-gui -c scenario.sumocfg`` opens it).

    .venv/bin/python scripts/make_scenarios.py            # all scenarios
    .venv/bin/python scripts/make_scenarios.py highway    # one of them

Scenarios:
    highway: a straight 3-lane, 1.6 km motorway with dense car and truck traffic; ``ego`` departs
        in the right lane behind slow trucks, faster than them, and overtakes (lane changes).
        Drivers are SUMO Krauss drivers with imperfection sigma 0.5 (cars) / 0.3 (trucks):
        much of their speed variation is random, the hard case for imitation.
    highway_calm: the same road and traffic with sigma 0.05 for every driver (the learnable
        case: speed changes follow the traffic).
    onramp: a 2-lane motorway with an on-ramp and a 200 m acceleration lane that ends; ``ego``
        departs on the ramp and must merge left into the motorway (sigma 0.5).
    stop_and_go: a one-lane, 1.5 km road (70 km/h) with a 200 m work zone at 30 km/h; a bus
        every 25 s stops for 4 s at 300 m, 600 m and past the zone, so the cars behind it
        (1300 vehicles/h) stop and go in waves that run upstream. Cars sigma 0.3, buses 0.1;
        record it with a 60 s warm-up (the queues need it).
    grid: a 3 x 3 urban grid with traffic lights, 2 lanes per direction, 120 m
        blocks; ``ego`` crosses the grid with a left turn (sigma 0.5).

Needs the ``eclipse-sumo`` wheel (``pip install emdp_drive[sumo]``).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "emdp_drive" / "scenarios"


def sumo_tool(name: str) -> str:
    """Path of a SUMO binary (``netconvert``, ``netgenerate``, ``sumo``) from the wheel or PATH."""
    try:
        import sumo  # the eclipse-sumo wheel

        candidate = Path(sumo.SUMO_HOME) / "bin" / name
        if candidate.exists():
            return str(candidate)
    except ImportError:
        pass
    found = shutil.which(name)
    if found is None:
        sys.exit(f"make_scenarios: {name} not found; install the eclipse-sumo wheel")
    return found


def run(args: list[str]) -> None:
    result = subprocess.run(args, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        sys.exit(f"make_scenarios: {' '.join(args)} failed:\n{result.stdout}\n{result.stderr}")


def write(path: Path, text: str) -> None:
    path.write_text(text.strip() + "\n", encoding="utf-8")


SUMOCFG = """
<configuration>
    <input>
        <net-file value="net.xml"/>
        <route-files value="rou.xml"/>
    </input>
    <processing>
        <lanechange.duration value="3"/>
    </processing>
    <report>
        <no-step-log value="true"/>
    </report>
</configuration>
"""

NETCONVERT_FLAGS = [
    "--no-turnarounds",
    "true",
    "--offset.disable-normalization",
    "true",
    "--output.original-names",
    "false",
    "--no-internal-links",
    "false",
]


def build_plain(folder: Path, nodes: str, edges: str, connections: str | None) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp_dir = Path(tmp)
        write(tmp_dir / "n.nod.xml", nodes)
        write(tmp_dir / "e.edg.xml", edges)
        args = [
            sumo_tool("netconvert"),
            "--node-files",
            str(tmp_dir / "n.nod.xml"),
            "--edge-files",
            str(tmp_dir / "e.edg.xml"),
        ]
        if connections is not None:
            write(tmp_dir / "c.con.xml", connections)
            args += ["--connection-files", str(tmp_dir / "c.con.xml")]
        run([*args, *NETCONVERT_FLAGS, "--output-file", str(folder / "net.xml")])


def make_highway(folder: Path, car_sigma: float = 0.5, truck_sigma: float = 0.3) -> None:
    build_plain(
        folder,
        nodes="""
<nodes>
    <node id="start" x="0" y="0"/>
    <node id="end" x="1600" y="0"/>
</nodes>""",
        edges="""
<edges>
    <edge id="highway" from="start" to="end" numLanes="3" speed="33.33"/>
</edges>""",
        connections=None,
    )
    write(
        folder / "rou.xml",
        """
<routes>
    <vType id="car" vClass="passenger" length="4.8" width="1.8" accel="2.6" decel="4.5"
           sigma="CAR_SIGMA" speedFactor="normc(1,0.1,0.6,1.3)" lcSpeedGain="1.5"/>
    <vType id="truck" vClass="truck" length="12.0" width="2.5" accel="1.2" decel="4.0"
           sigma="TRUCK_SIGMA" maxSpeed="23" speedFactor="normc(0.7,0.05,0.6,0.8)"/>
    <vType id="ego_type" vClass="passenger" length="4.6" width="1.8" accel="2.6" decel="4.5"
           sigma="0.0" speedFactor="1.15" speedDev="0" lcSpeedGain="3" lcKeepRight="0.2"/>
    <route id="main" edges="highway"/>
    <flow id="truck" type="truck" route="main" begin="0" end="3600" vehsPerHour="500"
          departLane="0" departSpeed="desired"/>
    <flow id="car" type="car" route="main" begin="0" end="3600" vehsPerHour="2700"
          departLane="random" departSpeed="desired"/>
    <vehicle id="ego" type="ego_type" route="main" depart="3" departLane="0"
             departSpeed="20" color="1,0,0"/>
</routes>""".replace("CAR_SIGMA", f"{car_sigma:g}").replace("TRUCK_SIGMA", f"{truck_sigma:g}"),
    )


def make_highway_calm(folder: Path) -> None:
    """The highway with attentive drivers: SUMO's driver imperfection sigma 0.05 (cars and
    trucks) instead of 0.5 / 0.3, so speed changes follow the traffic rather than noise."""
    make_highway(folder, car_sigma=0.05, truck_sigma=0.05)


def make_onramp(folder: Path) -> None:
    build_plain(
        folder,
        nodes="""
<nodes>
    <node id="west" x="0" y="0"/>
    <node id="ramp_start" x="220" y="-70"/>
    <node id="merge" x="500" y="0"/>
    <node id="lane_drop" x="700" y="0"/>
    <node id="east" x="1200" y="0"/>
</nodes>""",
        edges="""
<edges>
    <edge id="main_in" from="west" to="merge" numLanes="2" speed="33.33"/>
    <edge id="ramp" from="ramp_start" to="merge" numLanes="1" speed="22.22"/>
    <edge id="accel" from="merge" to="lane_drop" numLanes="3" speed="33.33"/>
    <edge id="main_out" from="lane_drop" to="east" numLanes="2" speed="33.33"/>
</edges>""",
        connections="""
<connections>
    <connection from="ramp" to="accel" fromLane="0" toLane="0"/>
    <connection from="main_in" to="accel" fromLane="0" toLane="1"/>
    <connection from="main_in" to="accel" fromLane="1" toLane="2"/>
    <connection from="accel" to="main_out" fromLane="1" toLane="0"/>
    <connection from="accel" to="main_out" fromLane="2" toLane="1"/>
</connections>""",
    )
    write(
        folder / "rou.xml",
        """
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
</routes>""",
    )


def make_stop_and_go(folder: Path, car_sigma: float = 0.3) -> None:
    """A one-lane road whose buses stop for a few seconds every 300 m: the cars behind them
    stop and go in waves that run upstream, through a slow work zone that keeps traffic dense."""
    build_plain(
        folder,
        nodes="""
<nodes>
    <node id="west" x="0" y="0"/>
    <node id="zone_start" x="900" y="0"/>
    <node id="zone_end" x="1100" y="0"/>
    <node id="east" x="1500" y="0"/>
</nodes>""",
        edges="""
<edges>
    <edge id="approach" from="west" to="zone_start" numLanes="1" speed="19.44"/>
    <edge id="zone" from="zone_start" to="zone_end" numLanes="1" speed="8.33"/>
    <edge id="exit" from="zone_end" to="east" numLanes="1" speed="19.44"/>
</edges>""",
        connections=None,
    )
    write(
        folder / "rou.xml",
        """
<routes>
    <vType id="car" vClass="passenger" length="4.8" width="1.8" accel="2.6" decel="4.5"
           sigma="CAR_SIGMA" speedFactor="normc(1,0.1,0.7,1.2)"/>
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
</routes>""".replace("CAR_SIGMA", f"{car_sigma:g}"),
    )


def make_grid(folder: Path) -> None:
    run(
        [
            sumo_tool("netgenerate"),
            "--grid",
            "--grid.number",
            "3",
            "--grid.length",
            "120",
            "--grid.attach-length",
            "80",
            "--default.lanenumber",
            "2",
            "--default.speed",
            "13.89",
            "--tls.guess",
            "true",
            "--no-turnarounds",
            "true",
            "--output-file",
            str(folder / "net.xml"),
        ]
    )
    # netgenerate names fringe nodes left0..2 / right0..2 / bottom0..2 / top0..2 and inner nodes
    # A0..C2 (column letter, row number); an edge id is "<from><to>".
    flows = []
    pairs = [
        ("left0A0", "C0right0"),
        ("left1A1", "C1right1"),
        ("left2A2", "C2right2"),
        ("right1C1", "A1left1"),
        ("bottom0A0", "A2top0"),
        ("bottom1B0", "B2top1"),
        ("top2C2", "C0bottom2"),
        ("top1B2", "B0bottom1"),
        ("left1A1", "B2top1"),
        ("bottom2C0", "A1left1"),
    ]
    for index, (origin, destination) in enumerate(pairs):
        flows.append(
            f'    <flow id="f{index}" type="car" begin="0" end="3600" vehsPerHour="300" '
            f'from="{origin}" to="{destination}" departLane="best" departSpeed="max"/>'
        )
    write(
        folder / "rou.xml",
        "\n".join(
            [
                "<routes>",
                '    <vType id="car" vClass="passenger" length="4.5" width="1.8" accel="2.6"'
                ' decel="4.5" sigma="0.5"/>',
                '    <vType id="ego_type" vClass="passenger" length="4.6" width="1.8"'
                ' accel="2.6" decel="4.5" sigma="0.0" speedDev="0"/>',
                *flows,
                '    <vehicle id="ego" type="ego_type" depart="2" departLane="best"'
                ' departSpeed="max" color="1,0,0">',
                '        <route edges="left0A0 A0B0 B0B1 B1B2 B2top1"/>',
                "    </vehicle>",
                "</routes>",
            ]
        ),
    )


BUILDERS = {
    "highway": make_highway,
    "highway_calm": make_highway_calm,
    "onramp": make_onramp,
    "grid": make_grid,
    "stop_and_go": make_stop_and_go,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("names", nargs="*", help=f"scenarios to build: {', '.join(BUILDERS)}")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.names) - set(BUILDERS))
    if unknown:
        parser.error(f"unknown scenarios {unknown}; choose from {sorted(BUILDERS)}")
    for name in args.names or list(BUILDERS):
        folder = SCENARIOS / name
        folder.mkdir(parents=True, exist_ok=True)
        BUILDERS[name](folder)
        write(folder / "scenario.sumocfg", SUMOCFG)
        size = sum(path.stat().st_size for path in folder.iterdir())
        print(f"{name}: {folder.relative_to(REPO)} ({size / 1024:.0f} KiB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
