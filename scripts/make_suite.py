"""Regenerate the shipped regression suite ``emdp_drive/suites/basic/`` by running real SUMO.

Four small scenarios, each a SUMO network built by ``netconvert`` from plain node/edge files
and a route file, all written to ``scripts/suite_sumo/<scenario>/`` (kept, so ``sumo-gui`` can
open them). SUMO runs with ``--step-length 0.1``, ``--lanechange.duration 3`` (lane changes move
sideways over 3 s instead of one step) and a fixed ``--seed``; drivers have ``sigma = 0``, so
the recording is deterministic. The FCD output becomes a :class:`DrivingLog` (with the lanes as
``log.road``) through :func:`emdp_drive.sources.sumo.read_fcd` when that reader is importable,
else through the small local parser below (front bumper -> box centre, compass degrees ->
radians CCW from +x). Only the ego's presence window and the vehicles that come within 150 m of
the ego are kept, so the logs stay small (< 300 KB together).

Scenarios:
    car_following: one lane; a slow leader (14 m/s cap) that slows to 8 m/s on a stretch; the ego
        (20 m/s) catches up and follows it.
    cut_in: two lanes ending in one; a slower car in the left lane merges into the ego's lane
        just ahead of it and the ego brakes.
    merge: the ego comes down an on-ramp and merges into a one-lane main road behind a car.
    stop_and_go: one lane; the leader stops twice (4 s each) and drives on; the ego stops
        behind it.

    .venv/bin/python scripts/make_suite.py
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from emdp_drive.log_replay import DrivingLog  # noqa: E402
from emdp_drive.road import RoadGeometry  # noqa: E402

SUMO_DIR = REPO / "scripts" / "suite_sumo"
SUITE_DIR = REPO / "emdp_drive" / "suites" / "basic"
STEP = 0.1
SEED = 7
KEEP_RANGE = 150.0  # [m] keep vehicles that come this close to the ego

VTYPES = """
    <vType id="car" vClass="passenger" length="5.0" width="1.8" accel="2.6" decel="4.5"
           sigma="0" speedDev="0" minGap="2.5" tau="1.0"/>
    <vType id="slow" vClass="passenger" length="5.0" width="1.8" accel="2.0" decel="4.5"
           sigma="0" speedDev="0" maxSpeed="14"/>
"""

SCENARIOS: dict[str, dict[str, str]] = {
    "car_following": {
        "nodes": """
<nodes>
    <node id="a" x="0" y="0"/> <node id="b" x="250" y="0"/>
    <node id="c" x="400" y="0"/> <node id="d" x="900" y="0"/>
</nodes>""",
        "edges": """
<edges>
    <edge id="e1" from="a" to="b" numLanes="1" speed="20"/>
    <edge id="e2" from="b" to="c" numLanes="1" speed="20"/>
    <edge id="e3" from="c" to="d" numLanes="1" speed="20"/>
</edges>""",
        "routes": """
<routes>{vtypes}
    <vType id="leader" vClass="passenger" length="5.0" width="1.8" accel="1.5" decel="3.0"
           sigma="0" speedDev="0" maxSpeed="14"/>
    <route id="r" edges="e1 e2 e3"/>
    <vehicle id="lead" type="leader" route="r" depart="0" departPos="60" departSpeed="12">
        <param key="note" value="slows to 8 m/s on e2"/>
    </vehicle>
    <vehicle id="ego" type="car" route="r" depart="0" departPos="10" departSpeed="18"/>
</routes>""",
        "extra": """
<additional>
    <variableSpeedSign id="vss" lanes="e2_0">
        <step time="0" speed="8"/>
    </variableSpeedSign>
</additional>""",
        "duration": "30",
    },
    "cut_in": {
        "nodes": """
<nodes>
    <node id="a" x="0" y="0"/> <node id="b" x="260" y="0"/> <node id="c" x="700" y="0"/>
</nodes>""",
        "edges": """
<edges>
    <edge id="wide" from="a" to="b" numLanes="2" speed="25"/>
    <edge id="narrow" from="b" to="c" numLanes="1" speed="25"/>
</edges>""",
        "routes": """
<routes>{vtypes}
    <route id="r" edges="wide narrow"/>
    <vehicle id="cutter" type="slow" route="r" depart="0" departLane="0" departPos="45"
             departSpeed="14"/>
    <vehicle id="ego" type="car" route="r" depart="0" departLane="1" departPos="5"
             departSpeed="22"/>
</routes>""",
        "extra": "",
        "duration": "22",
    },
    "merge": {
        "nodes": """
<nodes>
    <node id="m0" x="0" y="0"/> <node id="j" x="300" y="0" type="priority"/>
    <node id="m1" x="700" y="0"/> <node id="r0" x="60" y="-45"/>
</nodes>""",
        "edges": """
<edges>
    <edge id="main_in" from="m0" to="j" numLanes="1" speed="22" priority="2"/>
    <edge id="ramp" from="r0" to="j" numLanes="1" speed="22" priority="1"/>
    <edge id="main_out" from="j" to="m1" numLanes="1" speed="22" priority="2"/>
</edges>""",
        "routes": """
<routes>{vtypes}
    <route id="main" edges="main_in main_out"/>
    <route id="ramp" edges="ramp main_out"/>
    <vehicle id="main_car" type="car" route="main" depart="0" departPos="40" departSpeed="18"/>
    <vehicle id="ego" type="car" route="ramp" depart="0" departPos="5" departSpeed="17"/>
    <vehicle id="follower" type="car" route="main" depart="2" departPos="0" departSpeed="18"/>
</routes>""",
        "extra": "",
        "duration": "26",
    },
    "stop_and_go": {
        "nodes": """
<nodes>
    <node id="a" x="0" y="0"/> <node id="b" x="900" y="0"/>
</nodes>""",
        "edges": """
<edges>
    <edge id="road" from="a" to="b" numLanes="1" speed="15"/>
</edges>""",
        "routes": """
<routes>{vtypes}
    <route id="r" edges="road"/>
    <vehicle id="lead" type="car" route="r" depart="0" departPos="40" departSpeed="12">
        <stop lane="road_0" endPos="150" duration="4"/>
        <stop lane="road_0" endPos="330" duration="4"/>
    </vehicle>
    <vehicle id="ego" type="car" route="r" depart="0" departPos="10" departSpeed="12"/>
</routes>""",
        "extra": "",
        "duration": "40",
    },
}

SUITE_TOML = """\
# The shipped regression suite: SUMO recordings (regenerate with scripts/make_suite.py).
# Times are in each log's clock [s]; thresholds are emdp_drive.evaluation.metrics.Thresholds fields.
[suite]
name = "basic"

[suite.thresholds]
allow_collision = false
max_ade = 1.0            # [m] mean distance to the logged ego
max_fde = 2.0            # [m]
max_lateral_deviation = 1.0  # [m] in the expert's frame
min_ttc = 0.5            # [s] (nuPlan fails below 0.95 s on its own data)
min_progress = 0.8       # ego progress / expert progress along the expert path
max_off_road = 0.3       # [m] nuPlan's drivable-area tolerance
{scenarios}"""


def sumo_tool(name: str) -> str:
    """Path of a SUMO binary from the eclipse-sumo wheel, else from PATH."""
    try:
        import sumo

        candidate = Path(sumo.SUMO_HOME) / "bin" / name
        if candidate.exists():
            return str(candidate)
    except ImportError:
        pass
    found = shutil.which(name)
    if found is None:
        sys.exit(f"make_suite: {name} not found; install the eclipse-sumo wheel")
    return found


def run(args: list[str], cwd: Path) -> None:
    result = subprocess.run(args, capture_output=True, text=True, check=False, cwd=cwd)
    if result.returncode != 0:
        sys.exit(f"make_suite: {' '.join(args)} failed:\n{result.stdout}\n{result.stderr}")


def write(path: Path, text: str) -> None:
    path.write_text(text.strip() + "\n", encoding="utf-8")


def build(name: str, spec: dict[str, str]) -> Path:
    """Write the plain files, netconvert them, run SUMO; return the FCD file."""
    folder = SUMO_DIR / name
    folder.mkdir(parents=True, exist_ok=True)
    write(folder / "nodes.nod.xml", spec["nodes"])
    write(folder / "edges.edg.xml", spec["edges"])
    write(folder / "routes.rou.xml", spec["routes"].format(vtypes=VTYPES))
    run(
        [
            sumo_tool("netconvert"),
            "--node-files",
            "nodes.nod.xml",
            "--edge-files",
            "edges.edg.xml",
            "--no-turnarounds",
            "true",
            "--offset.disable-normalization",
            "true",
            "--output-file",
            "net.net.xml",
        ],
        folder,
    )
    args = [
        sumo_tool("sumo"),
        "--net-file",
        "net.net.xml",
        "--route-files",
        "routes.rou.xml",
        "--step-length",
        str(STEP),
        "--lanechange.duration",
        "3",
        "--seed",
        str(SEED),
        "--end",
        spec["duration"],
        "--no-step-log",
        "true",
        "--no-warnings",
        "true",
        "--collision.action",
        "warn",
    ]
    if spec["extra"]:
        write(folder / "extra.add.xml", spec["extra"])
        args += ["--additional-files", "extra.add.xml"]
    tmp = Path(tempfile.mkdtemp(prefix="make_suite_"))
    fcd = tmp / "fcd.xml"
    run([*args, "--fcd-output", str(fcd), "--precision", "4"], folder)  # fmt: skip
    return fcd


def read_net(path: Path) -> RoadGeometry:
    """Lane centre lines and widths of a small SUMO net (local fallback reader)."""
    lanes, widths, ids = [], [], []
    for edge in ET.parse(path).getroot().iter("edge"):
        for lane in edge.iter("lane"):
            points = [
                tuple(float(v) for v in p.split(",")[:2]) for p in lane.get("shape", "").split()
            ]
            if len(points) >= 2:
                lanes.append(points)
                widths.append(float(lane.get("width", "3.2")))
                ids.append(lane.get("id"))
    size = max(len(p) for p in lanes)
    centre = np.zeros((len(lanes), size, 2))
    point_valid = np.zeros((len(lanes), size), bool)
    for k, points in enumerate(lanes):
        centre[k, : len(points)] = points
        centre[k, len(points) :] = points[-1]
        point_valid[k, : len(points)] = True
    return RoadGeometry(centre, point_valid, np.array(widths), np.array(ids))


def read_fcd_local(path: Path, net: Path, sizes: dict[str, tuple[float, float]]) -> DrivingLog:
    """Minimal FCD reader (streamed): front bumper / compass degrees -> centre / radians."""
    times: list[float] = []
    rows: dict[str, dict[int, tuple[float, float, float, float]]] = {}
    vtype: dict[str, str] = {}
    for _, element in ET.iterparse(path, events=("end",)):
        if element.tag == "timestep":
            step = len(times)
            times.append(float(element.get("time")))
            for vehicle in element.iter("vehicle"):
                vid = vehicle.get("id")
                vtype[vid] = vehicle.get("type", "car")
                rows.setdefault(vid, {})[step] = tuple(
                    float(vehicle.get(k)) for k in ("x", "y", "angle", "speed")
                )
            element.clear()
    ids = sorted(rows, key=lambda v: (v != "ego", v))
    shape = (len(times), len(ids))
    out = {k: np.zeros(shape) for k in ("x", "y", "heading", "speed", "length", "width")}
    valid = np.zeros(shape, bool)
    for n, vid in enumerate(ids):  # a one-off file conversion, not a simulation step
        length, width = sizes.get(vtype[vid], (5.0, 1.8))
        for step, (x, y, angle, speed) in rows[vid].items():
            heading = math.radians(90.0 - angle)
            out["x"][step, n] = x - length / 2 * math.cos(heading)
            out["y"][step, n] = y - length / 2 * math.sin(heading)
            out["heading"][step, n] = heading
            out["speed"][step, n] = speed
            out["length"][step, n] = length
            out["width"][step, n] = width
            valid[step, n] = True
    return DrivingLog.create(
        **out, valid=valid, ids=ids, dt=STEP, t0=times[0], ego="ego", road=read_net(net),
        metadata={"source": "sumo", "reader": "make_suite.read_fcd_local"},
    )  # fmt: skip


def record(name: str, spec: dict[str, str]) -> DrivingLog:
    fcd = build(name, spec)
    folder = SUMO_DIR / name
    try:
        from emdp_drive.sources.sumo import read_fcd

        log = read_fcd(
            fcd,
            route_files=[folder / "routes.rou.xml"],
            net_file=folder / "net.net.xml",
            ego="ego",
            step_length=STEP,
            metadata={"scenario": name, "seed": SEED},
        )
    except ImportError:
        sizes = {t.get("id"): (float(t.get("length")), float(t.get("width")))
                 for t in ET.parse(folder / "routes.rou.xml").getroot().iter("vType")}  # fmt: skip
        log = read_fcd_local(fcd, folder / "net.net.xml", sizes)
    shutil.rmtree(fcd.parent, ignore_errors=True)
    return trim(log)


def trim(log: DrivingLog) -> DrivingLog:
    """The ego's presence window and only the vehicles that come near the ego."""
    ego = log.index_of("ego")
    first, stop = log.presence_intervals(ego)[0]
    log = log.slice_steps(first, stop)
    near = np.hypot(log.x - log.x[:, ego : ego + 1], log.y - log.y[:, ego : ego + 1]) < KEEP_RANGE
    keep = np.flatnonzero((near & log.valid).any(axis=0))
    return DrivingLog.create(
        **{k: getattr(log, k)[:, keep] for k in ("x", "y", "heading", "speed", "length", "width", "valid")},
        ids=log.ids[keep], dt=log.dt, t0=log.t0, ego="ego", road=log.road,
        metadata={**log.metadata, "scenario_note": "trimmed to the ego's window by make_suite.py"},
    )  # fmt: skip


def main(names: list[str]) -> None:
    SUITE_DIR.mkdir(parents=True, exist_ok=True)
    blocks = []
    for name in names or list(SCENARIOS):
        log = record(name, SCENARIOS[name])
        log.save(SUITE_DIR / f"{name}.npz").chmod(0o644)
        blocks.append(
            f'\n[[scenario]]\nname = "{name}"\nlog = "{name}.npz"\nego = "ego"\n'
            f"start = {log.t0:.1f}\nend = {log.t0 + log.duration:.1f}\n"
        )
        size = (SUITE_DIR / f"{name}.npz").stat().st_size
        print(f"{name}: {log.num_steps} steps, {log.num_vehicles} vehicles, {size / 1024:.1f} KB")
    if not names:
        write(SUITE_DIR / "suite.toml", SUITE_TOML.format(scenarios="".join(blocks)))


if __name__ == "__main__":
    main(sys.argv[1:])
