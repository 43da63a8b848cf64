"""Waymo Open Motion scenarios in the JSON layout of Nocturne and GPUDrive, as
:class:`~emdp_drive.driving_log.DrivingLog`.

Spec: the Waymo Open Motion Dataset ``Scenario`` proto (``scenario.proto`` in
github.com/waymo-research/waymo-open-dataset, with its ``ObjectState`` / ``Track`` /
``MapFeature`` messages) as Nocturne's and GPUDrive's ``waymo_to_json`` conversion writes it:
one ``.json`` file per scenario.

Keys read (anything else is ignored):

======================================  ===========================================================
``scenario_id`` (or ``name``)           the scenario's id -> ``metadata["scenario"]``
``objects``                             list of tracks, one per road user
``objects[i].id``                       the track id (an int in WOMD) -> ``log.ids`` (text)
``objects[i].type``                     ``vehicle`` / ``pedestrian`` / ``cyclist`` (``TYPE_*`` also
                                        read); anything else -> ``"other"`` (``log.agent_type``)
``objects[i].position[t]``              ``{x, y, z}`` [m] box centre at step t (z dropped);
                                        Nocturne's layout: ``position = {x: [...], y: [...]}``
``objects[i].heading[t]``               [rad, CCW from +x] box heading at step t (GPUDrive);
                                        [deg] in Nocturne's layout (``heading_unit``)
``objects[i].velocity[t]``              ``{x, y}`` [m/s] velocity (Nocturne: ``{x: [...], y:
                                        [...]}``); ``speed = |velocity|``
``objects[i].valid[t]``                 bool: the object was observed at step t (invalid steps hold
                                        placeholders such as -10000 and are never read)
``objects[i].length`` / ``width``       [m] box size (one per track)
``roads``                               list of map features
``roads[j].type``                       ``lane`` (kept as a lane centre line), ``road_line``,
                                        ``road_edge``, ``crosswalk``, ``stop_sign``,
                                        ``speed_bump``, ``driveway`` (counted in
                                        ``metadata["map_features"]``)
``roads[j].geometry``                   list of ``{x, y, z}`` [m] polyline points
``roads[j].id`` / ``map_element_id``    the feature's id -> ``road.lane_ids``
``metadata.sdc_track_index``            index into ``objects`` of the autonomous car (the
                                        default ego)
``metadata.tracks_to_predict``          ``[{track_index, difficulty}]`` (or ints; top-level key read
                                        too): ego candidates -> ``metadata["ego_candidates"]`` (ids)
``metadata.objects_of_interest``        ids -> ``metadata["objects_of_interest"]``
======================================  ===========================================================

WOMD steps are 0.1 s (91 steps: 1 s history, the current step, 8 s future); ``dt`` is a
parameter for other layouts. Lanes carry no width in WOMD: every lane gets ``lane_width``
(:data:`~emdp_drive.sources._dataset.DEFAULT_LANE_WIDTH`, 3.7 m). Validity gaps stay gaps.
"""

from __future__ import annotations

import os
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..driving_log import AGENT_TYPES, DrivingLog
from ..errors import ConfigError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits
from ._dataset import (
    COORDINATE_LIMIT,
    DEFAULT_LANE_WIDTH,
    SIZE_LIMIT,
    SPEED_LIMIT,
    agent_kind,
    json_number,
    lanes_to_road,
    unique_ids,
)
from ._stream import LOG_UNITS, read_json_file

__all__ = ["WAYMO_DT", "read_waymo_json", "scenario_to_log"]

WAYMO_DT = 0.1
"""Step of the Waymo Open Motion Dataset [s] (10 Hz)."""

_FIX = "re-export the scenario with the Nocturne/GPUDrive waymo-to-JSON script"


def read_waymo_json(
    path: str | os.PathLike[str],
    *,
    ego: str | int | None = None,
    dt: float = WAYMO_DT,
    lane_width: float = DEFAULT_LANE_WIDTH,
    agent_types: Collection[str] | None = None,
    with_road: bool = True,
    heading_unit: str = "auto",
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """Read one Waymo Open Motion scenario JSON (plain or gzipped) into a :class:`DrivingLog`.

    Args:
        path: the scenario ``.json`` (see the module docstring for the keys).
        ego: the default ego as a track id (str) or ``objects`` index (int); default the SDC
            (``metadata.sdc_track_index``).
        dt: step [s] (WOMD: 0.1).
        lane_width: width given to every lane [m] (WOMD has none).
        agent_types: keep only these of :data:`~emdp_drive.driving_log.AGENT_TYPES` (default
            all; the ego is always kept).
        with_road: read the ``lane`` features into ``log.road``.
        heading_unit: ``"rad"``, ``"deg"`` or ``"auto"``: degrees for Nocturne's layout
            (``position`` as ``{x: [...], y: [...]}``, headings in degrees, as Nocturne's C++
            reads them), radians for GPUDrive's (``position`` as a list of ``{x, y, z}``).
        limits: value, id and grid limits and the reading budget
            (:class:`~emdp_drive.limits.Limits`): the JSON is read and decoded within it.

    Columns are the ``objects`` in file order; ``metadata`` holds ``source``
    (``"waymo-json"``), ``scenario``, ``file``, ``sdc`` (the SDC's id), ``ego_candidates``
    (ids of ``tracks_to_predict``), ``objects_of_interest``, ``track_index`` (the ``objects``
    index of every column) and ``map_features`` (count per road type).

    Raises :class:`LogFormatError` naming the file, the element (``objects[3].position[17]``),
    the key and the fix for malformed JSON, missing keys, wrong types, non-finite or absurd
    values, tracks of different lengths, duplicate ids and non-positive sizes.
    """
    source = str(path)
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"read_waymo_json: 'dt' must be > 0 s, got {dt}")
    if not (np.isfinite(lane_width) and lane_width > 0):
        raise ConfigError(f"read_waymo_json: 'lane_width' must be > 0 m, got {lane_width}")
    if heading_unit not in ("auto", "rad", "deg"):
        raise ConfigError(
            f"read_waymo_json: 'heading_unit' must be 'auto', 'rad' or 'deg', got {heading_unit!r}"
        )
    if agent_types is not None and not set(agent_types) <= set(AGENT_TYPES):
        raise ConfigError(
            f"read_waymo_json: 'agent_types' must be a subset of {AGENT_TYPES}, got "
            f"{sorted(agent_types)}"
        )
    scenario = _load_json(path, source, limits)
    return scenario_to_log(
        scenario,
        source,
        ego=ego,
        dt=dt,
        lane_width=lane_width,
        agent_types=agent_types,
        with_road=with_road,
        heading_unit=heading_unit,
        limits=limits,
    )


def scenario_to_log(
    scenario: Any,
    source: str,
    *,
    ego: str | int | None = None,
    dt: float = WAYMO_DT,
    lane_width: float = DEFAULT_LANE_WIDTH,
    agent_types: Collection[str] | None = None,
    with_road: bool = True,
    heading_unit: str = "rad",
    kind: str = "waymo-json",
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """One scenario in the JSON layout (already parsed: dicts and lists) as a log; ``source``
    names it in errors, ``kind`` is ``metadata["source"]``, ``limits`` bounds ids, values and
    the grid. :func:`read_waymo_json` and the
    TFRecord reader (:mod:`.waymo_tfrecord`, which decodes the protobuf into this layout) share
    it."""
    if not isinstance(scenario, dict):
        raise LogFormatError(
            f"{source}: the JSON root is a {type(scenario).__name__}, not an object with "
            f"'objects' and 'roads'; {_FIX}"
        )
    objects = scenario.get("objects")
    if not isinstance(objects, list) or not objects:
        raise LogFormatError(
            f"{where(source, 'objects')}missing, empty or not a list; a scenario lists its road "
            f"users under 'objects'; {_FIX}"
        )
    meta = scenario.get("metadata") if isinstance(scenario.get("metadata"), dict) else {}
    tracks = [
        _track(item, index, source, heading_unit, limits) for index, item in enumerate(objects)
    ]
    num_steps = tracks[0]["valid"].shape[0]
    for index, track in enumerate(tracks):
        if track["valid"].shape[0] != num_steps:
            raise LogFormatError(
                f"{where(source, f'objects[{index}].valid')}has {track['valid'].shape[0]} steps, "
                f"objects[0] has {num_steps}; every track of a scenario covers the same steps"
            )
    if num_steps < 2:
        raise LogFormatError(
            f"{where(source, 'objects[0].valid')}only {num_steps} step; a log needs at least two"
        )
    ids = [track["id"] for track in tracks]
    unique_ids(ids, source, "objects[].id")

    sdc_index = _index(meta.get("sdc_track_index"), len(tracks), source, "metadata.sdc_track_index")
    if ego is None:
        ego_index = sdc_index
    elif isinstance(ego, (int, np.integer)) and not isinstance(ego, bool):
        ego_index = _index(int(ego), len(tracks), source, "ego")
        if ego_index is None:
            raise ConfigError(f"{source}: ego index {ego} out of range 0..{len(tracks) - 1}")
    else:
        if str(ego) not in ids:
            raise ConfigError(f"{source}: ego {ego!r} is not a track id of the scenario")
        ego_index = ids.index(str(ego))
    if ego_index is not None and not tracks[ego_index]["valid"].any():
        ego_index = None  # an SDC never observed cannot be the default ego
    to_predict = meta.get("tracks_to_predict", scenario.get("tracks_to_predict", []))
    candidates = []
    for entry in to_predict if isinstance(to_predict, list) else []:
        raw = entry.get("track_index") if isinstance(entry, dict) else entry
        index = _index(raw, len(tracks), source, "tracks_to_predict")
        if index is not None:
            candidates.append(ids[index])
    interest = meta.get("objects_of_interest", scenario.get("objects_of_interest", []))
    interest = [str(i) for i in interest] if isinstance(interest, list) else []

    keep = [
        index
        for index, track in enumerate(tracks)
        if agent_types is None or track["kind"] in agent_types or index == ego_index
    ]
    shape = (num_steps, len(keep))
    limits.check_grid(source, *shape, field="objects[].valid")
    arrays = {name: np.zeros(shape) for name in ("x", "y", "heading", "speed")}
    valid = np.zeros(shape, bool)
    length = np.ones(len(keep))
    width = np.ones(len(keep))
    for column, index in enumerate(keep):  # per track at conversion time
        track = tracks[index]
        valid[:, column] = track["valid"]
        arrays["x"][:, column] = track["x"]
        arrays["y"][:, column] = track["y"]
        arrays["heading"][:, column] = track["heading"]
        arrays["speed"][:, column] = np.hypot(track["vx"], track["vy"])
        if track["valid"].any():
            length[column], width[column] = track["length"], track["width"]
    road, road_counts = (None, {}) if not with_road else _road(scenario, source, lane_width)
    scenario_id = scenario.get("scenario_id", scenario.get("name", Path(source).stem))
    metadata: dict[str, Any] = {
        "source": kind,
        "scenario": str(scenario_id),
        "file": Path(source).name,
        "sdc": None if sdc_index is None else ids[sdc_index],
        "ego_candidates": candidates,
        "objects_of_interest": interest,
        "track_index": keep,
        "map_features": road_counts,
        "layout": "nocturne" if any(t["nocturne"] for t in tracks) else "gpudrive",
        "units": LOG_UNITS,
    }
    return DrivingLog.create(
        **arrays,
        length=length,
        width=width,
        valid=valid,
        ids=[ids[i] for i in keep],
        dt=dt,
        ego=None if ego_index is None else keep.index(ego_index),
        metadata=metadata,
        road=road,
        source=source,
        limits=limits,
        agent_type=[tracks[i]["kind"] for i in keep],
    )


def _load_json(path: str | os.PathLike[str], source: str, limits: Limits = DEFAULT_LIMITS) -> Any:
    """The parsed JSON of ``path`` (plain or gzip), read and decoded within ``limits``, or a
    :class:`LogFormatError` saying why not."""
    return read_json_file(
        path, limits=limits, what="a Waymo Open Motion scenario JSON",
        fix=f"the file is cut or corrupt; {_FIX}",
    )  # fmt: skip


def _index(value: Any, count: int, source: str, field: str) -> int | None:
    """An index into ``objects`` or None when absent; :class:`LogFormatError` when malformed."""
    if value is None:
        return None
    if not json_number(value) or int(value) != value or not 0 <= int(value) < count:
        raise LogFormatError(
            f"{where(source, field)}{value!r} is not an index into 'objects' (0..{count - 1}); "
            f"{_FIX}"
        )
    return int(value)


def _track(
    item: Any, index: int, source: str, heading_unit: str, limits: Limits = DEFAULT_LIMITS
) -> dict[str, Any]:
    """One ``objects`` entry as arrays, every key checked."""
    label = f"objects[{index}]"
    if not isinstance(item, dict):
        raise LogFormatError(f"{where(source, label)}is not an object; {_FIX}")
    valid_raw = item.get("valid")
    if not isinstance(valid_raw, list) or not all(isinstance(v, bool) for v in valid_raw):
        raise LogFormatError(
            f"{where(source, f'{label}.valid')}must be a list of true/false per step; {_FIX}"
        )
    valid = np.array(valid_raw, bool)
    steps = valid.shape[0]
    nocturne = isinstance(item.get("position"), dict)
    x, y = _series(item.get("position"), steps, source, f"{label}.position")
    vx, vy = _series(item.get("velocity"), steps, source, f"{label}.velocity")
    heading = _numbers(item.get("heading"), steps, source, f"{label}.heading")
    if heading_unit == "deg" or (heading_unit == "auto" and nocturne):
        heading = np.radians(heading)
    for name, values, limit in (
        ("position", x, COORDINATE_LIMIT),
        ("position", y, COORDINATE_LIMIT),
        ("heading", heading, 1e6),
        ("velocity", vx, SPEED_LIMIT),
        ("velocity", vy, SPEED_LIMIT),
    ):
        bad = valid & ~(np.abs(values) <= limit)
        if bad.any():
            t = int(np.flatnonzero(bad)[0])
            raise LogFormatError(
                f"{where(source, f'{label}.{name}[{t}]')}value {float(values[t])} is non-finite or "
                f"beyond ±{limit:g} at a valid step; fix it or mark the step invalid"
            )
    sizes = []
    for key in ("length", "width"):
        value = item.get(key)
        if not json_number(value) or not abs(value) <= SIZE_LIMIT:
            raise LogFormatError(
                f"{where(source, f'{label}.{key}')}{value!r} is not a box size in metres; {_FIX}"
            )
        if value <= 0 and valid.any():
            raise LogFormatError(
                f"{where(source, f'{label}.{key}')}{value!r} must be > 0 m for an observed "
                "object; give it its box size or drop it"
            )
        sizes.append(float(value))
    raw_id = item.get("id", index)
    if not isinstance(raw_id, (str, int)) or isinstance(raw_id, bool):
        raise LogFormatError(
            f"{where(source, f'{label}.id')}{str(raw_id)[:40]!r} is not a track id; {_FIX}"
        )
    if len(str(raw_id)) > limits.max_id_length:
        raise LogFormatError(
            f"{where(source, f'{label}.id')}a track id of {len(str(raw_id))} characters, beyond "
            f"Limits.max_id_length={limits.max_id_length}; {_FIX}"
        )
    return {
        "id": str(raw_id),
        "kind": agent_kind(item.get("type", "vehicle")),
        "valid": valid,
        "x": x,
        "y": y,
        "vx": vx,
        "vy": vy,
        "heading": heading,
        "length": sizes[0],
        "width": sizes[1],
        "nocturne": nocturne,
    }


def _series(value: Any, steps: int, source: str, field: str) -> tuple[np.ndarray, np.ndarray]:
    """x and y per step from GPUDrive's list of ``{x, y}`` or Nocturne's ``{x: [...], y: [...]}``
    (the layout is the value's own type)."""
    if isinstance(value, dict):
        return (
            _numbers(value.get("x"), steps, source, f"{field}.x"),
            _numbers(value.get("y"), steps, source, f"{field}.y"),
        )
    return _points(value, steps, source, field, ("x", "y"))


def _numbers(value: Any, steps: int, source: str, field: str) -> np.ndarray:
    """A list of ``steps`` JSON numbers as float64."""
    if not isinstance(value, list) or len(value) != steps:
        got = len(value) if isinstance(value, list) else type(value).__name__
        raise LogFormatError(
            f"{where(source, field)}must be a list of {steps} numbers (one per 'valid' step), got "
            f"{got}; {_FIX}"
        )
    for t, item in enumerate(value):
        if not json_number(item) or (isinstance(item, int) and abs(item) > 1e300):
            raise LogFormatError(
                f"{where(source, f'{field}[{t}]')}{str(item)[:40]} is not a number; {_FIX}"
            )
    return np.array(value, np.float64)


def _points(
    value: Any, steps: int | None, source: str, field: str, keys: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """A list of ``{x, y, ...}`` points as two float64 arrays (``steps`` long when given)."""
    if not isinstance(value, list) or (steps is not None and len(value) != steps):
        got = len(value) if isinstance(value, list) else type(value).__name__
        want = f"{steps} " if steps is not None else ""
        raise LogFormatError(
            f"{where(source, field)}must be a list of {want}{{x, y}} points, got {got}; {_FIX}"
        )
    try:
        first = [point[keys[0]] for point in value]
        second = [point[keys[1]] for point in value]
        arrays = np.array(first, np.float64), np.array(second, np.float64)
        if all(json_number(v) for v in first) and all(json_number(v) for v in second):
            return arrays
    except (TypeError, KeyError, ValueError, IndexError, OverflowError):
        pass
    for t, point in enumerate(value):  # slow path, only to name the bad element
        if not isinstance(point, Mapping):
            raise LogFormatError(f"{where(source, f'{field}[{t}]')}{point!r} is not {{x, y}}")
        for key in keys:
            number = point.get(key)
            if not json_number(number) or (isinstance(number, int) and abs(number) > 1e300):
                raise LogFormatError(
                    f"{where(source, f'{field}[{t}].{key}')}{str(number)[:40]} is not a number; "
                    f"{_FIX}"
                )
    raise LogFormatError(f"{where(source, field)}malformed points; {_FIX}")  # pragma: no cover


def _road(
    scenario: Mapping[str, Any], source: str, lane_width: float
) -> tuple[Any, dict[str, int]]:
    """The ``lane`` features as a RoadGeometry, and the count of every feature type."""
    roads = scenario.get("roads", [])
    if not isinstance(roads, list):
        raise LogFormatError(f"{where(source, 'roads')}must be a list of map features; {_FIX}")
    counts: dict[str, int] = {}
    polylines: list[np.ndarray] = []
    lane_ids: list[str] = []
    for index, feature in enumerate(roads):
        label = f"roads[{index}]"
        if not isinstance(feature, dict):
            raise LogFormatError(f"{where(source, label)}is not an object; {_FIX}")
        kind = str(feature.get("type", "unknown"))
        counts[kind] = counts.get(kind, 0) + 1
        if kind.lower() not in ("lane", "type_lane"):
            continue
        x, y = _points(feature.get("geometry"), None, source, f"{label}.geometry", ("x", "y"))
        points = np.stack([x, y], -1)
        if not np.all(np.abs(points) <= COORDINATE_LIMIT):
            raise LogFormatError(
                f"{where(source, f'{label}.geometry')}non-finite or huge coordinates; {_FIX}"
            )
        if points.shape[0] < 2:
            counts["lane_too_short"] = counts.get("lane_too_short", 0) + 1
            continue
        polylines.append(points)
        lane_ids.append(str(feature.get("id", feature.get("map_element_id", index))))
    road = lanes_to_road(polylines, lane_ids, widths=[lane_width] * len(polylines))
    return road, counts
