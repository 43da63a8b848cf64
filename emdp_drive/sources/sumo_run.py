"""Running SUMO: scenarios (shipped, folders, ``.sumocfg``), the ``sumo`` binary, and
:func:`record_sumo`, which simulates a scenario and reads its FCD back
(:func:`~emdp_drive.sources.sumo_fcd.read_fcd`).

Lane changes are continuous only when SUMO simulates them so: :func:`record_sumo` passes
``--lanechange.duration 3`` by default (the lateral move takes 3 s instead of one step);
``lateral_resolution`` switches to the sublane model instead.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import os
import re
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_path
from .._process import sigterm_raises, start_child, stop_child
from .._progress import optional_bar
from ..driving_log import LOG_BUILD_CELL_BYTES, DrivingLog
from ..errors import ConfigError
from ..limits import DEFAULT_LIMITS, available_memory, largest_fitting, require_memory
from ._stream import stream_xml
from .sumo_fcd import DEFAULT_VEHICLE_SIZE, FCD_RECORD_BYTES, SUMO_VCLASS_SIZES, read_fcd

__all__ = [
    "SumoScenario",
    "TrafficDemand",
    "file_digest",
    "find_sumo_binary",
    "list_scenarios",
    "record_sumo",
    "resolve_scenario",
    "sumo_command",
    "traffic_demand",
]

_SCENARIOS_DIR = Path(__file__).resolve().parents[1] / "scenarios"


# -- scenarios and recording ----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class SumoScenario:
    """The files of a SUMO scenario.

    Attributes:
        name: scenario name (folder name, or the config's stem).
        net_file: the ``net.xml``.
        route_files: route files (vehicle types, flows, vehicles).
        additional_files: additional files (may hold more vTypes).
        config_file: the ``.sumocfg`` when there is one (SUMO reads its other options).
    """

    name: str
    net_file: Path
    route_files: tuple[Path, ...]
    additional_files: tuple[Path, ...] = ()
    config_file: Path | None = None


def list_scenarios() -> list[str]:
    """Names of the scenarios shipped in ``emdp_drive/scenarios/``."""
    if not _SCENARIOS_DIR.is_dir():
        return []
    return sorted(p.name for p in _SCENARIOS_DIR.iterdir() if (p / "net.xml").exists())


def _read_sumocfg(path: Path) -> SumoScenario:
    files: dict[str, list[Path]] = {"net-file": [], "route-files": [], "additional-files": []}

    def start(tag: str, attrs: dict[str, str], line: int) -> None:
        if tag in files and "value" in attrs:
            files[tag].extend(
                path.parent / item for item in re.split(r"[,\s]+", attrs["value"]) if item
            )

    stream_xml(path, start, what="a SUMO configuration (.sumocfg)")
    if len(files["net-file"]) != 1:
        raise ConfigError(f"{path}: a SUMO config for recording needs exactly one <net-file>")
    return SumoScenario(
        name=path.stem,
        net_file=files["net-file"][0],
        route_files=tuple(files["route-files"]),
        additional_files=tuple(files["additional-files"]),
        config_file=path,
    )


def resolve_scenario(scenario: str | os.PathLike[str] | SumoScenario) -> SumoScenario:
    """A shipped scenario name (:func:`list_scenarios`), a folder with ``*.sumocfg`` or with
    ``net.xml`` + ``*.rou.xml``, or a ``.sumocfg`` path -> its files."""
    if isinstance(scenario, SumoScenario):
        return scenario
    text = str(scenario)
    path = Path(text)
    if not path.exists() and (_SCENARIOS_DIR / text / "net.xml").exists():
        path = _SCENARIOS_DIR / text
    if path.is_file() and path.suffix == ".sumocfg":
        return _read_sumocfg(path)
    if path.is_dir():
        configs = sorted(path.glob("*.sumocfg"))
        if len(configs) == 1:
            found = _read_sumocfg(configs[0])
            return SumoScenario(
                name=path.name,
                net_file=found.net_file,
                route_files=found.route_files,
                additional_files=found.additional_files,
                config_file=found.config_file,
            )
        nets = sorted(path.glob("*net.xml"))
        routes = sorted(path.glob("*rou.xml"))
        if len(nets) == 1 and routes:
            return SumoScenario(name=path.name, net_file=nets[0], route_files=tuple(routes))
    raise ConfigError(
        f"unknown SUMO scenario {text!r}; use one of {list_scenarios()}, a folder with one "
        ".sumocfg (or net.xml + *.rou.xml), or a .sumocfg file"
    )


DEFAULT_MIN_GAP = 2.5
"""SUMO's default ``minGap`` [m] of a vType: the empty space a vehicle keeps to its leader."""
DEFAULT_FLOW_END = 86400.0
"""End [s] of a ``<flow>`` without ``end`` and without ``number`` (SUMO: 24 hours)."""


def _number(text: str | None) -> float | None:
    """A finite number or SUMO time (``"12.5"``, ``"h:m:s"`` [s]) from an attribute; None when
    it is absent or not one (``"triggered"``, ``"inf"``): SUMO judges those itself."""
    if text is None:
        return None
    try:
        value = 0.0
        for part in text.split(":"):
            value = 60.0 * value + float(part)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _flow_rate(attrs: dict[str, str]) -> float:
    """Vehicles per second [1/s] of a ``<flow>`` (0 when it gives only ``number``)."""
    for key, scale in (("vehsPerHour", 1 / 3600), ("perHour", 1 / 3600), ("probability", 1.0)):
        value = _number(attrs.get(key))
        if value is not None and value > 0:
            return value * scale
    period = attrs.get("period", "")
    poisson = re.fullmatch(r"\s*exp\(\s*([^)]*)\)\s*", period)
    if poisson:  # a Poisson process of this rate [1/s]
        rate = _number(poisson.group(1))
        return rate if rate is not None and rate > 0 else 0.0
    seconds = _number(period or None)
    return 1.0 / seconds if seconds is not None and seconds > 0 else 0.0


@dataclass(frozen=True, slots=True)
class TrafficDemand:
    """The traffic a SUMO scenario asks for (:func:`traffic_demand`), to estimate a recording's
    memory before SUMO runs.

    Attributes:
        flows: ``[F, 4]`` float64 per ``<flow>``: begin [s], end [s], rate [1/s] (0: only a
            ``number``), number (-1: none).
        departures: ``[V]`` float64 depart time [s] of every ``<vehicle>`` and ``<trip>``
            (-inf where it is not a time: ``"triggered"``...).
        capacity: vehicles the network holds at once: its total lane length [m] over the
            shortest vType's length plus its ``minGap`` (at most SUMO's passenger car, 7.5 m),
            plus one.
    """

    flows: np.ndarray
    departures: np.ndarray
    capacity: int

    def vehicles(self, begin: float, end: float) -> int:
        """Vehicles that depart in ``[begin, end]`` [s] (each one a column of the log), on the
        high side: a flow overlapping it for ``o`` seconds gives ``floor(o x rate) + 1``
        (``number`` at most; a flow with only a ``number`` its share of the window, + 1);
        every ``<vehicle>`` / ``<trip>`` departing in it (or at no set time) gives one."""
        flows = self.flows
        overlap = np.minimum(flows[:, 1], end) - np.maximum(flows[:, 0], begin)
        span = np.maximum(flows[:, 1] - flows[:, 0], 1e-9)
        number = flows[:, 3]
        by_rate = np.floor(np.maximum(overlap, 0) * flows[:, 2]) + 1
        by_number = np.ceil(number * np.minimum(np.maximum(overlap, 0) / span, 1)) + 1
        count = np.where(flows[:, 2] > 0, by_rate, np.where(number >= 0, by_number, 1))
        count = np.where(number >= 0, np.minimum(count, number), count)
        count = np.where(overlap >= 0, count, 0)
        times = self.departures
        departing = np.sum(~np.isfinite(times) | ((times >= begin) & (times <= end)))
        return int(np.sum(count) + departing)

    def recording_bytes(self, begin: float, duration: float, step_length: float) -> int:
        """Bytes [B] a recording of ``duration`` [s] from ``begin`` [s] at ``step_length`` [s]
        takes at its peak, on the high side: T = ``floor(duration / step_length) + 1`` steps,
        N = :meth:`vehicles` columns (every vehicle that ever departs: the log's grid is
        ``[T, N]``, however few drive at once), ``T x N x LOG_BUILD_CELL_BYTES`` (160 B: the
        grids :func:`read_fcd` builds) plus ``T x min(N, capacity) x FCD_RECORD_BYTES`` (128 B:
        the FCD entries it holds; at most ``capacity`` vehicles are on the network per step)."""
        steps = math.floor(duration / step_length) + 1
        vehicles = self.vehicles(begin, begin + duration)
        cells = steps * vehicles * LOG_BUILD_CELL_BYTES
        return cells + steps * min(vehicles, self.capacity) * FCD_RECORD_BYTES


def traffic_demand(scenario: str | os.PathLike[str] | SumoScenario) -> TrafficDemand:
    """The :class:`TrafficDemand` of ``scenario``: the ``<flow>``, ``<vehicle>``, ``<trip>``
    and ``<vType>`` elements of its route and additional files and the ``<lane>`` lengths of
    its network, streamed. Persons, calibrators and vehicles added over TraCI are not counted."""
    files = resolve_scenario(scenario)
    flows: list[tuple[float, float, float, float]] = []
    departures: list[float] = []
    spacing = [DEFAULT_VEHICLE_SIZE[0] + DEFAULT_MIN_GAP]

    def demand(tag: str, attrs: dict[str, str], line: int) -> None:
        if tag == "flow":
            number = _number(attrs.get("number"))
            rate = _flow_rate(attrs)
            begin = _number(attrs.get("begin")) or 0.0
            end = _number(attrs.get("end"))
            if end is None:
                end = math.inf if number is not None else DEFAULT_FLOW_END
            flows.append((begin, end, rate, -1.0 if number is None else number))
        elif tag in ("vehicle", "trip"):
            depart = _number(attrs.get("depart"))
            departures.append(-math.inf if depart is None else depart)
        elif tag == "vType":
            vclass = attrs.get("vClass", "passenger")
            length = _number(attrs.get("length"))
            if length is None:
                length = SUMO_VCLASS_SIZES.get(vclass, DEFAULT_VEHICLE_SIZE)[0]
            gap = _number(attrs.get("minGap"))
            spacing.append(length + (DEFAULT_MIN_GAP if gap is None else gap))

    for path in (*files.route_files, *files.additional_files):
        stream_xml(path, demand, what="SUMO routes (<routes><flow .../><vehicle .../>)")
    lane_length = [0.0]

    def lanes(tag: str, attrs: dict[str, str], line: int) -> None:
        if tag == "lane":
            length = _number(attrs.get("length"))
            if length is not None and length > 0:
                lane_length[0] += length

    stream_xml(files.net_file, lanes, what="a SUMO network (<net><edge><lane .../>)")
    smallest = max(min(spacing), 0.1)
    return TrafficDemand(
        flows=np.array(flows, np.float64).reshape(-1, 4),
        departures=np.array(departures, np.float64),
        capacity=math.ceil(lane_length[0] / smallest) + 1,
    )


def find_sumo_binary(name: str = "sumo") -> str:
    """Path of a SUMO binary: the ``eclipse-sumo`` wheel's, then ``$SUMO_HOME/bin``, then PATH."""
    candidates: list[Path] = []
    with contextlib.suppress(ImportError):
        import sumo  # the eclipse-sumo wheel

        candidates.append(Path(sumo.SUMO_HOME) / "bin" / name)
    if os.environ.get("SUMO_HOME"):
        candidates.append(Path(os.environ["SUMO_HOME"]) / "bin" / name)
    for candidate in candidates:
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    found = shutil.which(name)
    if found is None:
        raise ConfigError(
            f"SUMO binary {name!r} not found; install it with `pip install emdp_drive[sumo]` "
            "(the eclipse-sumo wheel) or set SUMO_HOME"
        )
    return found


def _sumo_home(binary: str) -> str:
    return str(Path(binary).resolve().parent.parent)


def record_sumo(
    scenario: str | os.PathLike[str] | SumoScenario,
    duration: float,
    seed: int,
    step_length: float = 0.1,
    *,
    begin: float = 0.0,
    lanechange_duration: float | None = 3.0,
    lateral_resolution: float | None = None,
    ego: str | None = "ego",
    fcd_out: str | os.PathLike[str] | None = None,
    sumo_args: Sequence[str] = (),
    with_road: bool = True,
    progress: bool = False,
    timeout: float | None = None,
) -> DrivingLog:
    """Run SUMO on ``scenario`` and return its FCD as a :class:`DrivingLog`.

    The ``sumo`` binary runs in a subprocess (not libsumo, which allows one simulation per
    process) from ``begin`` to ``begin + duration`` [s] with ``--step-length step_length`` [s],
    ``--seed seed`` and ``--fcd-output`` into a temporary folder (or ``fcd_out`` to keep it;
    a ``.gz`` suffix makes SUMO gzip it). Positions are written with 6 decimals.

    Crash safety: ``fcd_out`` is written to a temp file beside it and renamed over it only when
    SUMO succeeded, so an existing ``fcd_out`` is never replaced by a truncated one. SUMO runs
    in its own process group and (Linux) dies with this process, even on SIGKILL; SIGTERM
    during the run raises :class:`~emdp_drive._process.Terminated` (exit 143) after SUMO is
    stopped and the temp folder and temp file are removed.

    Lane changes: ``lanechange_duration`` [s] (default 3) makes SUMO move laterally over that
    time, so the bicycle kernel can follow a lane change; ``lateral_resolution`` [m] selects the
    sublane model instead (set ``lanechange_duration=None`` with it). With neither, SUMO jumps a
    whole lane in one step.

    The log's ``metadata`` records the scenario, seed, step, lane-change model and SUMO version;
    ``log.road`` holds the network's lanes when ``with_road``. ``progress`` shows a tqdm bar
    over simulated time. SUMO failures raise :class:`ConfigError` with SUMO's own message.
    """
    files = resolve_scenario(scenario)
    if not (np.isfinite(duration) and duration > 0):
        raise ConfigError(f"record_sumo: 'duration' must be > 0 s, got {duration}")
    if not (np.isfinite(step_length) and step_length > 0):
        raise ConfigError(f"record_sumo: 'step_length' must be > 0 s, got {step_length}")
    steps = math.floor(duration / step_length) + 1
    if steps > DEFAULT_LIMITS.max_steps:  # refused before SUMO runs, not after hours of it
        raise ConfigError(
            f"record_sumo: 'duration' = {duration:g} s at 'step_length' = {step_length:g} s is "
            f"{steps} steps, beyond Limits.max_steps={DEFAULT_LIMITS.max_steps}, the longest log "
            "a reader accepts; record shorter runs or a longer step"
        )
    if lanechange_duration is not None and lateral_resolution is not None:
        raise ConfigError(
            "record_sumo: choose one lane-change model: 'lanechange_duration' (simple model) or "
            "'lateral_resolution' (sublane model), not both"
        )
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"record_sumo: 'seed' must be a non-negative int, got {seed!r}")
    _check_recording_memory(files, begin, duration, step_length)
    binary = find_sumo_binary("sumo")
    keep = Path(fcd_out) if fcd_out is not None else None
    with sigterm_raises(), tempfile.TemporaryDirectory(prefix="emdp_sumo_") as tmp:
        args = sumo_command(
            files,
            binary=binary,
            begin=begin,
            end=begin + duration + 0.5 * step_length,  # so the last step at begin + duration runs
            step_length=step_length,
            seed=seed,
            lanechange_duration=lanechange_duration,
            lateral_resolution=lateral_resolution,
        )
        args += ["--fcd-output", "", "--precision", "6"]  # the FCD path is set below
        bar = optional_bar(progress, total=duration, unit="s", desc=f"sumo {files.name}")
        if bar is not None:
            period = max(1, round(1.0 / step_length))
            args += ["--no-step-log", "false", "--step-log.period", str(period)]
        else:
            args += ["--no-step-log", "true"]
        args += list(sumo_args)
        env = {**os.environ, "SUMO_HOME": _sumo_home(binary)}
        log_path = Path(tmp) / "sumo.log"

        def simulate(fcd_path: Path) -> None:
            args[args.index("--fcd-output") + 1] = str(fcd_path)
            try:
                returncode = _run_sumo(args, env, log_path, bar, begin, timeout)
            finally:
                if bar is not None:
                    bar.close()
            if returncode != 0:
                tail = log_path.read_text(errors="replace").strip().splitlines()[-6:]
                if keep is not None:  # SUMO names the temp file; the user knows the target
                    tail = [line.replace(str(fcd_path), str(keep)) for line in tail]
                raise ConfigError(
                    f"SUMO failed on scenario {files.name!r} (exit {returncode}): "
                    + " | ".join(tail)
                    + "; check the scenario files and sumo_args"
                )

        if keep is None:
            fcd_path = Path(tmp) / "fcd.xml"
            simulate(fcd_path)
        else:  # a temp file beside fcd_out, renamed over it only when SUMO succeeded
            gz = keep.name.lower().endswith(".gz")
            with atomic_path(keep, suffix=".tmp.gz" if gz else ".tmp") as temp_fcd:
                simulate(temp_fcd)
            fcd_path = keep
        version = _sumo_version(binary)
        metadata = {
            "source": "sumo",
            "scenario": files.name,
            "seed": int(seed),
            "step_length": float(step_length),
            "begin": float(begin),
            "lane_change_model": (
                f"sublane, lateral-resolution {lateral_resolution:g} m"
                if lateral_resolution is not None
                else f"lanechange.duration {lanechange_duration:g} s"
                if lanechange_duration is not None
                else "instant"
            ),
            "sumo_version": version,
            # what the live closed loop (emdp_drive.evaluation.live_sumo) needs to rerun this traffic
            "lanechange_duration": lanechange_duration,
            "lateral_resolution": lateral_resolution,
            "sumo_args": list(sumo_args),
            "net_file": files.net_file.name,
            "net_sha256": file_digest(files.net_file),
        }
        return read_fcd(
            fcd_path,
            route_files=[*files.route_files, *files.additional_files],
            net_file=files.net_file if with_road else None,
            ego=ego,
            step_length=step_length,
            metadata=metadata,
        )


def _check_recording_memory(
    files: SumoScenario, begin: float, duration: float, step_length: float
) -> None:
    """Refuse, before SUMO starts, a recording whose log cannot fit in this machine's memory
    (:meth:`TrafficDemand.recording_bytes`), naming the duration that would."""
    demand = traffic_demand(files)
    need = demand.recording_bytes(begin, duration, step_length)
    if need <= available_memory():
        return
    fits = largest_fitting(lambda d: demand.recording_bytes(begin, d, step_length), duration)
    steps = math.floor(duration / step_length) + 1
    require_memory(
        need,
        f"record_sumo: 'duration' = {duration:g} s of scenario {files.name!r} ({steps} steps x "
        f"{demand.vehicles(begin, begin + duration)} vehicles, its flows' departures)",
        f"record a shorter 'duration' (--duration): about {fits:g} s fits",
    )


def sumo_command(
    files: SumoScenario,
    *,
    binary: str,
    begin: float,
    end: float,
    step_length: float,
    seed: int,
    lanechange_duration: float | None = 3.0,
    lateral_resolution: float | None = None,
) -> list[str]:
    """The SUMO command line of a run of ``files`` from ``begin`` to ``end`` [s]: the one
    :func:`record_sumo` uses, and the one the live closed loop (:mod:`emdp_drive.evaluation.live_sumo`)
    starts libsumo with, so that both simulate the same traffic."""
    args = [binary]
    if files.config_file is not None:
        args += ["-c", str(files.config_file)]
    else:
        args += ["-n", str(files.net_file), "-r", ",".join(str(p) for p in files.route_files)]
        if files.additional_files:
            args += ["-a", ",".join(str(p) for p in files.additional_files)]
    args += [
        "--begin", f"{begin:.6f}",
        "--end", f"{end:.6f}",
        "--step-length", f"{step_length:.6f}",
        "--seed", str(int(seed)),
        "--xml-validation", "never",
        "--duration-log.disable", "true",
        "--no-warnings", "true",
    ]  # fmt: skip
    if lanechange_duration is not None:
        args += ["--lanechange.duration", f"{lanechange_duration:g}"]
    if lateral_resolution is not None:
        args += ["--lateral-resolution", f"{lateral_resolution:g}", "--lanechange.duration", "0"]
    return args


def file_digest(path: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of a file: the log's fingerprint of the network it was recorded on."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


_STEP_PATTERN = re.compile(rb"Step #(\d+(?:\.\d+)?)")


def _run_sumo(
    args: list[str],
    env: dict[str, str],
    log_path: Path,
    bar: Any,
    begin: float,
    timeout: float | None,
) -> int:
    """Run SUMO to its end and return its exit code; SUMO is stopped (its whole process group)
    on any exception here, KeyboardInterrupt and :class:`~emdp_drive._process.Terminated`
    included, and dies with this process on Linux (:func:`~emdp_drive._process.start_child`)."""
    with log_path.open("wb") as log:
        if bar is None:
            process = start_child(args, stdout=log, stderr=subprocess.STDOUT, env=env)
        else:
            process = start_child(args, stdout=subprocess.PIPE, stderr=log, env=env)
        try:
            if bar is not None:
                assert process.stdout is not None
                shown = 0.0
                for chunk in iter(lambda: process.stdout.read1(4096), b""):  # type: ignore[union-attr,attr-defined]
                    matches = _STEP_PATTERN.findall(chunk)
                    if matches:
                        simulated = float(matches[-1]) - begin
                        bar.update(max(0.0, simulated - shown))
                        shown = max(shown, simulated)
                    log.write(chunk)
            try:
                return process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                raise ConfigError(
                    f"SUMO ran longer than timeout={timeout} s; record a shorter duration"
                ) from None
        finally:
            stop_child(process)
            if process.stdout is not None:
                process.stdout.close()


@functools.lru_cache(maxsize=4)
def _sumo_version(binary: str) -> str:
    """The version line of ``sumo --version`` (e.g. ``Eclipse SUMO sumo 1.28.0``)."""
    try:
        out = subprocess.run(
            [binary, "--version"], capture_output=True, text=True, timeout=30, check=False
        ).stdout
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    first = out.strip().splitlines()[:1]
    return first[0].strip() if first else "unknown"
