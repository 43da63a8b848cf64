"""NGSIM vehicle trajectories (US-101, I-80, Lankershim, Peachtree) as
:class:`~emdp_drive.driving_log.DrivingLog`.

Spec: "Next Generation Simulation (NGSIM) Vehicle Trajectories and Supporting Data", U.S.
DOT (data.transportation.gov, dataset 8ect-6jqj), its column descriptions. 10 Hz, US units.
Columns read (names case-insensitive: ``v_length`` and ``v_Length`` both occur; others ignored):

================  ================================================================================
``Vehicle_ID``    the vehicle's id -> ``log.ids``
``Frame_ID``      frame number (0.1 s)
``Global_Time``   [ms since 1970] (optional) -> ``metadata["global_time0"]``
``Local_X``       [ft] lateral position of the **front centre**, from the section's left edge, to
                  the right of the direction of travel
``Local_Y``       [ft] longitudinal position of the front centre along the direction of travel
``v_Length``      [ft] vehicle length;  ``v_Width`` [ft] vehicle width
``v_Vel``         [ft/s] speed
``v_Class``       1 motorcycle, 2 auto, 3 truck (optional; all are ``"vehicle"``)
``Location``      ``us-101``, ``i-80``, ... (optional) -> ``metadata["location"]``
================  ================================================================================

The original ``.txt`` files (no header, 18 whitespace-separated columns in the order of
:data:`HEADERLESS_COLUMNS`) are read too.

Conversion: ``(Local_X, Local_Y)`` (x right of travel, y along it) is a right-handed frame, kept
as is; feet -> metres (x 0.3048). NGSIM has no heading: it is the direction of motion of the
front point, ``atan2`` of the displacement over ``heading_window`` frames each side (central
difference inside each run of consecutive frames, so the data's jitter does not turn the box),
held while the vehicle stands (pi/2, the direction of travel, if it never moves). The box centre
is ``front - length / 2 * (cos heading, sin heading)``. ``speed = v_Vel``.

Known defects, handled and reported (never interpolated): rows repeating a (vehicle, frame)
are dropped after the first (``metadata["duplicate_rows"]``: count and first lines;
``duplicates="error"`` refuses them); frames whose front-point displacement implies a speed far
from ``v_Vel`` (more than ``jump_speed`` m/s apart) are counted per vehicle in
``metadata["jumps"]``; gaps in a vehicle's frames stay gaps (``valid``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..driving_log import DrivingLog
from ..errors import ConfigError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits
from ._dataset import COORDINATE_LIMIT, check_rows, frame_grid, read_csv_columns, track_columns
from ._stream import records_to_log

__all__ = ["FEET", "HEADERLESS_COLUMNS", "NGSIM_DT", "is_ngsim_text", "read_ngsim"]

FEET = 0.3048
"""Metres per foot."""

NGSIM_DT = 0.1
"""NGSIM frame step [s]."""

_NUMERIC = (
    "vehicle_id",
    "frame_id",
    "global_time",
    "local_x",
    "local_y",
    "v_length",
    "v_width",
    "v_vel",
    "v_class",
)
_OPTIONAL = {"global_time", "v_class"}
_FIX = "see the NGSIM column descriptions (data.transportation.gov, 8ect-6jqj)"


def read_ngsim(
    path: str | os.PathLike[str],
    *,
    frames: tuple[int, int] | None = None,
    heading_window: int = 2,
    jump_speed: float = 10.0,
    duplicates: str = "drop",
    ego: str | None = None,
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """Read an NGSIM trajectory CSV into a :class:`DrivingLog` (see the module docstring).

    Args:
        path: the CSV (plain or gzip).
        frames: ``(first, stop)``: only frames ``first <= Frame_ID < stop`` (a full NGSIM file
            is ~10^4 frames x ~6000 vehicles, too large for one dense log).
        heading_window: frames on each side of the central difference of the heading (>= 1).
        jump_speed: a frame whose displacement speed differs from ``v_Vel`` by more than this
            [m/s] counts as a jump in ``metadata["jumps"]``.
        duplicates: ``"drop"`` (keep the first row of a repeated vehicle and frame, reported)
            or ``"error"``.
        ego: the default ego's id.
        limits: value and grid limits and the reading budget
            (:class:`~emdp_drive.limits.Limits`); the grid is checked before it is allocated.

    ``metadata``: ``source`` (``"ngsim"``), ``scenario``, ``file``, ``location``,
    ``first_frame``, ``global_time0`` [ms], ``duplicate_rows``, ``jumps``, ``ego_candidates``.
    """
    source = str(path)
    if duplicates not in ("drop", "error"):
        raise ConfigError(f"read_ngsim: 'duplicates' must be 'drop' or 'error', got {duplicates!r}")
    if int(heading_window) < 1:
        raise ConfigError(f"read_ngsim: 'heading_window' must be >= 1, got {heading_window}")
    if frames is not None and not (len(frames) == 2 and frames[0] < frames[1]):
        raise ConfigError(
            f"read_ngsim: 'frames' must be (first, stop) with first < stop, got {frames}"
        )
    if is_ngsim_text(path):
        values, lines = _read_headerless(path, limits)
    else:
        values, lines = read_csv_columns(
            path,
            numeric=_NUMERIC,
            text=("location",),
            optional=_OPTIONAL | {"location"},
            fix=_FIX,
            what="NGSIM trajectories",
            limits=limits,
        )

    bounds = {"vehicle_id": 1e12, "frame_id": 1e9, "global_time": 1e16, "local_x": COORDINATE_LIMIT}
    bounds.update(local_y=COORDINATE_LIMIT, v_length=3e3, v_width=3e3, v_vel=3e3, v_class=1e6)
    sizes = ("v_length", "v_width")
    check_rows(values, lines, bounds, source, _FIX, optional=_OPTIONAL, positive=sizes, unit="ft")
    integral = (values["frame_id"] != np.rint(values["frame_id"])) | (
        values["vehicle_id"] != np.rint(values["vehicle_id"])
    )
    if integral.any():
        i = int(np.flatnonzero(integral)[0])
        raise LogFormatError(
            f"{where(source, 'Vehicle_ID/Frame_ID', int(lines[i]))}ids and frames must be integers"
        )
    if frames is not None:
        keep = (values["frame_id"] >= frames[0]) & (values["frame_id"] < frames[1])
        values = {name: array[keep] for name, array in values.items()}
        lines = lines[keep]
    if lines.size == 0:
        raise LogFormatError(f"{source}: no rows" + (f" in frames {frames}" if frames else ""))
    frame = values["frame_id"].astype(np.int64)
    first_frame = int(frame.min())
    step = frame - first_frame
    vehicle = values["vehicle_id"].astype(np.int64)
    column, ids = track_columns(vehicle)
    shape = frame_grid(
        source, step, len(ids), limits, frame_field="Frame_ID", grid_field="Frame_ID/Vehicle_ID"
    )
    # rows by (vehicle, frame); a repeat of the previous row's key is a duplicate
    rows = np.lexsort((np.arange(step.size), step, column))
    repeat = np.zeros(rows.size, bool)
    repeat[1:] = (column[rows[1:]] == column[rows[:-1]]) & (step[rows[1:]] == step[rows[:-1]])
    duplicate_lines = np.sort(lines[rows[repeat]])
    if duplicate_lines.size and duplicates == "error":
        i = int(rows[repeat][0])
        raise LogFormatError(
            f"{where(source, 'Frame_ID', int(lines[i]))}vehicle {ids[column[i]]} repeats frame "
            f"{int(frame[i])}; pass duplicates='drop' to keep the first row"
        )
    rows = rows[~repeat]
    step, column = step[rows], column[rows]
    front = np.stack([values["local_x"][rows], values["local_y"][rows]], -1) * FEET
    length = values["v_length"][rows] * FEET
    width = values["v_width"][rows] * FEET
    speed = values["v_vel"][rows] * FEET
    heading = _heading_of_motion(front, step, column, int(heading_window))
    centre = front - 0.5 * length[:, None] * np.stack([np.cos(heading), np.sin(heading)], -1)
    jumps = _jumps(front, speed, step, column, jump_speed)
    valid = np.zeros(shape, bool)
    valid[step, column] = True
    presence = valid.sum(axis=0)
    if ego is not None and ego not in ids:
        raise ConfigError(f"{source}: ego {ego!r} is not a Vehicle_ID of the file")
    location = values["location"][rows[0]] if values["location"].size else ""
    global_time = values["global_time"]
    metadata: dict[str, Any] = {
        "source": "ngsim",
        "scenario": Path(source).name.split(".")[0],
        "file": Path(source).name,
        "location": str(location) or None,
        "first_frame": first_frame,
        "global_time0": None if np.all(np.isnan(global_time)) else float(np.nanmin(global_time)),
        "duplicate_rows": {
            "count": int(duplicate_lines.size),
            "lines": duplicate_lines[:10].tolist(),
        },
        "jumps": {
            ids[c]: int(n)
            for c, n in enumerate(np.bincount(column[jumps], minlength=len(ids)))
            if n
        },
        "ego_candidates": [ids[c] for c in np.argsort(-presence, kind="stable")[:10]],
        "units": "x, y [m] box centre (from feet); heading [rad, CCW from +x]; speed [m/s]",
    }
    return records_to_log(
        source,
        step,
        column,
        valid,
        x=centre[:, 0],
        y=centre[:, 1],
        heading=heading,
        speed=speed,
        length=length,
        width=width,
        ids=ids,
        dt=NGSIM_DT,
        t0=first_frame * NGSIM_DT,
        ego=ego,
        metadata=metadata,
        limits=limits,
    )


HEADERLESS_COLUMNS = (
    "vehicle_id", "frame_id", "total_frames", "global_time", "local_x", "local_y", "global_x",
    "global_y", "v_length", "v_width", "v_class", "v_vel", "v_acc", "lane_id", "preceding",
    "following", "space_headway", "time_headway",
)  # fmt: skip
"""Columns of the original NGSIM ``.txt`` files (whitespace-separated, no header)."""


def is_ngsim_text(path: str | os.PathLike[str]) -> bool:
    """Whether the file is an original NGSIM ``.txt``: numbers separated by spaces, no header."""
    from ._stream import open_maybe_gzip

    with open_maybe_gzip(path) as handle:
        try:
            first = handle.readline(4096).decode("ascii").split()
        except (UnicodeDecodeError, EOFError, OSError):
            return False
    try:
        [float(v) for v in first]
    except ValueError:
        return False
    return len(first) >= len(HEADERLESS_COLUMNS)


def _read_headerless(
    path: str | os.PathLike[str], limits: Limits = DEFAULT_LIMITS
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The columns of an original NGSIM ``.txt`` (parsed by NumPy's C reader), read within
    ``limits``."""
    from ._stream import open_maybe_gzip

    source = str(path)
    try:
        with open_maybe_gzip(path, limits=limits, what="an NGSIM text file") as handle:
            table = np.loadtxt(handle, ndmin=2, dtype=np.float64, comments=None)
    except (ValueError, UnicodeDecodeError, EOFError, OSError) as exc:
        reason = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
        raise LogFormatError(
            f"{source}: not an NGSIM text file of {len(HEADERLESS_COLUMNS)} numbers per line "
            f"({reason}); {_FIX}"
        ) from None
    if table.shape[1] < len(HEADERLESS_COLUMNS):
        raise LogFormatError(
            f"{source}: {table.shape[1]} columns, an NGSIM text file has "
            f"{len(HEADERLESS_COLUMNS)}; {_FIX}"
        )
    values = {name: table[:, k] for k, name in enumerate(HEADERLESS_COLUMNS)}
    values["location"] = np.full(table.shape[0], "", dtype=object)
    return values, np.arange(1, table.shape[0] + 1, dtype=np.int64)


def _runs(step: np.ndarray, column: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For rows sorted by (column, step): the index of the first and last row of each row's run
    of consecutive frames of one vehicle."""
    count = step.size
    index = np.arange(count)
    starts = np.ones(count, bool)
    starts[1:] = (column[1:] != column[:-1]) | (step[1:] != step[:-1] + 1)
    run_start = np.maximum.accumulate(np.where(starts, index, 0))
    ends = np.ones(count, bool)
    ends[:-1] = starts[1:]
    run_end = np.minimum.accumulate(np.where(ends, index, count - 1)[::-1])[::-1]
    return run_start, run_end


def _heading_of_motion(
    front: np.ndarray, step: np.ndarray, column: np.ndarray, window: int
) -> np.ndarray:
    """Heading [rad] of each row (sorted by vehicle, frame) from the front point's displacement
    over ``window`` frames each side, held where the vehicle does not move."""
    index = np.arange(step.size)
    run_start, run_end = _runs(step, column)
    lo = np.maximum(index - window, run_start)
    hi = np.minimum(index + window, run_end)
    delta = front[hi] - front[lo]
    moving = np.hypot(delta[:, 0], delta[:, 1]) > 0.05 * (hi - lo)  # > 0.5 m/s at 10 Hz
    direction = np.arctan2(delta[:, 1], delta[:, 0])
    before = np.maximum.accumulate(np.where(moving, index, -1))
    after = np.minimum.accumulate(np.where(moving, index, step.size)[::-1])[::-1]
    source = np.where(before >= run_start, before, np.where(after <= run_end, after, -1))
    return np.where(source >= 0, direction[np.maximum(source, 0)], np.pi / 2)


def _jumps(
    front: np.ndarray, speed: np.ndarray, step: np.ndarray, column: np.ndarray, limit: float
) -> np.ndarray:
    """Rows whose displacement from the previous frame implies a speed more than ``limit``
    [m/s] from the reported one."""
    follows = np.zeros(step.size, bool)
    follows[1:] = (column[1:] == column[:-1]) & (step[1:] == step[:-1] + 1)
    moved = np.zeros(step.size)
    moved[1:] = np.hypot(*(front[1:] - front[:-1]).T) / NGSIM_DT
    return np.flatnonzero(follows & (np.abs(moved - speed) > limit))
