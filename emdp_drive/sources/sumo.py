"""SUMO traffic as :class:`~emdp_drive.log_replay.DrivingLog`: FCD reader, vehicle types, lanes,
and recording by running the ``sumo`` binary.

Conversion at the boundary (SUMO -> project contract):

* SUMO's ``x, y`` is the centre of the *front bumper*; ``angle`` is a compass angle in degrees
  (0 = north, clockwise). Here ``heading = radians(90 - angle)`` wrapped to [-pi, pi) (CCW from
  +x) and ``centre = front - length / 2 * (cos heading, sin heading)``.
* Box sizes come from the vehicle types: explicit ``vtypes`` first, then ``<vType>`` elements in
  the route/additional files (their ``length``/``width``, else the defaults of their
  ``vClass``), then SUMO's built-in type ids (``DEFAULT_VEHTYPE``...), then ``default_size``
  (SUMO's passenger car, 5.0 m x 1.8 m). Types that fell back to ``default_size`` are listed in
  ``metadata["size_fallback_types"]``.
* A vehicle exists at the timesteps that list it: before insertion, after arrival and while
  teleporting it is ``valid = False``.

Lane changes are continuous only when SUMO simulates them so: :func:`record_sumo` passes
``--lanechange.duration 3`` by default (the lateral move takes 3 s instead of one step);
``lateral_resolution`` switches to the sublane model instead.
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import shutil
import subprocess
import tempfile
from array import array
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_path
from .._process import sigterm_raises, start_child, stop_child
from ..errors import ConfigError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits
from ..log_replay import DrivingLog
from ..road import RoadGeometry
from ._stream import as_buffer, parse_float, scatter, stream_xml

__all__ = [
    "DEFAULT_LANE_WIDTH",
    "DEFAULT_VEHICLE_SIZE",
    "SUMO_DEFAULT_TYPES",
    "SUMO_VCLASS_SIZES",
    "SumoScenario",
    "find_sumo_binary",
    "list_scenarios",
    "read_fcd",
    "read_sumo_net",
    "read_vtypes",
    "record_sumo",
    "resolve_scenario",
]

DEFAULT_VEHICLE_SIZE = (5.0, 1.8)
"""(length [m], width [m]) of SUMO's default passenger car, the last fallback for box sizes."""

DEFAULT_LANE_WIDTH = 3.2
"""SUMO's lane width [m] when a ``<lane>`` of a net.xml has no ``width`` attribute."""

SUMO_VCLASS_SIZES: dict[str, tuple[float, float]] = {
    "passenger": (5.0, 1.8),
    "private": (5.0, 1.8),
    "taxi": (5.0, 1.8),
    "evehicle": (5.0, 1.8),
    "hov": (5.0, 1.8),
    "vip": (5.0, 1.8),
    "army": (5.0, 1.8),
    "authority": (5.0, 1.8),
    "custom1": (5.0, 1.8),
    "custom2": (5.0, 1.8),
    "ignoring": (5.0, 1.8),
    "emergency": (6.5, 2.16),
    "delivery": (6.5, 2.16),
    "truck": (7.1, 2.4),
    "trailer": (16.5, 2.55),
    "bus": (12.0, 2.5),
    "coach": (14.0, 2.6),
    "motorcycle": (2.2, 0.9),
    "moped": (2.1, 0.78),
    "bicycle": (1.6, 0.65),
    "scooter": (1.2, 0.5),
    "pedestrian": (0.215, 0.478),
    "wheelchair": (1.2, 0.72),
    "tram": (22.0, 2.4),
    "rail_urban": (109.5, 3.0),
    "subway": (109.5, 3.0),
    "rail": (135.0, 2.84),
    "rail_electric": (200.0, 2.95),
    "ship": (17.0, 4.0),
    "container": (6.096, 2.438),
    "drone": (0.5, 0.5),
    "aircraft": (72.7, 79.8),
}
"""Default (length [m], width [m]) of a ``<vType>`` by ``vClass``, as SUMO 1.28 reports them
(``traci.vehicletype.getLength/getWidth`` of a vType with only ``vClass`` set; see SUMO's
"Vehicle Type Parameter Defaults" page). Unlisted classes use the passenger values, as SUMO
does."""

SUMO_DEFAULT_TYPES: dict[str, str] = {
    "DEFAULT_VEHTYPE": "passenger",
    "DEFAULT_TAXITYPE": "taxi",
    "DEFAULT_BIKETYPE": "bicycle",
    "DEFAULT_PEDTYPE": "pedestrian",
    "DEFAULT_RAILTYPE": "rail",
    "DEFAULT_CONTAINERTYPE": "container",
}
"""SUMO's built-in vType ids and their vClass."""

COORDINATE_LIMIT = DEFAULT_LIMITS.max_abs_position
"""|x|, |y| beyond this [m] are rejected as corrupt (Earth-sized maps stay far below)."""
SPEED_LIMIT = DEFAULT_LIMITS.max_abs_speed
"""|speed| beyond this [m/s] is rejected as corrupt."""
ANGLE_LIMIT = DEFAULT_LIMITS.max_abs_heading
"""|angle| beyond this [deg] is rejected as corrupt."""

_FCD_FIX = (
    "SUMO writes this attribute in every <vehicle> of --fcd-output; re-record without "
    "--fcd-output.attributes restricting it, or repair the file"
)
_SCENARIOS_DIR = Path(__file__).resolve().parents[1] / "scenarios"


# -- vehicle types --------------------------------------------------------------------------------


def read_vtypes(paths: Iterable[str | os.PathLike[str]]) -> dict[str, tuple[float, float]]:
    """(length [m], width [m]) of every ``<vType>`` in SUMO route/additional files (streamed).

    A vType without ``length``/``width`` takes the default of its ``vClass``
    (:data:`SUMO_VCLASS_SIZES`, passenger when absent). Non-positive or non-numeric sizes raise
    :class:`LogFormatError` naming the file and line.
    """
    sizes: dict[str, tuple[float, float]] = {}
    for path in paths:
        source = str(path)

        def start(tag: str, attrs: dict[str, str], line: int, source: str = source) -> None:
            if tag != "vType":
                return
            type_id = attrs.get("id")
            if not type_id:
                raise LogFormatError(
                    f"{where(source, 'id', line)}<vType> without an id; give every vType an id"
                )
            vclass = attrs.get("vClass", "passenger")
            default_length, default_width = SUMO_VCLASS_SIZES.get(vclass, DEFAULT_VEHICLE_SIZE)
            fix = "vType sizes are positive numbers in metres"
            size = []
            for key, default in (("length", default_length), ("width", default_width)):
                value = parse_float(
                    attrs,
                    key,
                    source=source,
                    line=line,
                    element="vType",
                    limit=DEFAULT_LIMITS.max_size,
                    fix=fix,
                    default=default,
                )
                if value <= 0:
                    raise LogFormatError(
                        f"{where(source, key, line)}<vType id={type_id!r}> {key}={value} "
                        f"must be > 0; {fix}"
                    )
                size.append(value)
            sizes[type_id] = (size[0], size[1])

        stream_xml(path, start, what="a SUMO route or additional file with <vType> elements")
    return sizes


# -- network lanes --------------------------------------------------------------------------------


def read_sumo_net(path: str | os.PathLike[str], *, internal: bool = True) -> RoadGeometry:
    """The lanes of a SUMO ``net.xml`` (streamed) as a :class:`RoadGeometry`.

    Every ``<lane>`` of a vehicle edge becomes one polyline from its ``shape`` (x, y [m], z
    dropped) with its ``width`` [m] (:data:`DEFAULT_LANE_WIDTH` when absent) and its ``speed``
    limit [m/s] (0 = unknown when absent). Junction-internal
    lanes (``function="internal"``) are kept when ``internal`` (vehicles drive on them inside
    intersections); pedestrian crossings, walking areas and pedestrian-only lanes are dropped.
    """
    source = str(path)
    lanes: list[np.ndarray] = []
    widths: list[float] = []
    speeds: list[float] = []
    lane_ids: list[str] = []
    state = {"root": False, "edge_function": ""}

    def start(tag: str, attrs: dict[str, str], line: int) -> None:
        if not state["root"]:
            if tag != "net":
                raise LogFormatError(
                    f"{where(source, None, line)}root element is <{tag}>, not <net>; pass a SUMO "
                    "network (.net.xml written by netconvert or netgenerate)"
                )
            state["root"] = True
            return
        if tag == "edge":
            state["edge_function"] = attrs.get("function", "normal")
            return
        if tag != "lane":
            return
        function = state["edge_function"]
        if function in ("crossing", "walkingarea") or (function == "internal" and not internal):
            return
        if attrs.get("allow") == "pedestrian":
            return
        lane_id = attrs.get("id", f"lane@{line}")
        shape = attrs.get("shape")
        if shape is None:
            raise LogFormatError(
                f"{where(source, 'shape', line)}<lane id={lane_id!r}> has no shape; re-build "
                "the network with netconvert"
            )
        try:
            points = np.array(
                [[float(c) for c in point.split(",")[:2]] for point in shape.split()],
                np.float64,
            )
        except ValueError:
            raise LogFormatError(
                f"{where(source, 'shape', line)}<lane id={lane_id!r}> shape is not a list of "
                "'x,y' points; re-build the network with netconvert"
            ) from None
        if points.ndim != 2 or points.shape[0] < 2 or points.shape[1] != 2:
            raise LogFormatError(
                f"{where(source, 'shape', line)}<lane id={lane_id!r}> needs >= 2 'x,y' points"
            )
        if not np.all(np.abs(points) <= COORDINATE_LIMIT):
            raise LogFormatError(
                f"{where(source, 'shape', line)}<lane id={lane_id!r}> has non-finite or huge "
                "coordinates"
            )
        width = parse_float(
            attrs,
            "width",
            source=source,
            line=line,
            element="lane",
            limit=1e3,
            fix="lane widths are positive numbers in metres",
            default=DEFAULT_LANE_WIDTH,
        )
        if width <= 0:
            raise LogFormatError(f"{where(source, 'width', line)}lane width must be > 0")
        speed = parse_float(
            attrs,
            "speed",
            source=source,
            line=line,
            element="lane",
            limit=150.0,
            fix="lane speeds are non-negative numbers in m/s",
            default=0.0,
        )
        lanes.append(points)
        widths.append(width)
        speeds.append(max(speed, 0.0))
        lane_ids.append(lane_id)

    def end(tag: str, line: int) -> None:
        if tag == "edge":
            state["edge_function"] = ""

    stream_xml(path, start, end, what="a SUMO network (<net>)")
    if not lanes:
        raise LogFormatError(f"{source}: the network has no vehicle lanes")
    max_points = max(points.shape[0] for points in lanes)
    centerline = np.zeros((len(lanes), max_points, 2), np.float64)
    point_valid = np.zeros((len(lanes), max_points), bool)
    for index, points in enumerate(lanes):  # one pass over lanes to pad them, not a hot path
        count = points.shape[0]
        centerline[index, :count] = points
        centerline[index, count:] = points[-1]
        point_valid[index, :count] = True
    return RoadGeometry(
        centerline=centerline,
        point_valid=point_valid,
        width=widths,
        lane_ids=lane_ids,
        speed_limit=speeds,
    )


# -- FCD ------------------------------------------------------------------------------------------


class _FcdParser:
    """Streaming state of :func:`read_fcd`: one record per ``<vehicle>`` in compact arrays."""

    def __init__(
        self, source: str, step_length: float | None, limits: Limits = DEFAULT_LIMITS
    ) -> None:
        self.source = source
        self.step_length = step_length
        self.limits = limits
        self.root_seen = False
        self.in_timestep = False
        self.in_vehicle = False
        self.times = array("d")
        self.timestep_lines = array("q")
        self.step = array("q")
        self.column = array("q")
        self.type_index = array("q")
        self.x = array("d")
        self.y = array("d")
        self.angle = array("d")
        self.speed = array("d")
        self.ids: dict[str, int] = {}
        self.types: dict[str, int] = {}
        self.present: set[str] = set()
        self.last_lane: dict[int, tuple[str, str]] = {}
        self.lane_changes: dict[int, int] = {}
        self.lines_total = 0

    def _time_tolerance(self, dt: float) -> float:
        # SUMO rounds times to 1 ms or finer: allow that much, never more than a quarter step
        return min(1.0e-3, 0.25 * dt) + 1e-9

    def start(self, tag: str, attrs: dict[str, str], line: int) -> None:
        source = self.source
        if not self.root_seen:
            if tag != "fcd-export":
                raise LogFormatError(
                    f"{where(source, None, line)}root element is <{tag}>, not <fcd-export>; this "
                    "is not SUMO FCD output. Record one with `sumo --fcd-output FILE` (or "
                    "emdp-drive record sumo)"
                )
            self.root_seen = True
            return
        if tag == "timestep":
            self._start_timestep(attrs, line)
        elif tag == "vehicle":
            self._start_vehicle(attrs, line)
        # <person>, <container> and unknown elements are not road vehicles: skipped

    def end(self, tag: str, line: int) -> None:
        if tag == "timestep":
            self.in_timestep = False
        elif tag == "vehicle":
            self.in_vehicle = False

    def _start_timestep(self, attrs: dict[str, str], line: int) -> None:
        source = self.source
        if self.in_timestep:
            raise LogFormatError(
                f"{where(source, 'timestep', line)}<timestep> inside another <timestep>; the "
                "previous one was not closed (a cut or duplicated line?); repair the file"
            )
        time = parse_float(
            attrs,
            "time",
            source=source,
            line=line,
            element="timestep",
            limit=self.limits.max_abs_time,
            fix="every <timestep> of SUMO FCD output carries its time [s]",
        )
        times = self.times
        count = len(times)
        if count:
            previous = times[-1]
            if not time > previous:
                raise LogFormatError(
                    f"{where(source, 'time', line)}timestep time={time:g} s does not increase "
                    f"(previous {previous:g} s); timesteps must be in time order without "
                    "repeats: repair the file or re-record it"
                )
            dt = self.step_length if self.step_length is not None else None
            if dt is None and count >= 2:
                dt = times[1] - times[0]
            if dt is not None:
                expected = times[0] + count * dt
                if abs(time - expected) > self._time_tolerance(dt):
                    raise LogFormatError(
                        f"{where(source, 'time', line)}timestep time={time:g} s breaks the "
                        f"regular step of {dt:g} s (expected {expected:g} s); the FCD must have "
                        "one <timestep> per step: record without --fcd-output.skip-empty and "
                        "with a constant --device.fcd.period, or pass the right step_length"
                    )
        times.append(time)
        self.timestep_lines.append(line)
        self.present = set()
        self.in_timestep = True

    def _start_vehicle(self, attrs: dict[str, str], line: int) -> None:
        source = self.source
        if not self.in_timestep:
            raise LogFormatError(
                f"{where(source, 'vehicle', line)}<vehicle> outside a <timestep>; FCD vehicles "
                "belong to the enclosing timestep (a cut or deleted line?); repair the file"
            )
        if self.in_vehicle:
            raise LogFormatError(
                f"{where(source, 'vehicle', line)}<vehicle> inside another <vehicle>; repair "
                "the file"
            )
        self.in_vehicle = True
        vehicle_id = attrs.get("id")
        if not vehicle_id:
            raise LogFormatError(f"{where(source, 'id', line)}<vehicle> has no 'id'; {_FCD_FIX}")
        if len(vehicle_id) > self.limits.max_id_length:
            raise LogFormatError(
                f"{where(source, 'id', line)}vehicle id of {len(vehicle_id)} characters, beyond "
                f"Limits.max_id_length={self.limits.max_id_length}; repair the file"
            )
        if vehicle_id in self.present:
            raise LogFormatError(
                f"{where(source, 'id', line)}vehicle {vehicle_id!r} appears twice in the "
                f"timestep at time {self.times[-1]:g} s; every vehicle is listed once per "
                "timestep: remove the duplicate line or re-record"
            )
        self.present.add(vehicle_id)
        x = parse_float(
            attrs,
            "x",
            source=source,
            line=line,
            element="vehicle",
            limit=self.limits.max_abs_position,
            fix=_FCD_FIX,
        )
        y = parse_float(
            attrs,
            "y",
            source=source,
            line=line,
            element="vehicle",
            limit=self.limits.max_abs_position,
            fix=_FCD_FIX,
        )
        angle = parse_float(
            attrs,
            "angle",
            source=source,
            line=line,
            element="vehicle",
            limit=self.limits.max_abs_heading,
            fix=_FCD_FIX,
        )
        speed = parse_float(
            attrs,
            "speed",
            source=source,
            line=line,
            element="vehicle",
            limit=self.limits.max_abs_speed,
            fix=_FCD_FIX,
        )
        column = self.ids.setdefault(vehicle_id, len(self.ids))
        type_name = attrs.get("type", "DEFAULT_VEHTYPE")
        self.step.append(len(self.times) - 1)
        self.column.append(column)
        self.type_index.append(self.types.setdefault(type_name, len(self.types)))
        self.x.append(x)
        self.y.append(y)
        self.angle.append(angle)
        self.speed.append(speed)
        lane = attrs.get("lane")
        if lane is not None:
            edge, _, index = lane.rpartition("_")
            previous = self.last_lane.get(column)
            if previous is not None and previous[0] == edge and previous[1] != index:
                self.lane_changes[column] = self.lane_changes.get(column, 0) + 1
            self.last_lane[column] = (edge, index)

    def finish_times(self) -> tuple[float, float]:
        """(t0 [s], dt [s]) of the timesteps, checked to lie on one regular grid."""
        source = self.source
        times = as_buffer(self.times, np.float64)
        if times.size == 0:
            raise LogFormatError(
                f"{where(source, 'timestep')}the FCD has no <timestep>; the simulation wrote "
                "no steps (check its --begin/--end) or the file is cut"
            )
        if times.size == 1:
            if self.step_length is None:
                raise LogFormatError(
                    f"{where(source, 'timestep')}only one <timestep>: the step cannot be "
                    "inferred; record at least two steps or pass step_length"
                )
            return float(times[0]), float(self.step_length)
        if self.step_length is not None:
            return float(times[0]), float(self.step_length)
        # SUMO rounds the printed times, so fit the grid to all of them, then check each
        steps = np.arange(times.size)
        dt = float(np.round((times[-1] - times[0]) / (times.size - 1), 9))
        residual = np.abs(times - (times[0] + steps * dt))
        worst = int(np.argmax(residual))
        if residual[worst] > self._time_tolerance(dt):
            raise LogFormatError(
                f"{where(source, 'time', int(self.timestep_lines[worst]))}timestep "
                f"time={times[worst]:g} s is off the regular step of {dt:g} s by "
                f"{residual[worst]:.2g} s; record with a constant step (no "
                "--fcd-output.skip-empty) or pass step_length"
            )
        return float(times[0]), dt


def read_fcd(
    path: str | os.PathLike[str],
    *,
    vtypes: Mapping[str, tuple[float, float]] | None = None,
    route_files: Sequence[str | os.PathLike[str]] = (),
    net_file: str | os.PathLike[str] | None = None,
    ego: str | None = "ego",
    step_length: float | None = None,
    default_size: tuple[float, float] = DEFAULT_VEHICLE_SIZE,
    metadata: Mapping[str, Any] | None = None,
    progress: bool = False,
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """Stream-parse SUMO ``--fcd-output`` XML (plain or gzipped) into a :class:`DrivingLog`.

    Args:
        path: the FCD file (``.xml`` or gzip, detected by content).
        vtypes: ``{type id: (length [m], width [m])}``; overrides the route files.
        route_files: SUMO route/additional files whose ``<vType>`` give box sizes.
        net_file: a ``net.xml`` whose lanes become ``log.road``.
        ego: id of the default ego when present in the log (``log.ego``), else ``log.ego`` is
            None.
        step_length: the simulation step [s]; inferred from the timesteps when None.
        default_size: (length [m], width [m]) for types found nowhere (SUMO's passenger car).
        metadata: extra JSON facts merged into ``log.metadata``.
        progress: show a tqdm progress bar over the file's bytes (if tqdm is installed).
        limits: value and size limits (:class:`~emdp_drive.limits.Limits`); the grid's size is
            checked against them before it is allocated.

    Returns a log of T timesteps x N vehicles (columns in order of first appearance) with box
    centres and headings per the module docstring; ``metadata["lane_changes"]`` counts, per
    vehicle id, the changes of lane index within one edge as SUMO reports them in ``lane``.

    Raises :class:`LogFormatError` naming the file, line and fix for: a wrong root element,
    malformed or truncated XML (plain or gzip), a ``<vehicle>`` outside a ``<timestep>``,
    duplicate vehicle ids within a timestep, missing or non-numeric ``time/id/x/y/angle/speed``,
    non-finite or absurd values, and timesteps that are not a regular, increasing grid.
    """
    source = str(path)
    if step_length is not None and not (
        np.isfinite(step_length) and limits.min_dt <= step_length <= limits.max_dt
    ):
        raise ConfigError(
            f"read_fcd: 'step_length' must lie in Limits.min_dt..max_dt = {limits.min_dt:g}.."
            f"{limits.max_dt:g} s, got {step_length}"
        )
    parser = _FcdParser(source, step_length, limits)
    bar = _progress_bar(
        progress, total=_file_size(path), unit="B", desc=f"reading {Path(path).name}"
    )
    try:
        stream_xml(
            path,
            parser.start,
            parser.end,
            what="SUMO FCD output (<fcd-export><timestep><vehicle .../>)",
            on_chunk=None if bar is None else (lambda offset: bar.update(offset - bar.n)),
        )
    finally:
        if bar is not None:
            bar.close()
    if not parser.root_seen:
        raise LogFormatError(f"{source}: no <fcd-export> root element; this is not SUMO FCD output")
    t0, dt = parser.finish_times()
    if not parser.ids:
        raise LogFormatError(
            f"{where(source, 'vehicle')}the FCD lists no vehicle; simulate longer or check that "
            "vehicles are inserted (see SUMO's warnings)"
        )

    sizes = dict(read_vtypes(route_files))
    sizes.update(vtypes or {})
    fallback: list[str] = []
    type_names = list(parser.types)
    type_length = np.empty(len(type_names))
    type_width = np.empty(len(type_names))
    for index, name in enumerate(type_names):
        if name in sizes:
            size = sizes[name]
        elif name in SUMO_DEFAULT_TYPES:
            size = SUMO_VCLASS_SIZES[SUMO_DEFAULT_TYPES[name]]
        else:
            size = default_size
            fallback.append(name)
        type_length[index], type_width[index] = size

    shape = (len(parser.times), len(parser.ids))
    limits.check_grid(source, *shape, records=len(parser.step) + len(parser.times))
    step = as_buffer(parser.step, np.int64)
    column = as_buffer(parser.column, np.int64)
    kind = as_buffer(parser.type_index, np.int64)
    heading = np.radians(90.0 - as_buffer(parser.angle, np.float64))
    length = type_length[kind]
    half = 0.5 * length
    centre_x = as_buffer(parser.x, np.float64) - half * np.cos(heading)
    centre_y = as_buffer(parser.y, np.float64) - half * np.sin(heading)
    valid = np.zeros(shape, bool)
    valid[step, column] = True
    ids = list(parser.ids)
    lane_changes = {ids[c]: int(n) for c, n in sorted(parser.lane_changes.items())}
    meta: dict[str, Any] = {
        "source": "sumo-fcd",
        "fcd_file": Path(path).name,
        "units": "x, y [m] box centre; heading [rad, CCW from +x]; speed [m/s]; dt [s]",
        "lane_changes": lane_changes,
        "vehicle_types": {
            name: [float(type_length[i]), float(type_width[i])] for i, name in enumerate(type_names)
        },
        "size_fallback_types": fallback,
    }
    meta.update(metadata or {})
    road = read_sumo_net(net_file) if net_file is not None else None
    return DrivingLog.create(
        x=scatter(step, column, centre_x, shape),
        y=scatter(step, column, centre_y, shape),
        heading=scatter(step, column, heading, shape),
        speed=scatter(step, column, as_buffer(parser.speed, np.float64), shape),
        length=scatter(step, column, length, shape, fill=default_size[0]),
        width=scatter(step, column, type_width[kind], shape, fill=default_size[1]),
        valid=valid,
        ids=ids,
        dt=dt,
        t0=t0,
        ego=ego if ego is not None and ego in parser.ids else None,
        metadata=meta,
        road=road,
        source=source,
        limits=limits,
    )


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
    if lanechange_duration is not None and lateral_resolution is not None:
        raise ConfigError(
            "record_sumo: choose one lane-change model: 'lanechange_duration' (simple model) or "
            "'lateral_resolution' (sublane model), not both"
        )
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"record_sumo: 'seed' must be a non-negative int, got {seed!r}")
    binary = find_sumo_binary("sumo")
    keep = Path(fcd_out) if fcd_out is not None else None
    with sigterm_raises(), tempfile.TemporaryDirectory(prefix="emdp_sumo_") as tmp:
        args = [binary]
        if files.config_file is not None:
            args += ["-c", str(files.config_file)]
        else:
            args += ["-n", str(files.net_file), "-r", ",".join(str(p) for p in files.route_files)]
            if files.additional_files:
                args += ["-a", ",".join(str(p) for p in files.additional_files)]
        end = begin + duration + 0.5 * step_length  # so the last step at begin + duration runs
        args += [
            "--begin", f"{begin:.6f}",
            "--end", f"{end:.6f}",
            "--step-length", f"{step_length:.6f}",
            "--seed", str(int(seed)),
            "--fcd-output", "",  # set below: the temp folder's file or a temp beside fcd_out
            "--precision", "6",
            "--xml-validation", "never",
            "--duration-log.disable", "true",
            "--no-warnings", "true",
        ]  # fmt: skip
        if lanechange_duration is not None:
            args += ["--lanechange.duration", f"{lanechange_duration:g}"]
        if lateral_resolution is not None:
            args += [
                "--lateral-resolution",
                f"{lateral_resolution:g}",
                "--lanechange.duration",
                "0",
            ]
        bar = _progress_bar(progress, total=duration, unit="s", desc=f"sumo {files.name}")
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
        }
        return read_fcd(
            fcd_path,
            route_files=[*files.route_files, *files.additional_files],
            net_file=files.net_file if with_road else None,
            ego=ego,
            step_length=step_length,
            metadata=metadata,
        )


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


def _file_size(path: str | os.PathLike[str]) -> int | None:
    try:
        return Path(path).stat().st_size
    except OSError:
        return None


def _progress_bar(enabled: bool, **kwargs: Any) -> Any:
    """A tqdm bar when ``enabled`` and tqdm is importable, else None."""
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(**kwargs)
