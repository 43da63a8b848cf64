"""INTERACTION dataset tracks (``vehicle_tracks_*.csv`` + ``pedestrian_tracks_*.csv``, and the
prediction splits with ``case_id``) as :class:`~emdp_drive.driving_log.DrivingLog`.

Spec: https://interaction-dataset.com/details-and-format (drone recordings at 10 Hz, local
map coordinates in metres). Columns (any order, names case-insensitive, others ignored):

=================  ===============================================================================
``case_id``        prediction splits only: the scenario (case) a row belongs to; one log per case
``track_id``       the track's id (``1, 2...`` for vehicles, ``P1, P2...`` for pedestrians)
``frame_id``       frame number (10 Hz)
``timestamp_ms``   time of the frame [ms]; the step grid is ``t0 + k * dt`` with ``dt`` = 0.1 s
``agent_type``     ``car``, ``truck`` -> vehicle; ``pedestrian/bicycle`` -> pedestrian, ``bicycle``
                   -> cyclist (``log.agent_type``)
``x``, ``y``       [m] box centre
``vx``, ``vy``     [m/s] velocity; ``speed = |velocity|``
``psi_rad``        [rad, CCW from +x] heading (vehicles; empty or absent for pedestrians, whose
                   heading is the direction of their velocity, held while they stand still)
``length``, ``width``  [m] box size (vehicles; pedestrians get :data:`DEFAULT_SIZES`)
=================  ===============================================================================

A track is valid at the frames that have a row; gaps stay gaps.

Map: the scenario's Lanelet2 map, read with :func:`~emdp_drive.sources.lanelet2.read_lanelet2`
into ``log.road``: the one passed as ``map=``, else the one :func:`find_map` finds in the
dataset's layout (``DR_USA_Intersection_EP0`` stands for any scenario)::

    INTERACTION-Dataset-DR-v1_2/
        maps/DR_USA_Intersection_EP0.osm           (and .osm_xy, local x/y)
        recorded_trackfiles/DR_USA_Intersection_EP0/vehicle_tracks_000.csv
                                                  pedestrian_tracks_000.csv
        train/DR_USA_Intersection_EP0_train.csv    (prediction splits: _train, _val, _obs)
        val/DR_USA_Intersection_EP0_val.csv

that is ``maps/<scenario>.osm`` (then ``.osm_xy``) in the tracks' folder or in one of its two
parents, the scenario being the recording's folder name or the split file's stem without its
``_train`` / ``_val`` / ``_obs`` / ``_test`` suffix. When none is there the log has no road,
``metadata["map_missing"]`` says what was looked for where, and a :class:`UserWarning` says so
(``with_road=False`` reads without looking).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..driving_log import DrivingLog
from ..errors import ConfigError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits
from ._dataset import (
    COORDINATE_LIMIT,
    SIZE_LIMIT,
    SPEED_LIMIT,
    agent_kind,
    check_rows,
    first_repeat,
    grid_shape,
    grid_steps,
    read_csv_columns,
    warn_map_missing,
)
from ._stream import LOG_UNITS, exists, factorize, file_kind, records_to_log

__all__ = [
    "DEFAULT_SIZES",
    "INTERACTION_DT",
    "find_map",
    "map_candidates",
    "read_interaction",
    "read_interaction_cases",
    "scenario_name",
]

INTERACTION_DT = 0.1
"""Frame step of the INTERACTION recordings [s] (10 Hz)."""

DEFAULT_SIZES = {"vehicle": (4.5, 1.8), "pedestrian": (0.6, 0.6), "cyclist": (1.8, 0.7)}
"""(length [m], width [m]) for rows without a size, by agent type (``other``: 1 x 1 m)."""

_NUMERIC = (
    "case_id",
    "frame_id",
    "timestamp_ms",
    "x",
    "y",
    "vx",
    "vy",
    "psi_rad",
    "length",
    "width",
)
_OPTIONAL = {"case_id", "frame_id", "psi_rad", "length", "width"}
_FIX = "the INTERACTION format is documented at interaction-dataset.com/details-and-format"
_WHAT = "INTERACTION tracks"
_TYPE_KIND = {"pedestrian/bicycle": "pedestrian"}
_SPLIT_SUFFIXES = ("_train", "_val", "_obs", "_test")
_MAP_SUFFIXES = (".osm", ".osm_xy")


def scenario_name(tracks: str | os.PathLike[str]) -> str:
    """The scenario a tracks file belongs to: its folder's name for a recording
    (``recorded_trackfiles/<scenario>/vehicle_tracks_000.csv``), else the file's stem without a
    split suffix (``val/<scenario>_val.csv``)."""
    path = Path(tracks)
    name = path.name.lower()
    if name.startswith(("vehicle_tracks_", "pedestrian_tracks_")):
        return path.parent.name
    stem = path.name.split(".")[0]
    for suffix in _SPLIT_SUFFIXES:
        if stem.lower().endswith(suffix):
            return stem[: -len(suffix)]
    return stem


def map_candidates(tracks: str | os.PathLike[str]) -> list[Path]:
    """Where :func:`find_map` looks for the map of a tracks file, in order (module docstring):
    ``maps/<scenario>.osm`` then ``.osm_xy`` in the file's folder and its two parents."""
    scenario = scenario_name(tracks)
    return [
        folder / "maps" / f"{scenario}{suffix}"
        for folder in _map_folders(tracks)
        for suffix in _MAP_SUFFIXES
    ]


def _map_folders(tracks: str | os.PathLike[str]) -> list[Path]:
    parent = Path(tracks).parent
    return list(dict.fromkeys([parent, parent.parent, parent.parent.parent]))  # repeat at "/"


def _is_file(path: Path) -> bool:
    """Whether ``path`` is a regular file; a candidate that cannot be looked at (a name too long)
    is not one."""
    try:
        return file_kind(path) is None
    except LogFormatError:
        return False


def find_map(tracks: str | os.PathLike[str]) -> Path | None:
    """The Lanelet2 map of an INTERACTION tracks file in the dataset's layout, or None."""
    return next((candidate for candidate in map_candidates(tracks) if _is_file(candidate)), None)


def _columns(path: Path, limits: Limits) -> tuple[dict[str, np.ndarray], np.ndarray]:
    values, lines = read_csv_columns(
        path,
        numeric=_NUMERIC,
        text=("track_id", "agent_type"),
        optional=_OPTIONAL,
        fix=_FIX,
        what=_WHAT,
        limits=limits,
    )
    source = str(path)
    limits = {"x": COORDINATE_LIMIT, "y": COORDINATE_LIMIT, "vx": SPEED_LIMIT, "vy": SPEED_LIMIT}
    limits.update(timestamp_ms=1e15, psi_rad=1e6, length=SIZE_LIMIT, width=SIZE_LIMIT)
    limits.update(case_id=1e12, frame_id=1e12)
    sizes = ("length", "width")
    check_rows(values, lines, limits, source, _FIX, optional=_OPTIONAL, positive=sizes)
    empty = values["track_id"] == ""
    if empty.any():
        raise LogFormatError(
            f"{where(source, 'track_id', int(lines[np.flatnonzero(empty)[0]]))}empty track id"
        )
    return values, lines


def _pedestrian_file(path: Path) -> Path | None:
    if not path.name.lower().startswith("vehicle_tracks_"):
        return None
    partner = path.with_name("pedestrian_tracks_" + path.name[len("vehicle_tracks_") :])
    return partner if exists(partner) else None


def read_interaction_cases(
    path: str | os.PathLike[str],
    *,
    pedestrians: str | os.PathLike[str] | None = None,
    dt: float = INTERACTION_DT,
    map: str | os.PathLike[str] | None = None,
    map_origin: tuple[float, float] = (0.0, 0.0),
    with_road: bool = True,
    limits: Limits = DEFAULT_LIMITS,
) -> list[DrivingLog]:
    """Every scenario of an INTERACTION tracks CSV as a log: one per ``case_id`` (prediction
    splits), else one for the whole recording.

    ``pedestrians``: the ``pedestrian_tracks_*.csv`` to merge; default the one beside a
    ``vehicle_tracks_*.csv`` with the same suffix. ``metadata``: ``source``
    (``"interaction"``), ``scenario`` (``<file stem>`` or ``<file stem>#<case>``), ``case_id``,
    ``file``, ``pedestrian_file``, ``ego_candidates`` (vehicles by time present, longest first).

    ``map``: the scenario's Lanelet2 map (``maps/<scenario>.osm``, or the ``.osm_xy`` with local
    coordinates): its lanelets become every log's ``road``; latitude/longitude are projected as
    INTERACTION's maps expect (UTM about ``map_origin``, default (0, 0)). Default: the map
    :func:`find_map` finds in the dataset's layout; none found gives ``road`` None,
    ``metadata["map_missing"]`` and a :class:`UserWarning`. ``with_road=False``: no road, no
    search. ``metadata["map_file"]``: the map read (its name).

    ``limits`` (:class:`~emdp_drive.limits.Limits`) bounds the values, ids, the grid of each
    case (checked before it is allocated) and what is read from the files.
    """
    path = Path(path)
    source = str(path)
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"read_interaction: 'dt' must be > 0 s, got {dt}")
    values, lines = _columns(path, limits)
    files = [path.name]
    line_of = [(source, lines)]
    partner = Path(pedestrians) if pedestrians is not None else _pedestrian_file(path)
    if partner is not None:
        extra, extra_lines = _columns(partner, limits)
        values = {name: np.concatenate([values[name], extra[name]]) for name in values}
        line_of.append((str(partner), extra_lines))
        lines = np.concatenate([lines, extra_lines])
        files.append(partner.name)
    if lines.size == 0:
        raise LogFormatError(
            f"{source}: no rows; an INTERACTION file lists one row per track and frame"
        )
    file_index = np.repeat(np.arange(len(line_of)), [len(rows) for _, rows in line_of])

    def locate(i: int) -> str:
        return f"{line_of[int(file_index[i])][0]} line {int(lines[i])}"

    case = values["case_id"]
    cases = np.unique(case[~np.isnan(case)]) if not np.all(np.isnan(case)) else np.array([np.nan])
    logs = []
    for case_value in cases:  # per case at conversion time
        rows = np.flatnonzero(np.isnan(case) if np.isnan(case_value) else case == case_value)
        logs.append(_case(values, rows, locate, source, files, case_value, dt, limits))
    if not with_road:
        return logs
    import dataclasses

    found = Path(map) if map is not None else find_map(path)
    if found is None:
        looked_for = f"maps/{scenario_name(path)}.osm or .osm_xy in " + ", ".join(
            str(folder) for folder in _map_folders(path)
        )
        missing = warn_map_missing(
            source,
            looked_for,
            f"Put the dataset's maps/{scenario_name(path)}.osm there (the dataset ships maps/ "
            "beside recorded_trackfiles/), or pass map= (read_interaction), or "
            "with_road=False to read the tracks alone.",
        )
        return [
            dataclasses.replace(log, metadata={**log.metadata, "map_missing": missing})
            for log in logs
        ]
    from .lanelet2 import read_lanelet2

    road = read_lanelet2(found, origin=map_origin, limits=limits).road
    return [
        dataclasses.replace(log, road=road, metadata={**log.metadata, "map_file": found.name})
        for log in logs
    ]


def read_interaction(
    path: str | os.PathLike[str],
    *,
    case_id: int | None = None,
    pedestrians: str | os.PathLike[str] | None = None,
    dt: float = INTERACTION_DT,
    map: str | os.PathLike[str] | None = None,
    map_origin: tuple[float, float] = (0.0, 0.0),
    with_road: bool = True,
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """One scenario of an INTERACTION tracks CSV (see :func:`read_interaction_cases`): the
    recording, or the case ``case_id`` of a prediction split (required when it holds several)."""
    logs = read_interaction_cases(
        path,
        pedestrians=pedestrians,
        dt=dt,
        map=map,
        map_origin=map_origin,
        with_road=with_road,
        limits=limits,
    )
    if case_id is not None:
        found = [log for log in logs if log.metadata["case_id"] == case_id]
        if not found:
            raise ConfigError(f"{path}: no case_id {case_id}; the file has {len(logs)} cases")
        return found[0]
    if len(logs) > 1:
        raise ConfigError(
            f"{path}: holds {len(logs)} cases; pass case_id= or use read_interaction_cases"
        )
    return logs[0]


def _case(
    values: dict[str, np.ndarray],
    rows: np.ndarray,
    locate: Any,
    source: str,
    files: list[str],
    case_value: float,
    dt: float,
    limits: Limits,
) -> DrivingLog:
    pick = {name: array[rows] for name, array in values.items()}
    step, t0 = grid_steps(
        pick["timestamp_ms"] / 1000.0, dt, source, "timestamp_ms", lambda i: locate(rows[i]),
        limits=limits,
    )  # fmt: skip
    ids, first, column = factorize(pick["track_id"])  # columns in order of first appearance
    shape = grid_shape(
        source, step, len(ids), limits, step_field="timestamp_ms",
        grid_field="timestamp_ms/track_id", unit="frame",
    )  # fmt: skip
    i = first_repeat(step, column, shape[1])
    if i is not None:
        raise LogFormatError(
            f"{where(source, 'track_id')}{locate(rows[i])}: track {str(ids[column[i]])!r} appears twice "
            f"at timestamp_ms={pick['timestamp_ms'][i]:g}; keep one row per track and frame"
        )
    raw_types = [str(pick["agent_type"][i]).strip().lower() for i in first]
    kinds = [_TYPE_KIND.get(t, agent_kind(t)) for t in raw_types]
    defaults = np.array([DEFAULT_SIZES.get(k, (1.0, 1.0)) for k in kinds])
    length = np.where(np.isnan(pick["length"]), defaults[column, 0], pick["length"])
    width = np.where(np.isnan(pick["width"]), defaults[column, 1], pick["width"])
    speed = np.hypot(pick["vx"], pick["vy"])
    heading = pick["psi_rad"].copy()
    missing = np.isnan(heading)
    if missing.any():
        heading = _heading_from_velocity(heading, missing, pick["vx"], pick["vy"], step, column)
    valid = np.zeros(shape, bool)
    valid[step, column] = True
    presence = valid.sum(axis=0)
    candidates = [ids[c] for c in np.argsort(-presence, kind="stable") if kinds[c] == "vehicle"]
    stem = Path(source).stem
    case_id = None if np.isnan(case_value) else int(case_value)
    metadata = {
        "source": "interaction",
        "scenario": stem if case_id is None else f"{stem}#{case_id}",
        "case_id": case_id,
        "file": files[0],
        "pedestrian_file": files[1] if len(files) > 1 else None,
        "ego_candidates": candidates[:10],
        "agent_types": dict(zip(ids, raw_types, strict=True)),
        "units": LOG_UNITS,
    }
    return records_to_log(
        source,
        step,
        column,
        valid,
        x=pick["x"],
        y=pick["y"],
        heading=heading,
        speed=speed,
        length=length,
        width=width,
        ids=ids,
        dt=dt,
        t0=t0,
        metadata=metadata,
        limits=limits,
        agent_type=kinds,
    )


def _heading_from_velocity(
    heading: np.ndarray,
    missing: np.ndarray,
    vx: np.ndarray,
    vy: np.ndarray,
    step: np.ndarray,
    column: np.ndarray,
    min_speed: float = 0.2,
) -> np.ndarray:
    """Fill ``heading`` where ``missing`` with the velocity's direction; below ``min_speed``
    [m/s] the track's last moving direction (its first one before it moves; 0 if it never
    moves)."""
    out = heading.copy()
    moving = np.hypot(vx, vy) >= min_speed
    direction = np.arctan2(vy, vx)
    order = np.lexsort((step, column))
    for track in np.unique(column[missing]):  # per track at conversion time
        rows = order[column[order] == track]
        need = missing[rows]
        good = moving[rows]
        if not good.any():
            out[rows[need]] = 0.0
            continue
        # index of the last moving row at or before each row (the first moving row before it)
        last = np.maximum.accumulate(np.where(good, np.arange(rows.size), -1))
        last = np.where(last < 0, int(np.flatnonzero(good)[0]), last)
        out[rows[need]] = direction[rows[last[need]]]
    return out
