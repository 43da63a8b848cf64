"""A city-scale SUMO scenario, regenerated on demand: a signalised grid with thousands of cars.

The shipped scenarios (``emdp_drive/scenarios/``) hold tens to a hundred vehicles. Scale tests
and benchmarks need the traffic of a city: :func:`make_city_scenario` writes a
``junctions x junctions`` grid of ``block``-metre streets with ``lanes`` lanes per direction,
traffic lights at every junction (``netgenerate``), and one flow from every entry at the fringe to
a destination drawn with ``seed`` (SUMO routes each car at insertion). :func:`record_city` runs it
with a warm-up (``device.fcd.begin``), so the log starts with the network already full.

    from emdp_drive.sources.sumo_city import record_city
    log = record_city(duration=30.0, seed=0)   # about 2,000-3,000 vehicles, 30 s at 0.1 s

The default size (10 x 10 junctions, 120 m blocks, 2 lanes, 900 cars/h per entry) is what
``benchmarks/bench_city.py`` measures; the files are regenerated bit for bit from the
arguments, so nothing large is shipped.
"""

from __future__ import annotations

import os
import re
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .._atomic import atomic_write_bytes
from ..driving_log import DrivingLog
from ..errors import ConfigError
from .sumo_run import SumoScenario, find_sumo_binary, record_sumo

__all__ = ["make_city_scenario", "record_city"]

_CONFIG = """<configuration>
    <input>
        <net-file value="net.xml"/>
        <route-files value="rou.xml"/>
    </input>
    <processing>
        <lanechange.duration value="3"/>
        <time-to-teleport value="-1"/>
    </processing>
    <report>
        <no-step-log value="true"/>
    </report>
</configuration>
"""


def _check(name: str, value: float, low: float, high: float) -> None:
    if isinstance(value, bool) or not (low <= value <= high):
        raise ConfigError(
            f"make_city_scenario: {name!r} must be in [{low:g}, {high:g}], got {value!r}"
        )


def make_city_scenario(
    folder: str | os.PathLike[str],
    *,
    junctions: int = 10,
    block: float = 120.0,
    lanes: int = 2,
    vehs_per_hour: float = 900.0,
    seed: int = 0,
    hours: float = 1.0,
) -> SumoScenario:
    """Write the grid city into ``folder`` (``net.xml``, ``rou.xml``, ``scenario.sumocfg``) and
    return it as a :class:`~emdp_drive.sources.sumo_run.SumoScenario`.

    Args:
        junctions: junctions per side (2..40); ``junctions ** 2`` signalised crossings.
        block: street length between junctions [m] (30..1000).
        lanes: lanes per direction (1..4).
        vehs_per_hour: cars per hour entering at each fringe entry (``4 * junctions`` entries).
        seed: draws each entry's destination (the fringe exit its cars drive to).
        hours: how long the flows run [h].
    """
    _check("junctions", junctions, 2, 40)
    _check("block", block, 30.0, 1000.0)
    _check("lanes", lanes, 1, 4)
    _check("vehs_per_hour", vehs_per_hour, 1.0, 3600.0)
    _check("hours", hours, 0.01, 24.0)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    netgenerate = Path(find_sumo_binary()).with_name("netgenerate")
    if not netgenerate.exists():
        raise ConfigError(f"make_city_scenario: netgenerate not found beside {netgenerate.parent}")
    tmp_net = folder / f".net.{os.getpid()}.xml"
    try:
        # fmt: off
        command = [
            str(netgenerate), "--grid", "--grid.number", str(int(junctions)),
            "--grid.length", f"{block:g}", "--grid.attach-length", f"{block:g}",
            "--default.lanenumber", str(int(lanes)), "--default.speed", "13.89",
            "--default-junction-type", "traffic_light", "--no-turnarounds", "true",
            "--seed", str(int(seed)), "--output-file", str(tmp_net),
        ]
        # fmt: on
        done = subprocess.run(
            command,
            capture_output=True,
            text=True,
            timeout=300,
        )
        if done.returncode != 0:
            raise ConfigError(f"make_city_scenario: netgenerate failed: {done.stderr.strip()}")
        # netgenerate's header comment holds the date and the temp path: drop it, so the same
        # arguments give the same bytes
        text = re.sub(r"<!--.*?-->\s*", "", tmp_net.read_text(), count=1, flags=re.S)
        atomic_write_bytes(folder / "net.xml", text.encode())
    finally:
        tmp_net.unlink(missing_ok=True)
    entries, exits = _fringe_edges(folder / "net.xml")
    rng = np.random.default_rng(seed)
    lines = [
        "<routes>",
        '    <vType id="car" vClass="passenger" length="4.5" width="1.8" accel="2.6" '
        'decel="4.5" sigma="0.5"/>',
    ]
    end = hours * 3600.0
    for index, entry in enumerate(entries):
        # a destination on another side of the city (not the exit beside the entry)
        choices = [e for e in exits if e.split("A")[0] != entry] or exits
        target = choices[int(rng.integers(len(choices)))]
        lines.append(
            f'    <flow id="f{index}" type="car" begin="0" end="{end:g}" '
            f'vehsPerHour="{vehs_per_hour:g}" from="{entry}" to="{target}" '
            'departLane="best" departSpeed="max"/>'
        )
    lines.append("</routes>\n")
    atomic_write_bytes(folder / "rou.xml", "\n".join(lines).encode())
    atomic_write_bytes(folder / "scenario.sumocfg", _CONFIG.encode())
    return SumoScenario(
        name="city",
        net_file=folder / "net.xml",
        route_files=(folder / "rou.xml",),
        config_file=folder / "scenario.sumocfg",
    )


def _fringe_edges(net_file: Path) -> tuple[list[str], list[str]]:
    """(edges leaving a dead-end fringe node, edges entering one), sorted by id."""
    root = ET.parse(net_file).getroot()
    fringe = {j.get("id") for j in root.iter("junction") if j.get("type") == "dead_end"}
    entries, exits = [], []
    for edge in root.iter("edge"):
        if edge.get("function") == "internal":
            continue
        if edge.get("from") in fringe:
            entries.append(str(edge.get("id")))
        if edge.get("to") in fringe:
            exits.append(str(edge.get("id")))
    if not entries or not exits:
        raise ConfigError(f"{net_file}: the grid has no fringe edges; check --grid.attach-length")
    return sorted(entries), sorted(exits)


def record_city(
    duration: float = 30.0,
    seed: int = 0,
    *,
    warmup: float = 300.0,
    folder: str | os.PathLike[str] | None = None,
    step_length: float = 0.1,
    **scenario: float,
) -> DrivingLog:
    """Generate the city (``scenario`` options go to :func:`make_city_scenario`) and record
    ``duration`` [s] of it after ``warmup`` [s] of unrecorded simulation, so the network is
    full when the log starts (its ``t0`` is ``warmup``). ``folder`` keeps the scenario files
    (default: a temporary folder)."""
    import tempfile

    if not (np.isfinite(warmup) and warmup >= 0):
        raise ConfigError(f"record_city: 'warmup' must be >= 0 s, got {warmup}")
    with tempfile.TemporaryDirectory(prefix="emdp_city_") as tmp:
        where = Path(tmp) if folder is None else Path(folder)
        files = make_city_scenario(where, seed=seed, **scenario)  # type: ignore[arg-type]
        return record_sumo(
            files,
            duration=warmup + duration,
            seed=seed,
            step_length=step_length,
            ego=None,
            sumo_args=["--device.fcd.begin", f"{warmup:g}"],
        )
