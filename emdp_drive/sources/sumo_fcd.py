"""SUMO floating-car data (``--fcd-output``) as :class:`~emdp_drive.driving_log.DrivingLog`: the
streaming FCD parser and the box sizes of SUMO's vehicle types.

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
"""

from __future__ import annotations

import os
from array import array
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._progress import optional_bar
from ..driving_log import DrivingLog
from ..errors import ConfigError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits
from ._stream import LOG_UNITS, as_buffer, parse_float, records_to_log, stream_xml
from .sumo_net import read_sumo_net

__all__ = [
    "ANGLE_LIMIT",
    "DEFAULT_VEHICLE_SIZE",
    "FCD_RECORD_BYTES",
    "SPEED_LIMIT",
    "SUMO_DEFAULT_TYPES",
    "SUMO_VCLASS_SIZES",
    "centre_to_sumo",
    "read_fcd",
    "read_vtypes",
    "sumo_to_centre",
]

FCD_RECORD_BYTES = 128
"""Bytes [B] one FCD vehicle entry takes while :func:`read_fcd` holds it: seven 8-byte columns
in growing arrays (up to twice their length) and the box-centre conversion."""

DEFAULT_VEHICLE_SIZE = (5.0, 1.8)
"""(length [m], width [m]) of SUMO's default passenger car, the last fallback for box sizes."""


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


SPEED_LIMIT = DEFAULT_LIMITS.max_abs_speed
"""|speed| beyond this [m/s] is rejected as corrupt."""
ANGLE_LIMIT = DEFAULT_LIMITS.max_abs_heading
"""|angle| beyond this [deg] is rejected as corrupt."""


_FCD_FIX = (
    "SUMO writes this attribute in every <vehicle> of --fcd-output; re-record without "
    "--fcd-output.attributes restricting it, or repair the file"
)


# -- the pose conversion at the boundary ------------------------------------------------------


def sumo_to_centre(
    x: ArrayLike, y: ArrayLike, angle: ArrayLike, length: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """SUMO's front-bumper centre ``x, y`` [m] and compass ``angle`` [deg, 0 = north,
    clockwise] of vehicles ``length`` [m] long -> box centre ``x, y`` [m] and heading [rad,
    CCW from +x] (not wrapped; :class:`DrivingLog` wraps)."""
    heading = np.radians(90.0 - np.asarray(angle, np.float64))
    half = 0.5 * np.asarray(length, np.float64)
    return (
        np.asarray(x, np.float64) - half * np.cos(heading),
        np.asarray(y, np.float64) - half * np.sin(heading),
        heading,
    )


def centre_to_sumo(
    x: ArrayLike, y: ArrayLike, heading: ArrayLike, length: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`sumo_to_centre`: box centre and heading [rad, CCW from +x] -> front
    bumper ``x, y`` [m] and compass angle [deg] in [0, 360) (what ``moveToXY`` takes)."""
    heading = np.asarray(heading, np.float64)
    half = 0.5 * np.asarray(length, np.float64)
    angle = np.mod(90.0 - np.degrees(heading), 360.0)
    return (
        np.asarray(x, np.float64) + half * np.cos(heading),
        np.asarray(y, np.float64) + half * np.sin(heading),
        angle,
    )


# -- vehicle types --------------------------------------------------------------------------------


def read_vtypes(
    paths: Iterable[str | os.PathLike[str]], *, limits: Limits = DEFAULT_LIMITS
) -> dict[str, tuple[float, float]]:
    """(length [m], width [m]) of every ``<vType>`` in SUMO route/additional files (streamed).

    A vType without ``length``/``width`` takes the default of its ``vClass``
    (:data:`SUMO_VCLASS_SIZES`, passenger when absent). Non-positive or non-numeric sizes
    (beyond ``limits.max_size``) raise :class:`LogFormatError` naming the file and line; a
    gzipped file is inflated within ``limits``.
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
                    limit=limits.max_size,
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

        stream_xml(
            path,
            start,
            what="a SUMO route or additional file with <vType> elements",
            limits=limits,
        )
    return sizes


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
        limits = self.limits
        x, y, angle, speed = (
            parse_float(
                attrs, key, source=source, line=line, element="vehicle", limit=limit, fix=_FCD_FIX
            )
            for key, limit in (
                ("x", limits.max_abs_position),
                ("y", limits.max_abs_position),
                ("angle", limits.max_abs_heading),
                ("speed", limits.max_abs_speed),
            )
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
    bar = optional_bar(
        progress, total=_file_size(path), unit="B", desc=f"reading {Path(path).name}"
    )
    try:
        stream_xml(
            path,
            parser.start,
            parser.end,
            what="SUMO FCD output (<fcd-export><timestep><vehicle .../>)",
            on_chunk=None if bar is None else (lambda offset: bar.update(offset - bar.n)),
            limits=limits,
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

    sizes = dict(read_vtypes(route_files, limits=limits))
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
    length = type_length[kind]
    centre_x, centre_y, heading = sumo_to_centre(
        as_buffer(parser.x, np.float64),
        as_buffer(parser.y, np.float64),
        as_buffer(parser.angle, np.float64),
        length,
    )
    valid = np.zeros(shape, bool)
    valid[step, column] = True
    ids = list(parser.ids)
    lane_changes = {ids[c]: int(n) for c, n in sorted(parser.lane_changes.items())}
    meta: dict[str, Any] = {
        "source": "sumo-fcd",
        "fcd_file": Path(path).name,
        "units": LOG_UNITS,
        "lane_changes": lane_changes,
        "vehicle_types": {
            name: [float(type_length[i]), float(type_width[i])] for i, name in enumerate(type_names)
        },
        "size_fallback_types": fallback,
    }
    meta.update(metadata or {})
    road = read_sumo_net(net_file, limits=limits) if net_file is not None else None
    return records_to_log(
        source,
        step,
        column,
        valid,
        x=centre_x,
        y=centre_y,
        heading=heading,
        speed=as_buffer(parser.speed, np.float64),
        length=length,
        width=type_width[kind],
        ids=ids,
        dt=dt,
        t0=t0,
        ego=ego if ego is not None and ego in parser.ids else None,
        metadata=meta,
        road=road,
        limits=limits,
    )


def _file_size(path: str | os.PathLike[str]) -> int | None:
    try:
        return Path(path).stat().st_size
    except OSError:
        return None
