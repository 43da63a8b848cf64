"""highway-env runs as :class:`~emdp_drive.driving_log.DrivingLog`: every vehicle at the
*simulation* frequency, with the road's lanes.

highway-env steps its road ``simulation_frequency / policy_frequency`` times per ``env.step``
(``AbstractEnv._simulate``: ``road.act(); road.step(1 / simulation_frequency)``). The recorder
wraps that road's ``step`` so every simulation step is captured, including vehicles the env
spawns or removes between policy steps (``intersection-v0``).

Conventions:

* highway-env's ``position`` is already the box centre and ``heading`` is in radians from +x,
  turning the same way its kinematics integrate (``x += v cos(psi)``, ``y += v sin(psi)``), so
  poses are copied as they are (headings wrapped). Its renderer draws y downwards, which mirrors
  the picture but not the kinematics; the kinematic bicycle is mirror-symmetric.
* Vehicles have no ids: the controlled vehicle is ``"ego"`` and the others are ``"v0"``,
  ``"v1"``... in order of first appearance (keyed by object identity; the recorder keeps a
  reference to each so an identity is never reused). Static ``road.objects`` (obstacles) are
  recorded as ``"o0"``, ``"o1"``... with speed 0 when ``include_objects``.
* Vehicle *class* constants that an env overwrites (``intersection-v0`` tunes
  ``IDMVehicle.DISTANCE_WANTED``...) are restored after each recording, so a seed gives the
  same log whatever was recorded before in the process.
* The ego: with ``ego_driver="idm"`` (default) the controlled vehicle is swapped for an
  ``IDMVehicle`` at the same state, so it drives with IDM + MOBIL lane changes like the rest of
  the traffic and the env's action is ignored; with ``"idle"`` the env's own controlled vehicle
  receives the constant "IDLE" meta-action (keeps its lane and target speed) or a zero
  continuous action.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from .._progress import optional_bar
from ..driving_log import LOG_BUILD_CELL_BYTES, DrivingLog
from ..errors import ConfigError
from ..limits import DEFAULT_LIMITS, available_memory, largest_fitting, require_memory
from ..road import RoadGeometry
from ._dataset import pad_polylines
from ._stream import LOG_UNITS

__all__ = ["expected_vehicles", "lanes_to_road", "record_highway_env", "recording_bytes"]

LANE_SAMPLE_SPACING = 2.0
"""Distance [m] between the points sampled along curved lanes."""
MAX_LANE_POINTS = 2000
"""Cap on the points per sampled lane."""

CONFIG_CHECKS: dict[str, tuple[str, float, float]] = {
    "simulation_frequency": ("int", 1, 1000),
    "policy_frequency": ("number", 1e-3, 1000),
    "vehicles_count": ("int", 0, 10_000),
    "controlled_vehicles": ("int", 1, 1),
    "lanes_count": ("int", 1, 100),
    "duration": ("number", 1e-3, 1e7),
    "vehicles_density": ("number", 1e-6, 1e3),
}
"""Config keys checked before highway-env sees them: (kind, smallest, largest). highway-env
divides by the frequencies and loops over the counts without checking them; the recorder
follows the first controlled vehicle only."""


def check_config(config: Mapping[str, Any], source: str = "record_highway_env") -> None:
    """Raise :class:`ConfigError` naming the key when a known option of :data:`CONFIG_CHECKS`
    has the wrong type or range, or ``policy_frequency`` exceeds ``simulation_frequency``."""
    for key, (kind, smallest, largest) in CONFIG_CHECKS.items():
        if key not in config:
            continue
        value = config[key]
        is_int = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
        is_number = is_int or (isinstance(value, (float, np.floating)) and math.isfinite(value))
        if (kind == "int" and not is_int) or not is_number:
            expected = "an integer" if kind == "int" else "a finite number"
            raise ConfigError(f"{source}: config {key!r} must be {expected}, got {value!r}")
        if not smallest <= value <= largest:
            raise ConfigError(
                f"{source}: config {key!r} = {value!r} is outside {smallest:g}..{largest:g}"
            )
    if "simulation_frequency" in config and "policy_frequency" in config:
        if config["policy_frequency"] > config["simulation_frequency"]:
            raise ConfigError(
                f"{source}: config 'policy_frequency' = {config['policy_frequency']!r} exceeds "
                f"'simulation_frequency' = {config['simulation_frequency']!r}; highway-env "
                "would simulate no step per action"
            )


def _import_highway_env() -> Any:
    try:
        import gymnasium
        import highway_env  # noqa: F401  (registers the envs)
    except ImportError as exc:
        raise ConfigError(
            f"highway-env is not installed ({exc}); `pip install emdp_drive[highway]`"
        ) from None
    return gymnasium


def lanes_to_road(network: Any, spacing: float = LANE_SAMPLE_SPACING) -> RoadGeometry:
    """A highway-env ``RoadNetwork``'s lanes as a :class:`RoadGeometry`.

    Straight lanes keep their two end points; other lanes (sine, circular, poly) are sampled
    every ``spacing`` [m] along their centre line (at most :data:`MAX_LANE_POINTS`). Lane ids
    are ``"<from>-><to>:<index>"``; widths [m] are taken at mid-lane.
    """
    from highway_env.road.lane import StraightLane

    lines: list[np.ndarray] = []
    widths: list[float] = []
    lane_ids: list[str] = []
    for origin, targets in network.graph.items():
        for target, lanes in targets.items():
            for index, lane in enumerate(lanes):
                length = float(lane.length)
                if type(lane) is StraightLane:
                    stations = np.array([0.0, length])
                else:
                    count = int(np.clip(np.ceil(length / spacing) + 1, 2, MAX_LANE_POINTS))
                    stations = np.linspace(0.0, length, count)
                lines.append(np.array([lane.position(s, 0.0) for s in stations], np.float64))
                widths.append(float(lane.width_at(length / 2)))
                lane_ids.append(f"{origin}->{target}:{index}")
    if not lines:
        raise ConfigError("lanes_to_road: the road network has no lanes")
    centerline, point_valid = pad_polylines(lines)
    return RoadGeometry(
        centerline=centerline, point_valid=point_valid, width=widths, lane_ids=lane_ids
    )


class _Recorder:
    """Collects one snapshot of every road user per simulation step."""

    def __init__(self, include_objects: bool) -> None:
        self.include_objects = include_objects
        self.columns: dict[int, int] = {}
        self.names: list[str] = []
        self.keep_alive: list[Any] = []  # holds every recorded object so id() stays unique
        self.counts = {"v": 0, "o": 0}  # vehicles and objects named so far, by name prefix
        self.snapshots: list[tuple[np.ndarray, np.ndarray]] = []
        self.lane_of: dict[int, tuple[Any, Any, Any]] = {}
        self.lane_changes: dict[int, int] = {}
        self.crashed: set[int] = set()

    def _column(self, thing: Any, name: str | None) -> int:
        key = id(thing)
        column = self.columns.get(key)
        if column is None:
            column = len(self.names)
            self.columns[key] = column
            self.keep_alive.append(thing)
            self.names.append(name or "")
        return column

    def _columns(self, things: list[Any], prefix: str) -> list[int]:
        """The column of each of ``things``; one not seen before gets a new column named
        ``prefix`` and the number of those named before it (``v0, v1...``, ``o0, o1...``)."""
        columns = []
        for thing in things:  # per road user: highway-env keeps them as Python objects
            column = self.columns.get(id(thing))
            if column is None:
                column = self._column(thing, f"{prefix}{self.counts[prefix]}")
                self.counts[prefix] += 1
            columns.append(column)
        return columns

    def capture(self, road: Any, ego: Any) -> None:
        self._column(ego, "ego")
        vehicles = list(road.vehicles)
        objects = list(road.objects) if self.include_objects else []
        columns = self._columns(vehicles, "v") + self._columns(objects, "o")
        everyone = vehicles + objects
        # one attribute read per road user: highway-env keeps state in Python objects
        state = np.array(
            [
                (
                    t.position[0],
                    t.position[1],
                    t.heading,
                    t.speed if i < len(vehicles) else 0.0,
                    t.LENGTH,
                    t.WIDTH,
                )
                for i, t in enumerate(everyone)
            ],
            np.float64,
        ).reshape(-1, 6)
        self.snapshots.append((np.asarray(columns, np.int64), state))
        for column, vehicle in zip(columns, vehicles, strict=False):
            if getattr(vehicle, "crashed", False):
                self.crashed.add(column)
            lane = getattr(vehicle, "lane_index", None)
            if lane is None:
                continue
            previous = self.lane_of.get(column)
            if previous is not None and previous[:2] == lane[:2] and previous[2] != lane[2]:
                self.lane_changes[column] = self.lane_changes.get(column, 0) + 1
            self.lane_of[column] = lane

    def arrays(self) -> dict[str, np.ndarray]:
        shape = (len(self.snapshots), len(self.names))
        steps = np.concatenate(
            [np.full(cols.shape[0], t, np.int64) for t, (cols, _) in enumerate(self.snapshots)]
        )
        columns = np.concatenate([cols for cols, _ in self.snapshots])
        state = np.concatenate([s for _, s in self.snapshots])
        out: dict[str, np.ndarray] = {}
        for k, name in enumerate(("x", "y", "heading", "speed", "length", "width")):
            array = np.zeros(shape)
            array[steps, columns] = state[:, k]
            out[name] = array
        valid = np.zeros(shape, bool)
        valid[steps, columns] = True
        out["valid"] = valid
        return out


def record_highway_env(
    env_id: str = "highway-v0",
    duration: float = 40.0,
    seed: int = 0,
    *,
    config: Mapping[str, Any] | None = None,
    ego_driver: str = "idm",
    include_objects: bool = True,
    with_road: bool = True,
    progress: bool = False,
) -> DrivingLog:
    """Run a highway-env environment with its own IDM/MOBIL traffic and record every vehicle.

    Args:
        env_id: a registered highway-env id (``highway-v0``, ``merge-v0``, ``roundabout-v0``...).
        duration: simulated time to record [s]; the log has ``round(duration * f) + 1`` steps
            of ``dt = 1 / f`` with ``f = config["simulation_frequency"]`` (env default 15 Hz),
            fewer when the env terminates first (e.g. the ego crashes or arrives).
        seed: ``env.reset(seed=seed)``; the same seed gives the same log.
        config: overrides of the env's config (``vehicles_count``, ``simulation_frequency``...);
            ``duration`` is raised so the env does not truncate before the recording ends.
        ego_driver: ``"idm"`` or ``"idle"``; see the module docstring.
        include_objects: also record static ``road.objects`` (obstacles) as vehicles at rest.
        with_road: sample the road network's lanes into ``log.road``.
        progress: tqdm bar over simulated time (if tqdm is installed).

    ``metadata`` holds the env id, seed, frequencies, ego driver, lane changes per vehicle
    (lane index changes within one road segment) and the ids of vehicles that crashed.
    """
    gymnasium = _import_highway_env()
    if ego_driver not in ("idm", "idle"):
        raise ConfigError(
            f"record_highway_env: 'ego_driver' must be 'idm' or 'idle', got {ego_driver!r}"
        )
    if not (np.isfinite(duration) and duration > 0):
        raise ConfigError(f"record_highway_env: 'duration' must be > 0 s, got {duration}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"record_highway_env: 'seed' must be a non-negative int, got {seed!r}")
    if config is not None and not isinstance(config, Mapping):
        raise ConfigError(f"record_highway_env: 'config' must be a mapping, got {config!r}")
    overrides = dict(config or {})
    check_config(overrides)
    if not isinstance(env_id, str) or env_id not in gymnasium.registry:
        raise ConfigError(
            f"record_highway_env: unknown env {env_id!r}; use a highway-env id such as "
            "'highway-v0', 'merge-v0', 'roundabout-v0', 'intersection-v0'"
        )
    with _class_constants_restored():  # the env's constructor already resets (and may tune)
        try:
            env = gymnasium.make(env_id, config=overrides)
        except Exception as exc:  # highway-env checks nothing: name the config it choked on
            raise ConfigError(
                f"record_highway_env: {env_id!r} rejected the config {_jsonable(overrides)} "
                f"({type(exc).__name__}: {exc}); fix or drop the offending key"
            ) from None
        try:
            base = env.unwrapped
            if not hasattr(base, "road") or not hasattr(base, "configure"):
                raise ConfigError(
                    f"record_highway_env: {env_id!r} is not a highway-env environment"
                )
            if "duration" in base.config:  # some envs (merge-v0) have no time limit at all
                limit = float(overrides.get("duration", base.config["duration"]))
                overrides_for_env = {**overrides, "duration": max(limit, duration + 1.0)}
            else:
                overrides_for_env = overrides
            base.configure(overrides_for_env)
            check_config(base.config, f"record_highway_env: {env_id!r}")
            _check_recording_memory(base, env_id, duration, include_objects)
            return _record(
                env, env_id, duration, int(seed), overrides, ego_driver, include_objects,
                with_road, progress,
            )  # fmt: skip
        finally:
            env.close()


RECORD_VEHICLE_STEP_BYTES = 128
"""Bytes [B] one vehicle at one simulation step takes while the recorder holds it: its column
and float64 state in the step's snapshot (56 B), then their concatenation (64 B)."""
RECORD_STEP_BYTES = 320
"""Bytes [B] one simulation step's snapshot takes besides its vehicles (two arrays, a tuple)."""


def expected_vehicles(config: Mapping[str, Any], present: int, duration: float) -> int:
    """Vehicles (log columns) a highway-env run of ``duration`` [s] records, on the high side:
    the larger of ``present`` (the road users on the road after the env's reset) and what
    ``config`` asks for (``vehicles_count`` + ``controlled_vehicles`` +
    ``initial_vehicle_count`` + ``other_vehicles``), plus, for an env that spawns vehicles
    (``spawn_probability`` in its config: ``intersection-v0``), one per policy step
    (``ceil(duration x policy_frequency)``)."""
    asked = sum(
        int(config.get(key, 0) or 0)
        for key in (
            "vehicles_count",
            "controlled_vehicles",
            "initial_vehicle_count",
            "other_vehicles",
        )
    )
    spawned = 0
    if "spawn_probability" in config:
        spawned = math.ceil(duration * float(config.get("policy_frequency", 1)))
    return max(int(present), asked) + spawned


def recording_bytes(config: Mapping[str, Any], present: int, duration: float) -> int:
    """Bytes [B] a highway-env recording of ``duration`` [s] takes at its peak, on the high
    side: T = ``round(duration x simulation_frequency) + 1`` steps, N =
    :func:`expected_vehicles`, ``T x N x (LOG_BUILD_CELL_BYTES + RECORD_VEHICLE_STEP_BYTES)``
    (160 + 128 B: the log's grids and the snapshots; every vehicle counted at every step) plus
    ``T x RECORD_STEP_BYTES`` (320 B)."""
    steps = round(duration * float(config.get("simulation_frequency", 15))) + 1
    vehicles = expected_vehicles(config, present, duration)
    return steps * (
        vehicles * (LOG_BUILD_CELL_BYTES + RECORD_VEHICLE_STEP_BYTES) + RECORD_STEP_BYTES
    )


def _check_recording_memory(base: Any, env_id: str, duration: float, include_objects: bool) -> None:
    """Refuse, before the run starts, a recording that cannot fit in this machine's memory
    (:func:`recording_bytes`), naming the duration that would."""
    road = getattr(base, "road", None)
    present = 0
    if road is not None:
        present = len(road.vehicles) + (len(road.objects) if include_objects else 0)
    config = base.config
    need = recording_bytes(config, present, duration)
    if need <= available_memory():
        return
    fits = largest_fitting(lambda d: recording_bytes(config, present, d), duration)
    require_memory(
        need,
        f"record_highway_env: 'duration' = {duration:g} s of {env_id!r} at "
        f"{config.get('simulation_frequency', 15)} Hz with about "
        f"{expected_vehicles(config, present, duration)} vehicles",
        f"record a shorter 'duration' (--duration): about {fits:g} s fits",
    )


def _record(
    env: Any,
    env_id: str,
    duration: float,
    seed: int,
    overrides: dict[str, Any],
    ego_driver: str,
    include_objects: bool,
    with_road: bool,
    progress: bool,
) -> DrivingLog:
    from highway_env.vehicle.behavior import IDMVehicle

    try:
        env.reset(seed=seed)
    except (TypeError, ValueError, KeyError, IndexError, ZeroDivisionError, AttributeError) as exc:
        raise ConfigError(
            f"record_highway_env: {env_id!r} could not start with the config "
            f"{_jsonable(overrides)} ({type(exc).__name__}: {exc}); fix or drop the offending key"
        ) from None
    base = env.unwrapped
    frequency = float(base.config["simulation_frequency"])
    policy_frequency = float(base.config["policy_frequency"])
    steps_needed = round(duration * frequency)
    if steps_needed + 1 > DEFAULT_LIMITS.max_steps:
        raise ConfigError(
            f"record_highway_env: 'duration' = {duration:g} s at {frequency:g} Hz is "
            f"{steps_needed} steps, beyond Limits.max_steps={DEFAULT_LIMITS.max_steps}"
        )
    road = base.road
    ego = base.vehicle
    if ego_driver == "idm":
        idm = IDMVehicle(
            road,
            ego.position,
            heading=ego.heading,
            speed=ego.speed,
            target_lane_index=getattr(ego, "target_lane_index", None),
            target_speed=getattr(ego, "target_speed", None),
            route=getattr(ego, "route", None),
        )
        road.vehicles[road.vehicles.index(ego)] = idm
        base.controlled_vehicles[0] = idm
        ego = idm
    idle = _idle_action(base)
    recorder = _Recorder(include_objects)
    recorder.capture(road, ego)
    original_step = road.step

    def recording_step(dt: float) -> None:
        original_step(dt)
        recorder.capture(road, ego)

    road.step = recording_step  # instance attribute shadows Road.step for this run only
    bar = optional_bar(progress, total=duration, unit="s", desc=env_id)
    ended_early = None
    try:
        while len(recorder.snapshots) <= steps_needed:
            before = len(recorder.snapshots)
            _, _, terminated, _, _ = env.step(idle)
            if bar is not None:
                bar.update((len(recorder.snapshots) - before) / frequency)
            if terminated:
                ended_early = "terminated"
                break
    finally:
        road.step = original_step
        if bar is not None:
            bar.close()
    del recorder.snapshots[steps_needed + 1 :]
    arrays = recorder.arrays()
    names = recorder.names
    metadata = {
        "source": "highway-env",
        "env_id": env_id,
        "seed": seed,
        "simulation_frequency": frequency,
        "policy_frequency": policy_frequency,
        "ego_driver": ego_driver,
        "lane_changes": {names[c]: n for c, n in sorted(recorder.lane_changes.items())},
        "crashed": sorted(names[c] for c in recorder.crashed),
        "ended_early": ended_early,
        "highway_env_version": _version(),
        "config_overrides": _jsonable(overrides),
        "units": LOG_UNITS,
    }
    return DrivingLog.create(
        **arrays,
        ids=names,
        dt=1.0 / frequency,
        t0=0.0,
        ego="ego",
        metadata=metadata,
        road=lanes_to_road(road.network) if with_road else None,
        source=f"highway-env {env_id}",
    )


@contextlib.contextmanager
def _class_constants_restored() -> Iterator[None]:
    """Undo the env's writes to vehicle *class* constants when the run ends.

    Some envs tune traffic by assigning class attributes (``intersection-v0`` sets
    ``IDMVehicle.DISTANCE_WANTED``, ``COMFORT_ACC_MAX``, ``COMFORT_ACC_MIN``), which would leak
    into every later recording in the process and break "same seed, same log".
    """
    from highway_env.vehicle.objects import RoadObject

    classes, pending = [], [RoadObject]
    while pending:
        cls = pending.pop()
        classes.append(cls)
        pending.extend(cls.__subclasses__())
    saved = [
        (cls, {k: v for k, v in vars(cls).items() if k.isupper() and not callable(v)})
        for cls in classes
    ]
    try:
        yield
    finally:
        for cls, constants in saved:
            for key in [k for k in vars(cls) if k.isupper() and k not in constants]:
                delattr(cls, key)
            for key, value in constants.items():
                setattr(cls, key, value)


def _idle_action(base: Any) -> Any:
    """The constant action fed to ``env.step``: IDLE for meta-actions, zeros otherwise."""
    action_type = base.action_type
    indexes = getattr(action_type, "actions_indexes", None)
    if isinstance(indexes, dict) and "IDLE" in indexes:
        return indexes["IDLE"]
    space = base.action_space
    if hasattr(space, "shape") and space.shape:
        return np.zeros(space.shape, space.dtype)
    return 0


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("highway-env")
    except Exception:  # metadata missing in a source checkout
        return "unknown"


def _jsonable(value: Mapping[str, Any]) -> dict[str, Any]:
    try:
        return json.loads(json.dumps(dict(value)))
    except (TypeError, ValueError):
        return {key: repr(item) for key, item in value.items()}
