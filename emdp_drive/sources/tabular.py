"""Tabular logs (CSV, Parquet): one row per vehicle per step, so users can bring logs from
elsewhere and take ours out.

Columns (names fixed, any order, extra columns ignored):

=========  ==========================================================
``t``      time [s]; rows of one step share it; steps lie on a regular grid of ``dt``
``id``     vehicle id (text; numbers are read as text)
``x``      box-centre x [m]
``y``      box-centre y [m]
``heading``  [rad, CCW from +x]
``speed``  [m/s] along the heading
``length`` box length [m], > 0
``width``  box width [m], > 0
=========  ==========================================================

Optional column:

==============  ==========================================================================
``agent_type``  ``vehicle``, ``pedestrian``, ``cyclist`` or ``other``
                (:data:`~emdp_drive.driving_log.AGENT_TYPES`) -> ``log.agent_type``; one
                value per id. Without the column every road user is a vehicle;
                :func:`write_table` writes it (last) when the log has another type.
==============  ==========================================================================

A vehicle is valid at the steps that have a row for it. ``dt`` is the smallest gap between
distinct times unless given; every time must be ``t0 + k dt``. Files we write carry ``dt``,
``t0``, the ego and the metadata, so :func:`write_table` then :func:`read_table` gives the same
log back, road geometry aside (tables have no place for lanes):

- CSV: a sidecar JSON file beside the table, named after it with ``.json`` appended
  (``log.csv`` -> ``log.csv.json``, ``log.csv.gz`` -> ``log.csv.gz.json``); the CSV itself is
  plain (header row, then data), so ``pandas.read_csv(path)`` reads it with default settings.
  Copy both files together (a ``log.csv.gz`` gzipped by hand also finds ``log.csv.json``).
  Files written before the sidecar, whose first line is the comment
  ``# emdp_drive: {json}``, still read (that line wins over a sidecar).
- Parquet: the schema metadata key ``emdp_drive``.
"""

from __future__ import annotations

import base64
import csv
import hashlib
import json
import math
import os
import zlib
from array import array
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_write
from ..driving_log import AGENT_TYPES, DrivingLog
from ..errors import ConfigError, EmdpError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits, check_limits
from ._stream import (
    as_buffer,
    factorize,
    parse_json,
    read_bounded,
    read_parquet_table,
    scatter,
    text_stream,
)

__all__ = ["COLUMNS", "csv_sidecar", "read_csv", "read_parquet", "read_table", "write_table"]

COLUMNS = ("t", "id", "x", "y", "heading", "speed", "length", "width")
"""The columns of a tabular log, in the order :func:`write_table` writes them."""

_NUMERIC = ("t", "x", "y", "heading", "speed", "length", "width")
_TYPE_COLUMN = "agent_type"
_HEADER_PREFIX = "# emdp_drive:"
_SKIPPED_LINES = 1000
"""Comment lines before the header row, and blank lines beyond the row count, a CSV may hold."""
_PARQUET_KEY = b"emdp_drive"


def csv_sidecar(path: str | os.PathLike[str]) -> Path:
    """The metadata file of the CSV log at ``path``: its name with ``.json`` appended."""
    path = Path(path)
    return path.with_name(path.name + ".json")


def _format(path: Path, format: str | None) -> str:
    if format is not None:
        if format not in ("csv", "parquet"):
            raise ConfigError(f"tabular: 'format' must be 'csv' or 'parquet', got {format!r}")
        return format
    suffixes = [s.lower() for s in path.suffixes]
    if ".parquet" in suffixes or ".pq" in suffixes:
        return "parquet"
    if ".csv" in suffixes:
        return "csv"
    raise ConfigError(
        f"{path}: cannot tell the table format from the suffix; name it .csv, .csv.gz or "
        ".parquet, or pass format='csv' / 'parquet'"
    )


def _check_arguments(who: str, dt: object, ego: object, limits: object) -> None:
    """:class:`ConfigError` for a ``dt`` that is not a positive number of seconds, an ``ego``
    that is not an id (text) or ``limits`` that are not :class:`Limits`, before any reading."""
    check_limits(limits, who)
    if dt is not None and (
        isinstance(dt, bool)
        or not isinstance(dt, (int, float, np.integer, np.floating))
        or not (math.isfinite(dt) and dt > 0)
    ):
        raise ConfigError(f"{who}: 'dt' must be a positive number of seconds or None, got {dt!r}")
    if ego is not None and not isinstance(ego, str):
        raise ConfigError(
            f"{who}: 'ego' must be a vehicle id (text) or None, got {type(ego).__name__} {ego!r}"
        )


def read_table(
    path: str | os.PathLike[str],
    *,
    format: str | None = None,
    dt: float | None = None,
    ego: str | None = None,
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """Read a CSV (``.csv``, ``.csv.gz``) or Parquet (``.parquet``) log; see the module
    docstring for the columns. ``dt`` [s] and ``ego`` (an id) override what the file says;
    ``limits`` bounds the values and the grid size (:class:`~emdp_drive.limits.Limits`)."""
    _check_arguments("read_table", dt, ego, limits)
    path = Path(path)
    if _format(path, format) == "parquet":
        return read_parquet(path, dt=dt, ego=ego, limits=limits)
    return read_csv(path, dt=dt, ego=ego, limits=limits)


def read_csv(
    path: str | os.PathLike[str],
    *,
    dt: float | None = None,
    ego: str | None = None,
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """Read a CSV log row by row (streamed; gzip detected by content).

    :class:`LogFormatError` names the file, the line (``row``), the column and the fix for a
    missing column, a short row, a value that is not a number, is non-finite or absurd, a
    non-positive size, a duplicate (time, id) and times off the regular grid.
    """
    _check_arguments("read_csv", dt, ego, limits)
    source = str(path)
    header: dict[str, Any] = {}
    columns = {name: array("d") for name in _NUMERIC}
    row_lines = array("q")
    codes = array("q")  # the vehicle of every row, as an index into names_seen
    names_seen: dict[str, int] = {}
    times_seen: set[float] = set()
    kinds: list[str] = []
    bounds = {name: limits.value_limit(name) for name in _NUMERIC}
    try:
        with text_stream(path, limits=limits, what="a CSV log") as handle:
            line_no = 0
            first = handle.readline()
            line_no += 1
            while first.startswith("#"):
                if first.startswith(_HEADER_PREFIX):
                    header = _parse_header(first[len(_HEADER_PREFIX) :], source, line_no, limits)
                if line_no > _SKIPPED_LINES:
                    raise LogFormatError(
                        f"{where(source, None, line_no)}more than {_SKIPPED_LINES} comment lines "
                        "before the header row; this is not a CSV log (or delete the comments)"
                    )
                first = handle.readline()
                line_no += 1
            if not first.strip():
                raise LogFormatError(
                    f"{where(source, None, line_no)}no header row; the first line must name the "
                    f"columns {', '.join(COLUMNS)}"
                )
            if not header:
                header = _sidecar_header(path, limits)
            names = next(csv.reader([first]))
            names = [name.strip() for name in names]
            missing = [name for name in COLUMNS if name not in names]
            if missing:
                raise LogFormatError(
                    f"{where(source, missing[0], line_no)}header lacks column(s) {missing}; a "
                    f"tabular log needs {', '.join(COLUMNS)}"
                )
            index = {name: names.index(name) for name in COLUMNS}
            type_index = names.index(_TYPE_COLUMN) if _TYPE_COLUMN in names else None
            width_needed = max([*index.values(), -1 if type_index is None else type_index]) + 1
            reader = csv.reader(handle)
            blank = 0
            for row in reader:
                line = line_no + reader.line_num
                if not row or (len(row) == 1 and not row[0].strip()):
                    # a few blank lines are harmless; millions (cheap to compress, slow to
                    # skip one by one) are not a log
                    blank += 1
                    if blank > len(codes) + _SKIPPED_LINES:
                        raise LogFormatError(
                            f"{where(source, None, line)}{blank} blank lines and {len(codes)} "
                            "rows: more blank lines than rows; this is not a CSV log (or "
                            "delete the blank lines)"
                        )
                    continue
                if len(row) < width_needed:
                    raise LogFormatError(
                        f"{where(source, None, line)}row has {len(row)} fields, the header names "
                        f"{len(names)}; every row needs {', '.join(COLUMNS)}"
                    )
                for name in _NUMERIC:
                    text = row[index[name]]
                    try:
                        value = float(text)
                    except ValueError:
                        raise LogFormatError(
                            f"{where(source, name, line)}{text[:40]!r} is not a number; write "
                            f"{name} as a decimal number"
                        ) from None
                    if not abs(value) <= bounds[name]:
                        raise LogFormatError(
                            f"{where(source, name, line)}{text[:40]!r} is non-finite or beyond "
                            f"±{bounds[name]:g}; fix the value or drop the row"
                        )
                    columns[name].append(value)
                vehicle_id = row[index["id"]].strip()
                if not vehicle_id:
                    raise LogFormatError(
                        f"{where(source, 'id', line)}empty vehicle id; give every row an id"
                    )
                if len(vehicle_id) > limits.max_id_length:
                    raise LogFormatError(
                        f"{where(source, 'id', line)}vehicle id of {len(vehicle_id)} characters, "
                        f"beyond Limits.max_id_length={limits.max_id_length}"
                    )
                code = names_seen.setdefault(vehicle_id, len(names_seen))
                codes.append(code)
                times_seen.add(columns["t"][-1])
                if type_index is not None:
                    kinds.append(row[type_index].strip())
                row_lines.append(line)
                # while streaming: more rows than (time, id) pairs means a repeated pair, and
                # the grid limits hold for the distinct times and ids seen so far
                if len(codes) > len(times_seen) * len(names_seen):
                    _streamed_duplicate(source, columns["t"], codes, row_lines, names_seen)
                if len(names_seen) > limits.max_vehicles or len(times_seen) > limits.max_steps:
                    limits.check_grid(source, len(times_seen), len(names_seen))
    except UnicodeDecodeError as exc:
        raise LogFormatError(
            f"{source}: not UTF-8 text ({exc.reason} at byte {exc.start}); save the CSV as UTF-8"
        ) from None
    except csv.Error as exc:
        raise LogFormatError(f"{source}: malformed CSV ({exc}); check quoting") from None
    except (EOFError, OSError, zlib.error) as exc:  # zlib.error: a damaged gzip stream
        raise LogFormatError(
            f"{source}: unreadable or truncated ({exc}); re-write the file"
        ) from None
    arrays = {name: as_buffer(columns[name], np.float64) for name in _NUMERIC}
    vehicle_names = np.asarray(list(names_seen) or [""], dtype=object)
    return _build(
        source,
        arrays,
        vehicle_names[as_buffer(codes, np.int64)],
        as_buffer(row_lines, np.int64),
        header,
        dt,
        ego,
        row_label="line",
        limits=limits,
        kinds=np.asarray(kinds, dtype=object) if type_index is not None else None,
    )


def read_parquet(
    path: str | os.PathLike[str],
    *,
    dt: float | None = None,
    ego: str | None = None,
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """Read a Parquet log with pyarrow; errors name the file, the row (0-based, as pandas
    counts), the column and the fix.

    Page checksums are verified where the file has them (:func:`write_table` writes them), so a
    damaged data page raises :class:`LogFormatError` instead of loading altered values. The row
    count in the footer is checked against ``limits`` before any column is read, and the file is
    read row group by row group within ``limits``' inflation budget
    (:func:`~emdp_drive._stream.read_parquet_table`)."""
    _check_arguments("read_parquet", dt, ego, limits)
    source = str(path)
    try:
        import pyarrow as pa
    except ImportError:
        raise ConfigError("reading Parquet needs pyarrow: `pip install emdp_drive[data]`") from None
    table, footer = read_parquet_table(
        path, limits=limits, what="a Parquet log", max_rows=limits.max_cells
    )
    try:
        key_values = footer.metadata or {}
        arrow_header = raw_header = key_values.get(_PARQUET_KEY)
        if b"ARROW:schema" in key_values:  # pyarrow's copy of the schema, metadata included
            arrow_schema = pa.ipc.read_schema(
                pa.py_buffer(base64.b64decode(key_values[b"ARROW:schema"], validate=True))
            )
            arrow_header = (arrow_schema.metadata or {}).get(_PARQUET_KEY)
        if raw_header != arrow_header:
            raise LogFormatError(
                f"{where(source, 'emdp_drive header')}the footer's two copies of the header "
                "(key-value metadata and the Arrow schema) disagree: the footer is damaged; "
                "re-export the file"
            )
        return _parquet_log(table, pa, source, dt, ego, limits)
    except EmdpError:
        raise
    except UnicodeDecodeError as exc:  # pyarrow decodes names and strings when asked for them
        raise LogFormatError(
            f"{source}: a column name or id is not valid UTF-8 ({exc.reason} at byte "
            f"{exc.start}); re-export the file"
        ) from None
    except (pa.ArrowException, OSError, ValueError, TypeError, IndexError, OverflowError) as exc:
        raise LogFormatError(
            f"{source}: not a readable Parquet file or damaged ({type(exc).__name__}: {exc}); "
            "re-export it"
        ) from None


def _parquet_log(
    table: Any, pa: Any, source: str, dt: float | None, ego: str | None, limits: Limits
) -> DrivingLog:
    """The log of a Parquet table read by :func:`read_parquet` (validated like the CSV)."""
    header: dict[str, Any] = {}
    schema_meta = table.schema.metadata or {}
    if _PARQUET_KEY in schema_meta:
        header = _parse_header(
            schema_meta[_PARQUET_KEY].decode("utf-8", "replace"), source, None, limits
        )
    missing = [name for name in COLUMNS if name not in table.column_names]
    if missing:
        raise LogFormatError(
            f"{where(source, missing[0])}missing column(s) {missing}; a tabular log needs "
            f"{', '.join(COLUMNS)}"
        )
    arrays: dict[str, np.ndarray] = {}
    for name in _NUMERIC:
        column = table.column(name)
        if not (pa.types.is_floating(column.type) or pa.types.is_integer(column.type)):
            raise LogFormatError(
                f"{where(source, name)}has type {column.type}, expected numbers; cast the "
                "column to float64"
            )
        if column.null_count:
            row = int(np.flatnonzero(column.is_null().to_numpy(zero_copy_only=False))[0])
            raise LogFormatError(f"{where(source, name)}row {row} is null; fill or drop it")
        values = column.to_numpy().astype(np.float64)
        bound = limits.value_limit(name)
        bad = ~(np.abs(values) <= bound)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise LogFormatError(
                f"{where(source, name)}row {row} holds {float(values[row])!r}, non-finite or "
                f"beyond ±{bound:g}; fix the value or drop the row"
            )
        arrays[name] = values
    id_column = table.column("id")
    if id_column.null_count:
        row = int(np.flatnonzero(id_column.is_null().to_numpy(zero_copy_only=False))[0])
        raise LogFormatError(f"{where(source, 'id')}row {row} is null; give every row an id")
    ids = np.asarray([str(v) for v in id_column.to_pylist()], dtype=object)
    long_ids = [i for i, v in enumerate(ids) if len(v) > limits.max_id_length]
    if long_ids:
        raise LogFormatError(
            f"{where(source, 'id')}row {long_ids[0]} holds an id of {len(ids[long_ids[0]])} "
            f"characters, beyond Limits.max_id_length={limits.max_id_length}"
        )
    kinds = None
    if _TYPE_COLUMN in table.column_names:
        type_column = table.column(_TYPE_COLUMN)
        if not (pa.types.is_string(type_column.type) or pa.types.is_large_string(type_column.type)):
            raise LogFormatError(
                f"{where(source, _TYPE_COLUMN)}has type {type_column.type}, expected text "
                f"({', '.join(AGENT_TYPES)})"
            )
        kinds = np.asarray(["" if v is None else v for v in type_column.to_pylist()], dtype=object)
    columns = {**arrays, "id": ids} if kinds is None else {**arrays, "id": ids, _TYPE_COLUMN: kinds}
    if "digest" in header and header["digest"] != _digest(header, columns):
        raise LogFormatError(
            f"{where(source, 'emdp_drive header')}the data digest does not match: the file was "
            "damaged (or edited without removing 'digest' from the emdp_drive metadata); "
            "re-export it"
        )
    rows = np.arange(table.num_rows, dtype=np.int64)
    return _build(
        source, arrays, ids, rows, header, dt, ego, row_label="row", limits=limits, kinds=kinds
    )


def _digest(header: Mapping[str, Any], values: Mapping[str, np.ndarray]) -> str:
    """SHA-256 over the header (without its digest) and every column, as a Parquet file we
    write carries it: the page checksums do not cover the footer, this does."""
    digest = hashlib.sha256()
    digest.update(
        json.dumps({k: v for k, v in header.items() if k != "digest"}, sort_keys=True).encode()
    )
    # agent_type only when present, so files written before the column keep their digest
    names = (*COLUMNS, _TYPE_COLUMN) if _TYPE_COLUMN in values else COLUMNS
    for name in names:
        if name in ("id", _TYPE_COLUMN):
            digest.update("\x00".join(str(v) for v in values[name]).encode("utf-8", "replace"))
        else:
            digest.update(np.ascontiguousarray(values[name], np.float64).tobytes())
    return digest.hexdigest()


_HEADER_FIX = "repair or delete the emdp_drive header (the '# emdp_drive:' line or the sidecar)"
_SIDECAR_BYTES = 1 << 20
"""Bytes a CSV sidecar may hold [B] (ours are a few hundred)."""


def _parse_header(
    text: str, source: str, line: int | None, limits: Limits = DEFAULT_LIMITS
) -> dict[str, Any]:
    header = parse_json(text, source, "emdp_drive header", _HEADER_FIX, limits=limits, line=line)
    if not isinstance(header, dict):
        raise LogFormatError(f"{where(source, 'emdp_drive header', line)}must be a JSON object")
    return header


def _sidecar_header(
    path: str | os.PathLike[str], limits: Limits = DEFAULT_LIMITS
) -> dict[str, Any]:
    """The header in :func:`csv_sidecar` of ``path``, or ``{}`` when there is none."""
    try:
        candidates = [csv_sidecar(path)]
        if Path(path).suffix.lower() == ".gz":  # gzipped by hand after writing: log.csv.json
            candidates.append(csv_sidecar(Path(path).with_suffix("")))
    except (TypeError, ValueError):
        return {}
    for sidecar in candidates:
        try:
            if not sidecar.exists():
                continue
        except (OSError, ValueError):  # e.g. a name too long once ".json" is appended
            continue
        data = read_bounded(sidecar, _SIDECAR_BYTES, "CSV sidecar (emdp_drive header JSON)")
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise LogFormatError(
                f"{where(str(sidecar), 'emdp_drive header')}not UTF-8 text ({exc.reason} at byte "
                f"{exc.start}); {_HEADER_FIX}"
            ) from None
        return _parse_header(text, str(sidecar), None, limits)
    return {}


def _header_number(header: Mapping[str, Any], key: str, source: str) -> float | None:
    """A finite number from the file's emdp_drive header, None when absent."""
    if key not in header or header[key] is None:
        return None
    value = header[key]
    number = None
    if not isinstance(value, bool) and isinstance(value, (int, float)):
        try:
            number = float(value)
        except OverflowError:
            number = None
    if number is None or not math.isfinite(number):
        shown = value if not isinstance(value, (str, list, dict)) else repr(value)[:40]
        raise LogFormatError(
            f"{where(source, 'emdp_drive header')}{key}={shown} is not a finite number; "
            "repair or delete the header line"
        )
    return number


def _streamed_duplicate(
    source: str, times: array, codes: array, lines: array, names: Mapping[str, int]
) -> None:
    """Raise the error of the first repeated (time, id) among the rows read so far."""
    time = np.frombuffer(memoryview(times), np.float64)
    code = np.frombuffer(memoryview(codes), np.int64)
    order = np.lexsort((code, time))
    same = (time[order[1:]] == time[order[:-1]]) & (code[order[1:]] == code[order[:-1]])
    first = int(np.flatnonzero(same)[0])
    earlier, later = sorted((int(order[first]), int(order[first + 1])))
    name = next(key for key, value in names.items() if value == code[later])
    raise LogFormatError(
        f"{where(source, 'id')}line {int(lines[later])}: vehicle {name!r} appears twice at "
        f"t={float(time[later]):g} s (also line {int(lines[earlier])}); keep one row per vehicle "
        "and step"
    )


def _build(
    source: str,
    arrays: Mapping[str, np.ndarray],
    ids: np.ndarray,
    rows: np.ndarray,
    header: Mapping[str, Any],
    dt: float | None,
    ego: str | None,
    *,
    row_label: str,
    limits: Limits = DEFAULT_LIMITS,
    kinds: np.ndarray | None = None,
) -> DrivingLog:
    """Rows -> ``[T, N]`` arrays with every check vectorised; ``rows`` maps a record to its
    line/row number for messages; ``kinds`` is the ``agent_type`` of each row (None: the file
    has no such column, every road user is a vehicle)."""

    def at(index: int) -> str:
        return f"{row_label} {int(rows[index])}"

    if rows.size == 0:
        raise LogFormatError(f"{source}: the table has no rows; a log needs at least one vehicle")
    for name in ("length", "width"):
        bad = arrays[name] <= 0
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise LogFormatError(
                f"{where(source, name)}{at(i)}: {name}={arrays[name][i]} must be > 0 m; give "
                "the vehicle its box size"
            )
    times = arrays["t"]
    unique_times = np.unique(times)
    header_t0 = _header_number(header, "t0", source)
    t0 = float(unique_times[0]) if header_t0 is None else min(header_t0, float(unique_times[0]))
    if dt is None:
        dt = _header_number(header, "dt", source)
    if dt is None:
        if unique_times.size < 2:
            raise LogFormatError(
                f"{where(source, 't')}all rows share one time, so the step cannot be inferred; "
                "pass dt= or add steps"
            )
        dt = float(np.min(np.diff(unique_times)))
    if not (np.isfinite(dt) and limits.min_dt <= dt <= limits.max_dt):
        raise LogFormatError(
            f"{where(source, 'dt')}step must lie in Limits.min_dt..max_dt = "
            f"{limits.min_dt:g}..{limits.max_dt:g} s, got {dt:g}; pass dt= or fix the times"
        )
    position = (times - t0) / dt
    step = np.rint(position).astype(np.int64)
    off = np.abs(position - step) > 1e-3 + 1e-9 * np.abs(position)
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise LogFormatError(
            f"{where(source, 't')}{at(i)}: t={float(times[i])!r} s is not on the grid t0 + k*dt "
            f"(t0={t0:g} s, dt={dt:g} s); resample the data to a constant step or pass dt="
        )
    # columns in order of first appearance, as the source listed them
    distinct, _, column = factorize(ids)
    vehicle_ids = np.asarray(distinct, dtype=object)
    num_steps = int(step.max()) + 1
    limits.check_grid(source, num_steps, int(vehicle_ids.size), records=int(rows.size))
    header_steps = _header_number(header, "num_steps", source)
    if header_steps is not None and header_steps > num_steps:
        try:  # trailing steps without any vehicle, as the writer recorded them
            limits.check_grid(None, int(header_steps), int(vehicle_ids.size), int(rows.size))
        except LogFormatError as exc:
            raise LogFormatError(
                f"{where(source, 'emdp_drive header')}num_steps={int(header_steps)} is absurd for "
                f"{num_steps} steps of data: {exc}; repair or delete the header line"
            ) from None
        num_steps = int(header_steps)
    shape = (num_steps, int(vehicle_ids.size))
    key = step * shape[1] + column
    sorted_keys = np.sort(key, kind="stable")
    duplicate = sorted_keys[1:] == sorted_keys[:-1]
    if duplicate.any():
        dup_key = sorted_keys[1:][duplicate][0]
        hits = np.flatnonzero(key == dup_key)[:2]
        raise LogFormatError(
            f"{where(source, 'id')}{at(hits[1])}: vehicle {str(vehicle_ids[column[hits[1]]])!r} "
            f"appears twice at t={float(times[hits[1]]):g} s (also {at(hits[0])}); keep one row per "
            "vehicle and step"
        )
    valid = np.zeros(shape, bool)
    valid[step, column] = True
    agent_type = None if kinds is None else _column_kinds(kinds, column, shape[1], source, at)
    fields = {
        name: scatter(
            step, column, arrays[name], shape, fill=1.0 if name in ("length", "width") else 0.0
        )
        for name in ("x", "y", "heading", "speed", "length", "width")
    }
    metadata = header.get("metadata") if isinstance(header.get("metadata"), dict) else {}
    metadata = {**metadata, "table_file": Path(source).name}
    known = set(vehicle_ids.tolist())
    if ego is not None and ego not in known:
        raise ConfigError(f"{source}: ego {ego!r} is not an id of the table")
    header_ego = header.get("ego")
    if header_ego is not None and not isinstance(header_ego, str):
        shown = repr(header_ego)[:40]
        raise LogFormatError(
            f"{where(source, 'emdp_drive header')}ego={shown} is not a vehicle id (text); "
            "repair or delete the header line"
        )
    if ego is None and isinstance(header_ego, str) and header_ego in known:
        ego = header["ego"]
    return DrivingLog.create(
        **fields,
        valid=valid,
        ids=[str(v) for v in vehicle_ids],
        dt=dt,
        t0=t0,
        ego=ego,
        metadata=metadata,
        source=source,
        limits=limits,
        agent_type=agent_type,
    )


def _column_kinds(
    kinds: np.ndarray, column: np.ndarray, num_columns: int, source: str, at: Any
) -> np.ndarray:
    """``[N]`` agent type of each column from the ``agent_type`` of each row, refusing unknown
    types and an id whose rows disagree."""
    kinds = kinds.astype(str)
    unknown = ~np.isin(kinds, AGENT_TYPES)
    if unknown.any():
        i = int(np.flatnonzero(unknown)[0])
        raise LogFormatError(
            f"{where(source, _TYPE_COLUMN)}{at(i)}: {str(kinds[i])[:40]!r} is not an agent type; "
            f"write one of {', '.join(AGENT_TYPES)} (or drop the column: all vehicles)"
        )
    per_column = np.full(num_columns, "vehicle", dtype=kinds.dtype)
    per_column[column[::-1]] = kinds[::-1]  # the first row of each column wins
    differ = per_column[column] != kinds
    if differ.any():
        i = int(np.flatnonzero(differ)[0])
        raise LogFormatError(
            f"{where(source, _TYPE_COLUMN)}{at(i)}: agent_type {str(kinds[i])!r} differs from "
            f"{str(per_column[column[i]])!r} on the id's earlier rows; give each id one type"
        )
    return per_column


def write_table(
    log: DrivingLog, path: str | os.PathLike[str], *, format: str | None = None
) -> Path:
    """Write ``log``'s valid slots as rows (sorted by step, then column) to CSV or Parquet,
    atomically (temp file beside ``path``, then rename; the mode follows the umask). Returns
    the path.

    Parquet gets page checksums, verified by :func:`read_parquet`. Ids that the CSV reader
    cannot give back exactly (empty, leading or trailing whitespace, a carriage return or NUL)
    raise :class:`ConfigError` before anything is written: rename them or write Parquet, which
    keeps any UTF-8 id.
    """
    path = Path(path)
    kind = _format(path, format)
    _check_ids(log.ids, path, kind)
    step, column = np.nonzero(log.valid)
    times = log.t0 + step * log.dt
    values = {
        "t": times,
        "id": log.ids[column].astype(str),
        "x": log.x[step, column],
        "y": log.y[step, column],
        "heading": log.heading[step, column].astype(np.float64),
        "speed": log.speed[step, column].astype(np.float64),
        "length": log.length[step, column].astype(np.float64),
        "width": log.width[step, column].astype(np.float64),
    }
    names: tuple[str, ...] = COLUMNS
    if log.agent_type is not None and np.any(log.agent_type != "vehicle"):
        values[_TYPE_COLUMN] = log.agent_type[column].astype(str)
        names = (*COLUMNS, _TYPE_COLUMN)  # optional: all-vehicle logs keep the old layout
    header = {
        "dt": log.dt,
        "t0": log.t0,
        "num_steps": log.num_steps,
        "ego": None if log.ego is None else str(log.ids[log.ego]),
        "metadata": dict(log.metadata),
        "columns": list(names),
    }
    if kind == "parquet":
        return atomic_write(path, lambda tmp: _write_parquet(values, header, str(tmp)))
    sidecar = json.dumps(header, indent=2) + "\n"
    atomic_write(csv_sidecar(path), lambda tmp: tmp.write_text(sidecar, encoding="utf-8"))
    return atomic_write(path, lambda tmp: _write_csv(values, tmp))


def _check_ids(ids: np.ndarray, path: Path, kind: str) -> None:
    """Refuse ids the format cannot carry exactly, naming the first one and the fix."""
    for index, text in enumerate(str(i) for i in ids):
        try:
            text.encode("utf-8")
        except UnicodeEncodeError:
            raise ConfigError(
                f"{path}: vehicle id {text!r} (column {index}) is not encodable as UTF-8; "
                "rename the vehicle"
            ) from None
        if kind != "csv":
            continue
        problem = (
            "is empty"
            if not text
            else "has leading or trailing whitespace, which the CSV reader strips"
            if text != text.strip()
            else "holds a carriage return, which ends a CSV line"
            if "\r" in text
            else "holds a NUL character"
            if "\x00" in text
            else None
        )
        if problem is not None:
            raise ConfigError(
                f"{path}: vehicle id {text!r} (column {index}) {problem}, so the CSV would not "
                "read back the same log; rename the vehicle or write Parquet (.parquet)"
            )


def _written_columns(values: Mapping[str, np.ndarray]) -> tuple[str, ...]:
    return (*COLUMNS, _TYPE_COLUMN) if _TYPE_COLUMN in values else COLUMNS


def _write_csv(values: Mapping[str, np.ndarray], target: Path) -> None:
    names = _written_columns(values)
    with open(target, "w", encoding="utf-8", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(names)
        # repr() of a float round-trips exactly; rows are written in one pass (I/O bound)
        text_columns = [
            values[name].tolist()
            if name in ("id", _TYPE_COLUMN)
            else [repr(v) for v in values[name].tolist()]
            for name in names
        ]
        writer.writerows(zip(*text_columns, strict=True))


def _write_parquet(
    values: Mapping[str, np.ndarray], header: Mapping[str, Any], target: str
) -> None:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ConfigError("writing Parquet needs pyarrow: `pip install emdp_drive[data]`") from None
    table = pa.table({name: values[name] for name in _written_columns(values)})
    header = {**header, "digest": _digest(header, values)}
    table = table.replace_schema_metadata({_PARQUET_KEY: json.dumps(header).encode()})
    pq.write_table(table, target, write_page_checksum=True)
