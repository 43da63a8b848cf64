"""Shared pieces of the dataset readers (Waymo, Argoverse 2, INTERACTION, levelX, NGSIM,
CommonRoad): agent-type names, lane polylines into a :class:`RoadGeometry`, checked numeric
columns, and per-track records into ``[T, N]`` arrays."""

from __future__ import annotations

import os
import warnings
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import ConfigError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits
from ..road import RoadGeometry
from ._stream import open_maybe_gzip, read_line

DEFAULT_LANE_WIDTH = 3.7
"""Lane width [m] used where a dataset gives lane centre lines without widths (12 ft, the US
interstate standard lane)."""

COORDINATE_LIMIT = 1e8
"""|x|, |y| beyond this [m] are corrupt data."""

SPEED_LIMIT = 1e3
"""|speed| or |velocity| beyond this [m/s] is corrupt data."""

SIZE_LIMIT = 1e3
"""Box sizes beyond this [m] are corrupt data."""

_TYPE_WORDS = {
    "vehicle": "vehicle",
    "car": "vehicle",
    "truck": "vehicle",
    "bus": "vehicle",
    "van": "vehicle",
    "trailer": "vehicle",
    "motorcycle": "vehicle",
    "motorcyclist": "vehicle",
    "motorbike": "vehicle",
    "parkedvehicle": "vehicle",
    "truck_bus": "vehicle",
    "priorityvehicle": "vehicle",
    "taxi": "vehicle",
    "pedestrian": "pedestrian",
    "person": "pedestrian",
    "pedestrian/bicycle": "pedestrian",
    "cyclist": "cyclist",
    "bicycle": "cyclist",
    "bicyclist": "cyclist",
    "bike": "cyclist",
}


def agent_kind(name: object) -> str:
    """The :data:`~emdp_drive.driving_log.AGENT_TYPES` word for a dataset's type name
    (``"TYPE_VEHICLE"``, ``"car"``, ``"Pedestrian"``...); unknown names give ``"other"``."""
    word = str(name).strip().lower()
    word = word.removeprefix("type_").removeprefix("object_type_")
    return _TYPE_WORDS.get(word, "other")


def pad_polylines(polylines: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Lane centre lines ``[P_i, 2]`` [m] (at least one) padded to ``[L, P, 2]`` float64 by
    repeating each line's last point, and ``[L, P]`` bool marking the real points."""
    max_points = max(points.shape[0] for points in polylines)
    centerline = np.zeros((len(polylines), max_points, 2), np.float64)
    point_valid = np.zeros((len(polylines), max_points), bool)
    for index, points in enumerate(polylines):  # once per lane at conversion time
        count = points.shape[0]
        centerline[index, :count] = points
        centerline[index, count:] = points[-1]
        point_valid[index, :count] = True
    return centerline, point_valid


def lanes_to_road(
    polylines: Sequence[np.ndarray],
    lane_ids: Sequence[str],
    widths: Sequence[float] | None = None,
    speed_limits: Sequence[float] | None = None,
) -> RoadGeometry | None:
    """Pad lane centre lines ``[P_i, 2]`` [m] into a :class:`RoadGeometry` (None when there
    are none). Widths default to :data:`DEFAULT_LANE_WIDTH`."""
    if not polylines:
        return None
    centerline, point_valid = pad_polylines(polylines)
    return RoadGeometry(
        centerline=centerline,
        point_valid=point_valid,
        width=np.full(len(polylines), DEFAULT_LANE_WIDTH) if widths is None else widths,
        lane_ids=list(lane_ids),
        speed_limit=speed_limits,
    )


def resample_polyline(points: np.ndarray, count: int) -> np.ndarray:
    """``count`` points evenly spaced by arc length along a polyline ``[P, 2]``."""
    step = np.hypot(*np.diff(points, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    if arc[-1] <= 0:
        return np.repeat(points[:1], count, axis=0)
    target = np.linspace(0.0, arc[-1], count)
    return np.stack(
        [np.interp(target, arc, points[:, 0]), np.interp(target, arc, points[:, 1])], -1
    )


def check_values(
    values: np.ndarray,
    mask: np.ndarray | None,
    *,
    limit: float,
    source: str,
    field: str,
    locate: Any,
    fix: str,
) -> None:
    """Raise :class:`LogFormatError` when a value (where ``mask``) is non-finite or beyond
    ``±limit``; ``locate(index)`` names the record (row, element) of the flat index."""
    bad = ~(np.abs(values) <= limit)
    if mask is not None:
        bad &= mask
    if bad.any():
        index = int(np.flatnonzero(bad.ravel())[0])
        raise LogFormatError(
            f"{where(source, field)}{locate(index)}: {float(values.ravel()[index])} is non-finite or "
            f"beyond ±{limit:g}; {fix}"
        )


def check_rows(
    values: Mapping[str, np.ndarray],
    lines: np.ndarray,
    bounds: Mapping[str, float],
    source: str,
    fix: str,
    *,
    optional: Collection[str] = (),
    positive: Sequence[str] = (),
    unit: str = "m",
) -> None:
    """:func:`check_values` of each column ``values[name]`` of a table read with file lines
    ``lines`` [R] against ``±bounds[name]`` (NaN allowed in the ``optional`` columns), in the
    order of ``bounds``; then the ``positive`` columns (box sizes) must be > 0 [``unit``]."""
    for name, limit in bounds.items():
        check_values(
            values[name],
            ~np.isnan(values[name]) if name in optional else None,
            limit=limit,
            source=source,
            field=name,
            locate=lambda i: f"line {int(lines[i])}",
            fix=f"fix the value or drop the row; {fix}",
        )
    for name in positive:
        bad = values[name] <= 0
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise LogFormatError(
                f"{where(source, name, int(lines[i]))}{name}={values[name][i]} must be > 0 {unit}"
            )


def unique_ids(ids: Sequence[str], source: str, field: str) -> None:
    """Raise :class:`LogFormatError` when a track id repeats."""
    seen: set[str] = set()
    for index, name in enumerate(ids):
        if name in seen:
            raise LogFormatError(
                f"{where(source, field)}track id {name!r} (entry {index}) appears twice; every "
                "track needs its own id"
            )
        seen.add(name)


def json_number(value: Any) -> bool:
    """Whether a parsed JSON value is a real number (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def grid_steps(
    times: np.ndarray,
    dt: float,
    source: str,
    field: str,
    locate: Any,
    *,
    limits: Limits = DEFAULT_LIMITS,
) -> tuple[np.ndarray, float]:
    """Steps ``k`` [R] and t0 [s] of times [s] that must lie on ``t0 + k dt`` (within 1e-3 of
    a step), spanning at most ``limits.max_steps`` steps."""
    t0 = float(times.min())
    position = (times - t0) / dt
    step = np.rint(position).astype(np.int64)
    off = np.abs(position - step) > 1e-3
    if off.any():
        index = int(np.flatnonzero(off)[0])
        raise LogFormatError(
            f"{where(source, field)}{locate(index)}: time {float(times[index])} is not on the grid "
            f"t0 + k*{dt:g} s; the file mixes sampling rates or is corrupt"
        )
    if int(step.max()) >= limits.max_steps:
        raise LogFormatError(
            f"{where(source, field)}the times span {int(step.max()) + 1} steps, beyond "
            f"Limits.max_steps={limits.max_steps}; the times or the step are wrong (or raise "
            "the limit)"
        )
    return step, t0


def track_columns(track: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """The column [R] int64 of each record's integer ``track`` [R], columns numbered in order of
    first appearance, and the ids (the track numbers as text) by column."""
    unique, first, column = np.unique(track, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return rank[column], [str(int(v)) for v in unique[order]]


def grid_shape(
    source: str,
    step: np.ndarray,
    num_columns: int,
    limits: Limits,
    *,
    step_field: str,
    grid_field: str,
    unit: str,
) -> tuple[int, int]:
    """``(T, N)`` of a table with steps ``step`` [R] and ``num_columns`` tracks: within
    ``limits`` (asked before the grid is allocated), then at least two steps (``unit``: what the
    message calls one, ``"step"`` or ``"frame"``)."""
    shape = (int(step.max()) + 1, int(num_columns))
    limits.check_grid(source, *shape, records=int(step.size), field=grid_field)
    if shape[0] < 2:
        raise LogFormatError(f"{where(source, step_field)}only one {unit}; a log needs two")
    return shape


def frame_grid(
    source: str,
    step: np.ndarray,
    num_columns: int,
    limits: Limits,
    *,
    frame_field: str,
    grid_field: str,
) -> tuple[int, int]:
    """:func:`grid_shape` of a frame-numbered table that can be read in a window: the two
    frames are asked first, and a too large grid names the ``frames=`` window."""
    if int(step.max()) < 1:
        raise LogFormatError(f"{where(source, frame_field)}only one frame; a log needs two")
    try:
        return grid_shape(
            source,
            step,
            num_columns,
            limits,
            step_field=frame_field,
            grid_field=grid_field,
            unit="frame",
        )
    except LogFormatError as exc:
        raise LogFormatError(f"{exc}; or read a window with frames=(first, stop)") from None


def first_repeat(step: np.ndarray, column: np.ndarray, num_columns: int) -> int | None:
    """The first record (in file order) of ``step``, ``column`` [R] that repeats an earlier
    record's (step, column), or None when every cell holds one record."""
    key = step * num_columns + column
    order = np.argsort(key, kind="stable")
    repeat = np.zeros(key.size, bool)
    repeat[order[1:]] = key[order[1:]] == key[order[:-1]]
    found = np.flatnonzero(repeat)
    return int(found[0]) if found.size else None


def read_csv_columns(
    path: str | os.PathLike[str],
    *,
    numeric: Sequence[str],
    text: Sequence[str] = (),
    optional: Collection[str] = (),
    fix: str,
    what: str,
    limits: Limits = DEFAULT_LIMITS,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Columns of a CSV (plain or gzip) read column-wise with pyarrow.

    Names are matched case-insensitively (give them in lower case). ``numeric`` columns come
    back float64 (NaN where an ``optional`` column's cell is empty), ``text`` columns as str
    object arrays (``""`` where empty). Also returns the file line of every row ``[R]`` for
    messages. :class:`LogFormatError` names the file, the line, the column and ``fix`` for a
    missing column, a malformed row, a cell that is not a number, an empty required cell and
    a text cell longer than ``limits.max_id_length``; ``what`` names the expected content. The
    file is read within ``limits`` (inflation budget of a gzip, length of the header line).
    """
    source = str(path)
    try:
        import pyarrow as pa
        import pyarrow.compute as pc
        import pyarrow.csv as pacsv
    except ImportError:
        raise ConfigError(f"reading {what} needs pyarrow: `pip install emdp_drive[data]`") from None
    with open_maybe_gzip(path, limits=limits, what=what) as handle:
        try:
            first = read_line(handle, source, limits).decode("utf-8").lstrip("\ufeff")
            handle.seek(0)
        except UnicodeDecodeError:
            raise LogFormatError(
                f"{source}:1: the header is not UTF-8 text; expected {what}"
            ) from None
        except (EOFError, OSError) as exc:
            raise LogFormatError(f"{source}: unreadable or truncated ({exc})") from None
        names = [name.strip().strip('"') for name in first.rstrip("\r\n").split(",")]
        lower = {name.lower(): name for name in names}
        wanted = [*numeric, *text]
        missing = [name for name in wanted if name not in lower and name not in optional]
        if missing:
            raise LogFormatError(
                f"{where(source, missing[0], 1)}the header lacks column(s) {missing}; expected "
                f"{what} with {', '.join(wanted)}; {fix}"
            )
        try:
            table = pacsv.read_csv(
                handle,
                parse_options=pacsv.ParseOptions(newlines_in_values=False),
                read_options=pacsv.ReadOptions(column_names=names, skip_rows=1),
                convert_options=pacsv.ConvertOptions(
                    column_types={name: pa.string() for name in names},
                    include_columns=[lower[name] for name in wanted if name in lower],
                    null_values=[""],
                    strings_can_be_null=True,
                    quoted_strings_can_be_null=True,
                ),
            )
        except (pa.ArrowInvalid, pa.ArrowKeyError, UnicodeDecodeError) as exc:
            reason = str(exc).splitlines()[0][:200]
            raise LogFormatError(f"{source}: malformed CSV ({reason}); {fix}") from None
        except (EOFError, OSError) as exc:
            raise LogFormatError(f"{source}: unreadable or truncated ({exc})") from None
    lines = np.arange(table.num_rows, dtype=np.int64) + 2
    out: dict[str, np.ndarray] = {}
    for name in wanted:
        if name not in lower:
            out[name] = (
                np.full(table.num_rows, np.nan) if name in numeric else np.full(table.num_rows, "")
            )
            continue
        column = table.column(lower[name])
        nulls = column.is_null().to_numpy(zero_copy_only=False)
        if name not in optional and nulls.any():
            line = int(lines[np.flatnonzero(nulls)[0]])
            raise LogFormatError(
                f"{where(source, lower[name], line)}empty cell; every row needs {name}; {fix}"
            )
        if name in text:
            longest = pc.max(pc.utf8_length(column)).as_py() or 0
            if longest > limits.max_id_length:
                lengths = pc.utf8_length(column).to_numpy(zero_copy_only=False)
                row = int(np.flatnonzero(np.nan_to_num(lengths.astype(float)) == longest)[0])
                raise LogFormatError(
                    f"{where(source, lower[name], int(lines[row]))}a cell of {longest} characters, "
                    f"beyond Limits.max_id_length={limits.max_id_length}; {fix}"
                )
            # via a dictionary: no Python object per row
            encoded = column.fill_null("").combine_chunks().dictionary_encode()
            words = np.asarray(encoded.dictionary.to_pylist() or [""], dtype=object)
            out[name] = words[encoded.indices.to_numpy(zero_copy_only=False)]
            continue
        try:
            out[name] = pc.cast(column, pa.float64()).to_numpy(zero_copy_only=False)
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
            # Python's float() is laxer (spaces, "1_0"): the slow path, only for odd files
            parsed = np.empty(table.num_rows)
            for index, cell in enumerate(column.to_pylist()):
                try:
                    parsed[index] = float(cell) if cell is not None else np.nan
                except ValueError:
                    raise LogFormatError(
                        f"{where(source, lower[name], int(lines[index]))}{cell[:40]!r} is not a "
                        f"number; {fix}"
                    ) from None
            out[name] = parsed
        out[name] = np.asarray(out[name], np.float64)
    return out, lines


def warn_map_missing(source: str, looked_for: str, remedy: str, *, stacklevel: int = 3) -> str:
    """Say, once per file read, that a reader which expects a companion map found none: a
    :class:`UserWarning` naming ``source``, what was looked for and where (``looked_for``) and
    ``remedy`` (what to put where, or how to pass the map). Returns ``looked_for``, which the
    reader records as ``metadata["map_missing"]``; the log is read without a road.
    ``stacklevel`` as for :func:`warnings.warn`, this helper being 1: 3 points at whoever called
    the reader that calls it."""
    warnings.warn(
        f"{source}: no map found (looked for {looked_for}); log.road is None. {remedy}",
        UserWarning,
        stacklevel=stacklevel,
    )
    return looked_for
