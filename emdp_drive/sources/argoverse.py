"""Argoverse 2 motion-forecasting scenarios (scenario Parquet + map JSON) as
:class:`~emdp_drive.driving_log.DrivingLog`.

Spec: the Argoverse 2 motion-forecasting dataset
(https://argoverse.github.io/user-guide/datasets/motion_forecasting.html; the ``av2`` package's
``av2/datasets/motion_forecasting/scenario_serialization.py`` and ``av2/map/map_api.py``). A
scenario folder holds ``scenario_<id>.parquet`` and ``log_map_archive_<id>.json``.

Scenario columns read (one row per track per step; others ignored):

=====================  ===========================================================================
``scenario_id``        the scenario's id -> ``metadata["scenario"]``
``track_id``           the track's id (text; the autonomous vehicle is ``"AV"``) -> ``log.ids``
``object_type``        ``vehicle``, ``bus``, ``motorcyclist`` -> vehicle; ``pedestrian``;
                       ``cyclist``, ``riderless_bicycle`` -> cyclist; ``static``, ``background``,
                       ``construction``, ``unknown`` -> other (``log.agent_type``)
``object_category``    0 fragment, 1 unscored, 2 scored, 3 focal -> ``metadata["scored_tracks"]``
``timestep``           step index (10 Hz: 110 steps, 5 s observed + 6 s to forecast)
``position_x/_y``      [m] the track's centre in the city frame
``heading``            [rad, CCW from +x]
``velocity_x/_y``      [m/s]; ``speed = |velocity|``
``observed``           bool, inside the observed history -> ``metadata["observed_steps"]``
``focal_track_id``     the focal agent's id -> ``metadata["focal_track"]`` and first ego candidate
``city``               -> ``metadata["city"]``
=====================  ===========================================================================

AV2 gives no box sizes: each type gets :data:`ARGOVERSE_SIZES` (listed in
``metadata["box_sizes"]``). A track is valid at the steps that have a row.

Map (``lane_segments`` of the JSON archive; ``pedestrian_crossings`` and ``drivable_areas`` are
counted in ``metadata["map_features"]``): each lane segment's ``left_lane_boundary`` and
``right_lane_boundary`` (lists of ``{x, y, z}`` [m]) are resampled to the same number of points
by arc length; the centre line is their mean and the lane width the median distance between
them (the av2 API's ``compute_midpoint_line`` does the same). No archive beside the scenario
(and no ``map_file=``): ``log.road`` is None, ``metadata["map_missing"]`` says what was looked for
where, and a :class:`UserWarning` says what to put there.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..driving_log import DrivingLog
from ..errors import ConfigError, EmdpError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits, check_limits
from ._dataset import (
    COORDINATE_LIMIT,
    SPEED_LIMIT,
    agent_kind,
    check_values,
    first_repeat,
    grid_shape,
    json_number,
    lanes_to_road,
    resample_polyline,
    warn_map_missing,
)
from ._stream import LOG_UNITS, factorize, read_json_file, read_parquet_table, records_to_log

__all__ = ["ARGOVERSE_DT", "ARGOVERSE_SIZES", "find_map", "read_argoverse", "read_argoverse_map"]

ARGOVERSE_DT = 0.1
"""Step of AV2 motion forecasting [s] (10 Hz)."""

ARGOVERSE_SIZES: dict[str, tuple[float, float]] = {
    "vehicle": (4.7, 2.0),
    "bus": (12.0, 2.6),
    "motorcyclist": (2.2, 0.9),
    "cyclist": (1.8, 0.7),
    "riderless_bicycle": (1.8, 0.7),
    "pedestrian": (0.6, 0.6),
}
"""(length [m], width [m]) given to each AV2 ``object_type`` (the dataset has no sizes);
other types get 1 x 1 m."""

_REQUIRED = (
    "track_id",
    "timestep",
    "position_x",
    "position_y",
    "heading",
    "velocity_x",
    "velocity_y",
)
_FIX = (
    "re-export the scenario with the av2 package "
    "(scenario_serialization.serialize_argoverse_scenario_parquet)"
)
_TYPE_KIND = {"bus": "vehicle", "motorcyclist": "vehicle", "riderless_bicycle": "cyclist"}


def read_argoverse(
    path: str | os.PathLike[str],
    *,
    ego: str | None = None,
    map_file: str | os.PathLike[str] | None = None,
    with_road: bool = True,
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """Read an AV2 ``scenario_<id>.parquet`` (and its ``log_map_archive_*.json``) into a log.

    Args:
        path: the scenario Parquet (columns in the module docstring).
        ego: the default ego's track id; default ``"AV"`` (the recording car), else the focal
            track.
        map_file: the map archive; default the ``log_map_archive_*.json`` beside ``path``
            (:func:`find_map`); no map found means ``log.road`` is None,
            ``metadata["map_missing"]`` (what was looked for where) and a
            :class:`UserWarning`.
        with_road: read the map's lane segments into ``log.road``.
        limits: value, id and grid limits and the reading budget
            (:class:`~emdp_drive.limits.Limits`); the Parquet file is read row group by row
            group within it, the grid checked before it is allocated.

    ``metadata``: ``source`` (``"argoverse2"``), ``scenario``, ``city``, ``focal_track``,
    ``ego_candidates`` (focal, then scored tracks), ``observed_steps``, ``box_sizes``,
    ``map_file``, ``map_features``, ``map_missing`` (only when no map was found).

    Raises :class:`LogFormatError` naming the file, the 0-based row, the column and the fix.
    """
    source = str(path)
    check_limits(limits, "read_argoverse")
    try:
        import pyarrow as pa
    except ImportError:
        raise ConfigError(
            "reading Argoverse 2 needs pyarrow: `pip install emdp_drive[data]`"
        ) from None
    table, _ = read_parquet_table(
        path, limits=limits, what="an Argoverse 2 scenario", max_rows=limits.max_cells
    )
    names = table.column_names
    missing = [name for name in _REQUIRED if name not in names]
    if missing:
        raise LogFormatError(
            f"{where(source, missing[0])}missing column(s) {missing}; an AV2 scenario has "
            f"{', '.join(_REQUIRED)}; {_FIX}"
        )
    try:
        return _scenario(table, pa, source, ego, map_file, with_road, limits)
    except EmdpError:
        raise
    except UnicodeDecodeError as exc:
        raise LogFormatError(f"{source}: text that is not UTF-8 ({exc.reason}); {_FIX}") from None
    except (pa.ArrowException, TypeError, ValueError, OverflowError) as exc:
        raise LogFormatError(f"{source}: unreadable column ({exc}); {_FIX}") from None


def _numeric(table: Any, pa: Any, name: str, source: str) -> np.ndarray:
    column = table.column(name)
    if not (pa.types.is_floating(column.type) or pa.types.is_integer(column.type)):
        raise LogFormatError(
            f"{where(source, name)}has type {column.type}, expected numbers; {_FIX}"
        )
    if column.null_count:
        row = int(np.flatnonzero(column.is_null().to_numpy(zero_copy_only=False))[0])
        raise LogFormatError(f"{where(source, name)}row {row} is null; fill or drop the row")
    return column.to_numpy().astype(np.float64)


def _text(table: Any, name: str, source: str, default: str | None = None) -> np.ndarray:
    if name not in table.column_names:
        if default is None:
            raise LogFormatError(f"{where(source, name)}missing column; {_FIX}")
        return np.full(table.num_rows, default, dtype=object)
    column = table.column(name)
    if column.null_count:
        row = int(np.flatnonzero(column.is_null().to_numpy(zero_copy_only=False))[0])
        raise LogFormatError(f"{where(source, name)}row {row} is null; give every row a value")
    return np.asarray([str(v) for v in column.to_pylist()], dtype=object)


def _scenario(
    table: Any,
    pa: Any,
    source: str,
    ego: str | None,
    map_file: str | os.PathLike[str] | None,
    with_road: bool,
    limits: Limits,
) -> DrivingLog:
    if table.num_rows == 0:
        raise LogFormatError(f"{source}: the scenario has no rows; {_FIX}")

    def row(index: int) -> str:
        return f"row {index}"

    values = {name: _numeric(table, pa, name, source) for name in _REQUIRED[1:]}
    for name, limit in (
        ("position_x", min(COORDINATE_LIMIT, limits.max_abs_position)),
        ("position_y", min(COORDINATE_LIMIT, limits.max_abs_position)),
        ("heading", limits.max_abs_heading),
        ("velocity_x", min(SPEED_LIMIT, limits.max_abs_speed)),
        ("velocity_y", min(SPEED_LIMIT, limits.max_abs_speed)),
        ("timestep", limits.max_steps),
    ):
        check_values(
            values[name],
            None,
            limit=limit,
            source=source,
            field=name,
            locate=row,
            fix="fix the value or drop the row",
        )
    timestep = values["timestep"]
    step = timestep.astype(np.int64)
    bad = (step != timestep) | (step < 0)
    if bad.any():
        index = int(np.flatnonzero(bad)[0])
        raise LogFormatError(
            f"{where(source, 'timestep')}row {index}: {timestep[index]} is not a step index "
            f"(0, 1, 2...); {_FIX}"
        )
    track = _text(table, "track_id", source)
    long_ids = [i for i, v in enumerate(track) if len(v) > limits.max_id_length]
    if long_ids:
        raise LogFormatError(
            f"{where(source, 'track_id')}row {long_ids[0]} holds an id of "
            f"{len(track[long_ids[0]])} characters, beyond Limits.max_id_length="
            f"{limits.max_id_length}; {_FIX}"
        )
    ids, first_row, column = factorize(track)  # columns in order of first appearance
    shape = grid_shape(
        source, step, len(ids), limits, step_field="timestep", grid_field="timestep/track_id",
        unit="step",
    )  # fmt: skip
    index = first_repeat(step, column, shape[1])
    if index is not None:
        raise LogFormatError(
            f"{where(source, 'track_id')}row {index}: track {str(ids[column[index]])!r} appears twice "
            f"at timestep {step[index]}; keep one row per track and step"
        )
    types = _text(table, "object_type", source, default="vehicle")
    track_types = [str(types[i]).lower() for i in first_row]
    kinds = [_TYPE_KIND.get(t, agent_kind(t)) for t in track_types]
    sizes = np.array([ARGOVERSE_SIZES.get(t, (1.0, 1.0)) for t in track_types])
    valid = np.zeros(shape, bool)
    valid[step, column] = True
    speed = np.hypot(values["velocity_x"], values["velocity_y"])
    scenario_ids = _text(table, "scenario_id", source, default=Path(source).stem)
    focal = _text(table, "focal_track_id", source, default="")
    city = _text(table, "city", source, default="")
    focal_id = str(focal[0]) if str(focal[0]) in ids else None
    candidates = [] if focal_id is None else [focal_id]
    if "object_category" in table.column_names:
        category = _numeric(table, pa, "object_category", source)
        scored = sorted({ids[c] for c in column[category >= 2]} - set(candidates))
        candidates += scored
    observed_steps = None
    if "observed" in table.column_names:
        observed = table.column("observed").to_numpy(zero_copy_only=False).astype(bool)
        observed_steps = int(step[observed].max()) + 1 if observed.any() else 0
    if ego is None:
        ego = "AV" if "AV" in ids else focal_id
    elif ego not in ids:
        raise ConfigError(f"{source}: ego {ego!r} is not a track_id of the scenario")
    road, counts, used_map, missing = None, {}, None, None
    if with_road:
        used_map = Path(map_file) if map_file is not None else find_map(source)
        if used_map is not None:
            road, counts = read_argoverse_map(used_map, limits=limits)
        else:
            folder = Path(source).parent
            missing = warn_map_missing(
                source,
                f"log_map_archive_*.json in {folder}",
                f"Put the scenario's log_map_archive_{scenario_ids[0]}.json beside it (AV2 ships "
                "both in the scenario's folder), or pass map_file=, or with_road=False to read "
                "the tracks alone.",
                stacklevel=4,  # _scenario <- read_argoverse <- its caller
            )
    metadata = {
        "source": "argoverse2",
        "scenario": str(scenario_ids[0]),
        "file": Path(source).name,
        "city": str(city[0]),
        "focal_track": focal_id,
        "ego_candidates": candidates,
        "observed_steps": observed_steps,
        "object_types": dict(zip(ids, track_types, strict=True)),
        "box_sizes": "ARGOVERSE_SIZES by object_type (AV2 has no sizes)",
        "map_file": None if used_map is None else used_map.name,
        "map_features": counts,
        **({} if missing is None else {"map_missing": missing}),
        "units": LOG_UNITS,
    }
    return records_to_log(
        source,
        step,
        column,
        valid,
        x=values["position_x"],
        y=values["position_y"],
        heading=values["heading"],
        speed=speed,
        length=sizes[column, 0],
        width=sizes[column, 1],
        ids=ids,
        dt=ARGOVERSE_DT,
        ego=ego,
        metadata=metadata,
        road=road,
        limits=limits,
        agent_type=kinds,
    )


def find_map(scenario: str | os.PathLike[str]) -> Path | None:
    """The ``log_map_archive_*.json`` beside a scenario file (the one naming the scenario's id
    when there are several), or None."""
    folder = Path(scenario).parent
    found = sorted(folder.glob("log_map_archive_*.json"))
    if len(found) <= 1:
        return found[0] if found else None
    scenario_id = Path(scenario).stem.removeprefix("scenario_")
    named = [path for path in found if scenario_id in path.name]
    return named[0] if named else found[0]


def _boundary(value: Any, source: str, field: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) < 2:
        raise LogFormatError(f"{where(source, field)}must be a list of >= 2 {{x, y, z}} points")
    for index, point in enumerate(value):
        if not isinstance(point, dict) or not all(json_number(point.get(k)) for k in ("x", "y")):
            raise LogFormatError(
                f"{where(source, f'{field}[{index}]')}{str(point)[:60]} is not an {{x, y, z}} "
                "point with numbers"
            )
    points = np.array([[point["x"], point["y"]] for point in value], np.float64)
    if not np.all(np.abs(points) <= COORDINATE_LIMIT):
        raise LogFormatError(f"{where(source, field)}non-finite or huge coordinates")
    return points


def read_argoverse_map(
    path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS
) -> tuple[Any, dict[str, int]]:
    """The lane segments of an AV2 ``log_map_archive_*.json`` as a
    :class:`~emdp_drive.road.RoadGeometry` (None without lanes) and the count of each map
    feature kind; see the module docstring for the construction. The JSON is read within
    ``limits`` (size, depth, numbers)."""
    source = str(path)
    try:
        archive = read_json_file(
            path, limits=limits, what="an Argoverse 2 map archive (JSON)",
            fix="check map_file= or re-download the map archive",
        )  # fmt: skip
    except LogFormatError as exc:
        if "no such file" in str(exc):
            raise LogFormatError(f"{source}: no such map file; check map_file=") from None
        raise
    if not isinstance(archive, dict) or not isinstance(archive.get("lane_segments", {}), dict):
        raise LogFormatError(
            f"{where(source, 'lane_segments')}the archive must be an object whose lane_segments "
            "map ids to segments"
        )
    counts = {
        key: len(archive[key])
        for key in ("lane_segments", "pedestrian_crossings", "drivable_areas")
        if isinstance(archive.get(key), (dict, list))
    }
    polylines, widths, lane_ids = [], [], []
    for key, segment in archive.get("lane_segments", {}).items():
        label = f"lane_segments[{key}]"
        if not isinstance(segment, dict):
            raise LogFormatError(f"{where(source, label)}is not an object")
        left = _boundary(segment.get("left_lane_boundary"), source, f"{label}.left_lane_boundary")
        right = _boundary(
            segment.get("right_lane_boundary"), source, f"{label}.right_lane_boundary"
        )
        count = max(left.shape[0], right.shape[0], 2)
        left, right = resample_polyline(left, count), resample_polyline(right, count)
        width = float(np.median(np.hypot(*(left - right).T)))
        polylines.append(0.5 * (left + right))
        widths.append(max(width, 0.1))
        lane_ids.append(str(segment.get("id", key)))
    return lanes_to_road(polylines, lane_ids, widths=widths), counts
