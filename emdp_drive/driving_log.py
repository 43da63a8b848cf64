"""`DrivingLog`: every road user of a recording as a struct of ``[T, N]`` arrays, and its
``.npz`` file.

A log is the unit users bring (from SUMO, highway-env or a dataset): the readers of
:mod:`emdp_drive.sources` make one, :func:`~emdp_drive.sources.detect.load_log` reads any file
as one, and :func:`~emdp_drive.log_replay.to_demonstrations` turns its vehicles into egos with
every other one replayed. This module knows none of them: it holds the data type, its checks and
transforms, and the ``.npz`` format of :meth:`DrivingLog.save` / :meth:`DrivingLog.load`.

Coordinates follow the project contract: metres, seconds, heading in radians counter-clockwise
from +x, the reference point at the centre of the vehicle's box. ``x`` and ``y`` are float64:
map-projected coordinates reach 1e5..1e6 m, where float32 spacing (6 cm at 1e6 m) would break the
centimetre replay fidelity the kernel is tested against.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import atomic_savez
from ._stream import check_members, file_kind, file_size, parse_json
from .errors import ConfigError, LogFormatError, where
from .limits import DEFAULT_LIMITS, Limits, check_limits
from .road import RoadGeometry

__all__ = [
    "AGENT_TYPES",
    "FORMAT_VERSION",
    "LOG_BUILD_CELL_BYTES",
    "LOG_CELL_BYTES",
    "DrivingLog",
    "check_log_path",
    "checked_log_path",
    "is_npz",
    "npy_header",
]

FORMAT_VERSION = 1
"""Version of the ``.npz`` layout written by :meth:`DrivingLog.save`."""

AGENT_TYPES = ("vehicle", "pedestrian", "cyclist", "other")
"""Kinds of road user a log column may be (:attr:`DrivingLog.agent_type`)."""

LOG_BUILD_CELL_BYTES = 160
"""Bytes [B] one ``[T, N]`` cell takes at the peak of building a :class:`DrivingLog` from a
recorder's or reader's grids: its six float64 grids and mask (49 B), then
:meth:`DrivingLog.create`'s float32 copies, heading wrap and validation temporaries (141 B in
all measured with ``read_fcd``); the finished log keeps 33 B per cell."""
LOG_CELL_BYTES = 33
"""Bytes [B] one ``[T, N]`` cell of a finished :class:`DrivingLog` keeps (its float32 grids,
mask and per-vehicle fields, on the high side)."""

_FLOAT_FIELDS = ("x", "y", "heading", "speed", "length", "width")
_DTYPES = {
    "x": "float64",
    "y": "float64",
    "heading": "float32",
    "speed": "float32",
    "length": "float32",
    "width": "float32",
    "valid": "bool_",
}


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True, slots=True)
class DrivingLog:
    """A recording of N road users over T steps of ``dt`` seconds.

    Attributes:
        x: ``[T, N]`` float64 box-centre x [m].
        y: ``[T, N]`` float64 box-centre y [m].
        heading: ``[T, N]`` float32 heading [rad, CCW from +x], wrapped to [-pi, pi).
        speed: ``[T, N]`` float32 speed along the heading [m/s].
        length: ``[T, N]`` float32 box length [m].
        width: ``[T, N]`` float32 box width [m].
        valid: ``[T, N]`` bool, the vehicle exists at that step. Invalid slots hold finite
            placeholder values (0 for poses, the last known size for boxes) that are never read.
        ids: ``[N]`` str, unique vehicle ids from the source.
        dt: step [s], > 0.
        t0: time of step 0 in the source's clock [s].
        ego: default ego column (e.g. the vehicle the source calls the ego), or None.
        metadata: JSON-serialisable facts about the source (``source``, ``scenario``, ``seed``,
            ``units``...).
        road: the road's lanes when the source has them, else None.
        agent_type: ``[N]`` str, one of :data:`AGENT_TYPES` per column (None when built means
            all ``"vehicle"``).
    """

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    length: np.ndarray
    width: np.ndarray
    valid: np.ndarray
    ids: np.ndarray
    dt: float
    t0: float = 0.0
    ego: int | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)
    road: RoadGeometry | None = None
    agent_type: np.ndarray | None = None

    def __post_init__(self) -> None:
        kinds = (
            np.full(np.shape(self.valid)[-1:], "vehicle")
            if self.agent_type is None
            else np.asarray(self.agent_type, dtype=str)
        )
        object.__setattr__(self, "agent_type", kinds)

    # -- construction --------------------------------------------------------------------------

    @classmethod
    def create(
        cls,
        *,
        x: Any,
        y: Any,
        heading: Any,
        speed: Any,
        length: Any,
        width: Any,
        valid: Any,
        ids: Sequence[str] | np.ndarray | None = None,
        dt: float,
        t0: float = 0.0,
        ego: int | str | None = None,
        metadata: Mapping[str, Any] | None = None,
        road: RoadGeometry | None = None,
        source: str | None = None,
        limits: Limits = DEFAULT_LIMITS,
        agent_type: Sequence[str] | np.ndarray | None = None,
    ) -> DrivingLog:
        """Build a log from array-likes: converts dtypes, wraps headings, fills invalid slots with
        finite placeholders, then :meth:`validate` with ``limits``. ``length`` and ``width`` may
        be ``[N]``. ``source`` names the file or object in error messages; ``agent_type`` is
        ``[N]`` of :data:`AGENT_TYPES` (default all ``"vehicle"``)."""
        valid_arr = np.asarray(valid)
        if valid_arr.ndim != 2:
            raise LogFormatError(
                f"{where(source, 'valid')}must have shape [T, N], got {valid_arr.shape}"
            )
        if valid_arr.dtype != bool:
            raise LogFormatError(f"{where(source, 'valid')}must be boolean, got {valid_arr.dtype}")
        shape = valid_arr.shape
        arrays: dict[str, np.ndarray] = {}
        for name, value in (
            ("x", x),
            ("y", y),
            ("heading", heading),
            ("speed", speed),
            ("length", length),
            ("width", width),
        ):
            kind = (
                np.asarray(value).dtype.kind
                if not isinstance(value, np.ndarray)
                else value.dtype.kind
            )
            if kind not in _REAL_KINDS:  # complex would lose its imaginary part, text be parsed
                raise LogFormatError(
                    f"{where(source, name)}holds {_KIND_NAMES.get(kind, 'non-numbers')}, expected "
                    "real numbers (float or integer)"
                )
            try:
                array = np.array(value, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise LogFormatError(f"{where(source, name)}not numeric ({exc})") from None
            if name in ("length", "width") and array.ndim == 1 and array.shape[0] == shape[1]:
                array = np.broadcast_to(array, shape).copy()
            if array.shape != shape:
                raise LogFormatError(
                    f"{where(source, name)}has shape {array.shape}, expected [T, N] = {shape} like "
                    "'valid'"
                )
            bad = valid_arr & ~np.isfinite(array)
            if bad.any():
                t, n = (int(i) for i in np.argwhere(bad)[0])
                raise LogFormatError(
                    f"{where(source, name)}non-finite value {array[t, n]} at step {t}, vehicle "
                    f"column {n} where the vehicle is valid; fix the source or mark it invalid"
                )
            if name == "heading":
                huge = valid_arr & ~(np.abs(array) <= limits.max_abs_heading)
                if huge.any():
                    t, n = (int(i) for i in np.argwhere(huge)[0])
                    raise LogFormatError(
                        f"{where(source, name)}{float(array[t, n])!r} rad at step {t}, vehicle "
                        f"column {n} is beyond Limits.max_abs_heading="
                        f"{limits.max_abs_heading:g}; fix the value"
                    )
                array = _wrap(array)
            arrays[name] = array
        # finite placeholders in invalid slots: poses 0, box sizes from the vehicle's mean size
        for name in ("x", "y", "heading", "speed"):
            arrays[name][~valid_arr] = 0.0
        for name in ("length", "width"):
            array = arrays[name]
            counts = valid_arr.sum(axis=0)
            mean = np.where(
                counts > 0, np.where(valid_arr, array, 0).sum(axis=0) / np.maximum(counts, 1), 1.0
            )
            arrays[name] = np.where(valid_arr, array, mean[None, :])
        num_vehicles = shape[1]
        if ids is not None:
            texts = [str(i) for i in ids]
            if any("\x00" in text for text in texts):
                # NumPy's text arrays drop trailing NULs: such an id would silently change
                raise LogFormatError(
                    f"{where(source, 'ids')}an id holds a NUL character; rename the vehicle"
                )
        ids_arr = (
            np.array([str(i) for i in range(num_vehicles)])
            if ids is None
            else np.asarray(texts, dtype=str)
        )
        if ids_arr.shape != (num_vehicles,):
            raise LogFormatError(
                f"{where(source, 'ids')}has {ids_arr.shape[0]} ids for {num_vehicles} vehicle columns"
            )
        ego_index = None
        if ego is not None:
            ego_index = _resolve_vehicle(ids_arr, ego, source)
        log = cls(
            x=arrays["x"],
            y=arrays["y"],
            heading=arrays["heading"].astype(np.float32),
            speed=arrays["speed"].astype(np.float32),
            length=arrays["length"].astype(np.float32),
            width=arrays["width"].astype(np.float32),
            valid=valid_arr.copy(),
            ids=ids_arr,
            dt=_real_scalar(dt, "dt", source),
            t0=_real_scalar(t0, "t0", source),
            ego=ego_index,
            metadata=dict(metadata or {}),
            road=road,
            agent_type=None if agent_type is None else np.asarray(agent_type, dtype=str),
        )
        log.validate(source, limits=limits)
        return log

    def validate(self, source: str | None = None, *, limits: Limits = DEFAULT_LIMITS) -> None:
        """Raise :class:`LogFormatError` (naming ``source``, the field and the fix) when the log
        breaks the contract: shapes, dtypes, finiteness, dt, ids, ego, box sizes, and the value
        limits the readers apply (:class:`~emdp_drive.limits.Limits`: positions, speeds, sizes,
        times, dt; headings wrapped to [-pi, pi])."""
        if self.valid.ndim != 2 or self.valid.dtype != bool:
            raise LogFormatError(f"{where(source, 'valid')}must be a bool [T, N] array")
        shape = self.valid.shape
        if shape[0] == 0 or shape[1] == 0:
            raise LogFormatError(
                f"{where(source, 'valid')}the log is empty (shape {shape}); record at least one "
                "vehicle over at least two steps"
            )
        for name in _FLOAT_FIELDS:
            array = getattr(self, name)
            if array.shape != shape:
                raise LogFormatError(
                    f"{where(source, name)}has shape {array.shape}, expected {shape}"
                )
            if not np.all(np.isfinite(array)):
                raise LogFormatError(
                    f"{where(source, name)}holds NaN or inf; invalid slots must hold finite "
                    "placeholders (DrivingLog.create fills them)"
                )
            _check_magnitude(source, name, array, limits)
        sizes_bad = self.valid & ((self.length <= 0) | (self.width <= 0))
        if sizes_bad.any():
            t, n = (int(i) for i in np.argwhere(sizes_bad)[0])
            raise LogFormatError(
                f"{where(source, 'length/width')}vehicle {str(self.ids[n])!r} has a non-positive box "
                f"size at step {t}; give its vehicle type a length and width"
            )
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise LogFormatError(
                f"{where(source, 'dt')}must be a positive number of seconds, got {self.dt}"
            )
        if not limits.min_dt <= self.dt <= limits.max_dt:
            raise LogFormatError(
                f"{where(source, 'dt')}{self.dt:g} s is outside Limits.min_dt..max_dt = "
                f"{limits.min_dt:g}..{limits.max_dt:g} s; fix the step"
            )
        if not np.isfinite(self.t0):
            raise LogFormatError(f"{where(source, 't0')}must be finite, got {self.t0}")
        if not abs(self.t0) <= limits.max_abs_time:
            raise LogFormatError(
                f"{where(source, 't0')}{self.t0:g} s is beyond Limits.max_abs_time="
                f"{limits.max_abs_time:g} s; fix the start time"
            )
        if self.ids.shape != (shape[1],):
            raise LogFormatError(f"{where(source, 'ids')}must have shape [N] = ({shape[1]},)")
        unique, counts = np.unique(self.ids, return_counts=True)
        if np.any(counts > 1):
            raise LogFormatError(
                f"{where(source, 'ids')}duplicate vehicle ids {list(unique[counts > 1][:5])}; every "
                "column must be a different vehicle"
            )
        if self.ego is not None:
            if not 0 <= self.ego < shape[1]:
                raise LogFormatError(
                    f"{where(source, 'ego')}column {self.ego} out of range 0..{shape[1] - 1}"
                )
            if not self.valid[:, self.ego].any():
                raise LogFormatError(
                    f"{where(source, 'ego')}the ego {str(self.ids[self.ego])!r} is never valid; pick a "
                    "vehicle that appears in the log"
                )
        try:
            json.dumps(dict(self.metadata))
        except (TypeError, ValueError) as exc:
            raise LogFormatError(
                f"{where(source, 'metadata')}must be JSON-serialisable ({exc})"
            ) from None
        if self.road is not None:
            self.road.validate(source)
        kinds = self.agent_type
        if kinds is None or kinds.shape != (shape[1],):
            raise LogFormatError(
                f"{where(source, 'agent_type')}must have shape [N] = ({shape[1]},)"
            )
        unknown = sorted(set(kinds.tolist()) - set(AGENT_TYPES))
        if unknown:
            raise LogFormatError(
                f"{where(source, 'agent_type')}unknown agent types {unknown[:5]}; use one of "
                f"{', '.join(AGENT_TYPES)}"
            )

    # -- basic facts ---------------------------------------------------------------------------

    @property
    def num_steps(self) -> int:
        """T."""
        return int(self.valid.shape[0])

    @property
    def num_vehicles(self) -> int:
        """N."""
        return int(self.valid.shape[1])

    @property
    def duration(self) -> float:
        """(T - 1) * dt [s]."""
        return (self.num_steps - 1) * self.dt

    @property
    def times(self) -> np.ndarray:
        """``[T]`` float64 time of each step [s]."""
        return self.t0 + self.dt * np.arange(self.num_steps)

    def index_of(self, vehicle: int | str) -> int:
        """Column of a vehicle given by id (str) or column (int); ConfigError if unknown."""
        return _resolve_vehicle(self.ids, vehicle, None, error=ConfigError)

    def presence_intervals(self, column: int) -> list[tuple[int, int]]:
        """Maximal runs ``[start, stop)`` of steps where vehicle ``column`` is valid."""
        valid = np.concatenate([[False], self.valid[:, column], [False]])
        edges = np.flatnonzero(np.diff(valid.astype(np.int8)))
        return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]

    # -- transforms ----------------------------------------------------------------------------

    def slice_steps(self, start: int, stop: int) -> DrivingLog:
        """The sub-log of steps ``[start, stop)``; vehicles never valid in it are kept (masked)."""
        if not 0 <= start < stop <= self.num_steps:
            raise ConfigError(f"DrivingLog.slice_steps: need 0 <= start < stop <= {self.num_steps}")
        cut = slice(start, stop)
        return replace(
            self,
            **{name: getattr(self, name)[cut] for name in (*_FLOAT_FIELDS, "valid")},
            t0=self.t0 + start * self.dt,
        )

    def resample(self, dt: float) -> DrivingLog:
        """The log on a new step ``dt`` [s] over the same time span.

        Positions, speeds and sizes are interpolated linearly; headings are unwrapped per
        vehicle before interpolation. A new step is valid only when both logged steps around it
        are valid (no interpolation across a gap), or when it coincides with a valid step.
        """
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigError(f"DrivingLog.resample: 'dt' must be > 0, got {dt}")
        old_t = np.arange(self.num_steps) * self.dt
        new_t = np.arange(int(np.floor(old_t[-1] / dt + 1e-9)) + 1) * dt
        position = new_t / self.dt
        lower = np.clip(np.floor(position + 1e-9).astype(np.int64), 0, self.num_steps - 1)
        upper = np.minimum(lower + 1, self.num_steps - 1)
        frac = np.clip(position - lower, 0.0, 1.0)
        exact = frac < 1e-9
        frac = np.where(exact, 0.0, frac)[:, None]
        valid = self.valid[lower] & (self.valid[upper] | exact[:, None])
        unwrapped = np.unwrap(np.where(self.valid, self.heading.astype(np.float64), 0.0), axis=0)
        out: dict[str, np.ndarray] = {}
        for name in _FLOAT_FIELDS:
            array = unwrapped if name == "heading" else getattr(self, name).astype(np.float64)
            out[name] = array[lower] * (1.0 - frac) + array[upper] * frac
        return DrivingLog.create(
            **out,  # type: ignore[arg-type]
            valid=valid,
            ids=self.ids,
            dt=dt,
            t0=self.t0,
            ego=self.ego,
            metadata={**self.metadata, "resampled_from_dt": self.dt},
            road=self.road,
            agent_type=self.agent_type,
        )

    # -- files ---------------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the log to ``path`` (``.npz``) atomically: a temp file in the same folder is
        renamed over the target, so a crash never leaves a half-written log."""
        path = Path(path)
        arrays: dict[str, Any] = {name: getattr(self, name) for name in (*_FLOAT_FIELDS, "valid")}
        arrays.update(
            ids=self.ids.astype(str),
            dt=np.float64(self.dt),
            t0=np.float64(self.t0),
            ego=np.int64(-1 if self.ego is None else self.ego),
            metadata=np.array(json.dumps(dict(self.metadata))),
            format_version=np.int64(FORMAT_VERSION),
            kind=np.array("emdp_drive.DrivingLog"),
        )
        if self.agent_type is not None and np.any(self.agent_type != "vehicle"):
            arrays["agent_type"] = self.agent_type.astype(str)  # optional key: old files load
        if self.road is not None:
            arrays.update(
                road_centerline=self.road.centerline,
                road_point_valid=self.road.point_valid,
                road_width=self.road.width,
                road_lane_ids=self.road.lane_ids.astype(str),
                road_speed_limit=np.asarray(self.road.speed_limit, np.float32),
            )
        return atomic_savez(path, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS) -> DrivingLog:
        """Read a ``.npz`` written by :meth:`save` (files of other formats:
        :func:`~emdp_drive.sources.detect.load_log`).

        Every member's header is checked against ``limits`` before its data is read, and any
        damage (bad CRC, truncated or foreign file, wrong shapes, dtypes or values) raises
        :class:`LogFormatError` naming the file and the field.
        """
        path = checked_log_path(path, limits, "DrivingLog.load")
        if not is_npz(path):
            raise LogFormatError(
                f"{path}: not a .npz log (no zip signature); DrivingLog.load reads what "
                "DrivingLog.save writes, load_log reads every supported format"
            )
        return _load_npz(str(path), limits)


def _check_magnitude(source: str | None, name: str, array: np.ndarray, limits: Limits) -> None:
    """The shared value limits (:class:`Limits`) on one ``[T, N]`` field of a log."""
    if name == "heading":
        bound, what = np.pi + 1e-5, "pi (headings are stored wrapped to [-pi, pi))"
    else:
        bound = limits.value_limit(name)
        what = f"Limits.{_LIMIT_NAMES[name]}={bound:g}"
    bad = ~(np.abs(array) <= bound)
    if bad.any():
        t, n = (int(i) for i in np.argwhere(bad)[0])
        raise LogFormatError(
            f"{where(source, name)}{float(array[t, n])!r} at step {t}, vehicle column {n} is "
            f"beyond {what}; fix the value (DrivingLog.create wraps headings)"
        )


_LIMIT_NAMES = {
    "x": "max_abs_position",
    "y": "max_abs_position",
    "speed": "max_abs_speed",
    "length": "max_size",
    "width": "max_size",
}


def _resolve_vehicle(
    ids: np.ndarray, vehicle: int | str, source: str | None, error: type[Exception] = LogFormatError
) -> int:
    if isinstance(vehicle, (int, np.integer)) and not isinstance(vehicle, bool):
        if not 0 <= int(vehicle) < ids.shape[0]:
            raise error(
                f"{where(source, 'ego')}vehicle column {vehicle} out of range 0..{ids.shape[0] - 1}"
            )
        return int(vehicle)
    matches = np.flatnonzero(ids == str(vehicle))
    if matches.size == 0:
        sample = ", ".join(repr(str(i)) for i in ids[:8])
        raise error(
            f"{where(source, 'ego')}unknown vehicle id {vehicle!r}; the log has {ids.shape[0]} "
            f"vehicles, e.g. {sample}"
        )
    return int(matches[0])


_GRID_KEYS = (*_FLOAT_FIELDS, "valid")
_SCALAR_KEYS = ("dt", "t0", "ego", "format_version")
_TEXT_KEYS = ("metadata", "kind")
_TYPE_KEYS = ("agent_type",)
_ROAD_KEYS = (
    "road_centerline",
    "road_point_valid",
    "road_width",
    "road_lane_ids",
    "road_speed_limit",
)
_READ_ERRORS = (
    zipfile.BadZipFile,
    zlib.error,
    OSError,
    EOFError,
    ValueError,
    TypeError,
    KeyError,
    NotImplementedError,
    RuntimeError,
    OverflowError,
    IndexError,
    AttributeError,
)
"""What zipfile, zlib and ``numpy.lib.format`` raise on a damaged ``.npz`` member (bad CRC,
truncated deflate stream, unsupported compression, bad header...)."""


def npy_header(handle: Any) -> tuple[Any, Any]:
    """(shape, dtype) from the header of the ``.npy`` stream ``handle`` (version 1.0 or 2.0),
    left positioned at the data; ValueError for another version."""
    version = np.lib.format.read_magic(handle)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(handle)
    elif version == (2, 0):
        shape, _, dtype = np.lib.format.read_array_header_2_0(handle)
    else:
        raise ValueError(f"unsupported .npy version {version}")
    return shape, dtype


def _member_header(zf: zipfile.ZipFile, member: str) -> tuple[tuple[int, ...], np.dtype, int]:
    """Shape, dtype and header size [B] of a ``.npy`` member, without reading its data."""
    with zf.open(member) as handle:
        shape, dtype = npy_header(handle)
        offset = handle.tell()
    if not isinstance(shape, tuple) or not all(
        isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape
    ):
        raise ValueError(f"shape {shape!r} is not a tuple of sizes")
    return tuple(shape), np.dtype(dtype), int(offset)


_NEEDED = {
    *("x", "y", "heading", "speed", "length", "width", "valid", "ids"),
    *("dt", "t0", "ego", "format_version", "metadata", "kind", "agent_type"),
    *("road_centerline", "road_point_valid", "road_width", "road_lane_ids", "road_speed_limit"),
}
"""Members :meth:`DrivingLog.load` reads; any other member of an ``.npz`` is never decompressed."""


def _read_npz(name: str, limits: Limits) -> dict[str, np.ndarray]:
    """The members of the ``.npz`` at ``name`` that a log holds (:data:`_NEEDED`), each header
    checked against ``limits`` before its data is read, their declared sizes against
    ``limits.max_decompressed_bytes``, and ``valid`` read first so a grid with almost no valid
    cell is refused before its float members are inflated; LogFormatError on anything damaged."""
    member = "(the zip directory)"
    try:
        with zipfile.ZipFile(name) as zf:
            infos = {info.filename: info for info in zf.infolist()}
            members = {
                m[: -len(".npy")]: m
                for m in infos
                if m.endswith(".npy") and m[: -len(".npy")] in _NEEDED
            }
            # the declared sizes bound what is inflated (checked against the headers below)
            sizes = {m: infos[m].file_size for m in members.values()}
            check_members(name, sizes, file_size(name), limits)
            headers = {}
            offsets = {}
            for key, member in members.items():
                try:
                    shape, dtype, offset = _member_header(zf, member)
                except (zipfile.BadZipFile, zlib.error, EOFError, OSError):
                    raise
                except Exception as exc:  # numpy's header parser: SyntaxError, TokenError...
                    raise LogFormatError(
                        f"{where(name, key)}the .npy header of member {member!r} is damaged "
                        f"({type(exc).__name__}: {_one_line(str(exc), 200)}); re-save or re-record "
                        "the log"
                    ) from None
                headers[key] = (shape, dtype)
                offsets[key] = offset
            if "valid" in headers:
                valid_shape = headers["valid"][0]
                if len(valid_shape) != 2:
                    raise LogFormatError(
                        f"{where(name, 'valid')}has shape {valid_shape}, expected [T, N]"
                    )
                limits.check_grid(name, *valid_shape, field="valid")
            for key, (shape, dtype) in headers.items():
                _check_member(name, key, shape, dtype, headers, limits)
                # the zip directory's size and the header must agree: the member then cannot
                # inflate beyond what was checked (zipfile stops at the declared size)
                expected = offsets[key] + math.prod(shape) * dtype.itemsize
                declared = infos[members[key]].file_size
                if declared != expected:
                    raise LogFormatError(
                        f"{where(name, key)}member {members[key]!r} declares {declared} bytes, "
                        f"its header ({shape} of {dtype}) needs {expected}; the file is damaged, "
                        "re-save or re-record the log"
                    )
            arrays = {}
            for key in sorted(members, key=lambda k: k != "valid"):  # valid first
                member = members[key]
                with zf.open(member) as handle:
                    arrays[key] = np.lib.format.read_array(handle, allow_pickle=False)
                grid = arrays[key]
                if key == "valid" and grid.dtype == bool and grid.ndim == 2:
                    # an almost empty grid: refused before the float members are inflated
                    steps, vehicles = grid.shape
                    limits.check_grid(name, steps, vehicles, records=int(grid.sum()), field="valid")
            return arrays
    except LogFormatError:
        raise
    except _READ_ERRORS as exc:
        raise LogFormatError(
            f"{name}: not a readable .npz log, member {member!r} is damaged "
            f"({type(exc).__name__}: {exc}); re-save or re-record the log"
        ) from None


_REAL = ("fiu", "real numbers (float or integer)")
_MEMBER_KINDS = {
    **{key: _REAL for key in (*_FLOAT_FIELDS, "dt", "t0")},
    **{key: _REAL for key in ("road_centerline", "road_width", "road_speed_limit")},
    "valid": ("b", "booleans"),
    "road_point_valid": ("b", "booleans"),
    "ego": ("iu", "an integer (a vehicle column, -1 for none)"),
    "format_version": ("iu", "an integer"),
}
"""The dtype kinds a member may have: no complex numbers, text where numbers belong, or
fractional columns."""


def _check_member(
    name: str,
    key: str,
    shape: tuple[int, ...],
    dtype: np.dtype,
    headers: Mapping[str, tuple[tuple[int, ...], np.dtype]],
    limits: Limits,
) -> None:
    """A member's claimed shape and dtype are what :meth:`DrivingLog.save` writes."""
    grid = headers["valid"][0] if "valid" in headers else None
    if dtype.hasobject:
        raise LogFormatError(f"{where(name, key)}holds Python objects; a log holds only arrays")
    if key in _GRID_KEYS and grid is not None and shape != grid:
        raise LogFormatError(
            f"{where(name, key)}has shape {shape}, expected [T, N] = {grid} like 'valid'"
        )
    road_ndim = {
        "road_centerline": 3,
        "road_point_valid": 2,
        "road_width": 1,
        "road_lane_ids": 1,
        "road_speed_limit": 1,
    }
    if key in road_ndim and len(shape) != road_ndim[key]:
        raise LogFormatError(
            f"{where(name, key)}must have {road_ndim[key]} axes, has shape {shape}; re-save the log"
        )
    if key in _SCALAR_KEYS and shape != ():
        raise LogFormatError(f"{where(name, key)}must be a single number, has shape {shape}")
    kinds = _MEMBER_KINDS.get(key)
    if kinds is not None and dtype.kind not in kinds[0]:
        raise LogFormatError(
            f"{where(name, key)}has dtype {dtype}, expected {kinds[1]}; the file was not written "
            "by DrivingLog.save or was edited: re-save the log"
        )
    if key in ("ids", "road_lane_ids", *_TEXT_KEYS, *_TYPE_KEYS):
        if dtype.kind not in "US":
            raise LogFormatError(f"{where(name, key)}must be text, has dtype {dtype}")
    if key in ("ids", *_TYPE_KEYS) and grid is not None and shape != (grid[1],):
        raise LogFormatError(f"{where(name, key)}has shape {shape}, expected [N] = ({grid[1]},)")
    if key in ("ids", "road_lane_ids") and dtype.itemsize > 4 * limits.max_id_length:
        raise LogFormatError(
            f"{where(name, key)}ids of {dtype.itemsize // 4} characters, beyond "
            f"Limits.max_id_length={limits.max_id_length}"
        )
    elements = 1
    for size in shape:
        elements *= size
    if elements * max(dtype.itemsize, 1) > 8 * limits.max_cells + (1 << 24):
        raise LogFormatError(
            f"{where(name, key)}claims shape {shape} of {dtype} "
            f"({elements * dtype.itemsize / 2**30:.1f} GiB), beyond Limits.max_cells="
            f"{limits.max_cells}; the file is corrupt"
        )


def check_log_path(path: Path) -> None:
    """:class:`LogFormatError` for a path that names no file (nothing there, a folder, a named
    pipe...): asked before any open, since a named pipe without a writer would block."""
    name = str(path)
    try:
        kind = file_kind(path)
    except LogFormatError as exc:
        if "no such file" not in str(exc):
            raise
        raise LogFormatError(
            f"{name}: no such file; record one with `emdp-drive record` or check the path"
        ) from None
    if kind is not None:
        raise LogFormatError(
            f"{name}: is {kind}, not a log file; pass a .npz log or a file of a supported format"
        )


def checked_log_path(path: object, limits: object, caller: str) -> Path:
    """The arguments of a loader (``caller`` names it in the messages) checked before anything
    is read: ``path`` a str or path naming a file (:func:`check_log_path`), ``limits`` a
    :class:`Limits`. Returns ``path`` as a :class:`Path`."""
    if not isinstance(path, (str, os.PathLike)):
        raise ConfigError(f"{caller}: expected a path, got {type(path).__name__}")
    check_limits(limits, caller)
    path = Path(path)
    check_log_path(path)
    return path


def is_npz(path: Path) -> bool:
    """Whether ``path`` is to be read as a ``.npz`` log: its suffix, or a zip signature."""
    return path.suffix.lower() == ".npz" or _starts_with(path, b"PK")


def _load_npz(name: str, limits: Limits) -> DrivingLog:
    """The log in the ``.npz`` at ``name`` (:meth:`DrivingLog.load`)."""
    npz = _read_npz(name, limits)
    keys = set(npz)
    if "format_version" not in keys:
        raise LogFormatError(
            f"{where(name, 'format_version')}missing; this .npz was not written by DrivingLog.save"
        )
    raw_version = npz["format_version"]
    if raw_version.dtype.kind not in "iu" or int(raw_version) != FORMAT_VERSION:
        raise LogFormatError(
            f"{where(name, 'format_version')}is {raw_version!s}, this emdp_drive reads version "
            f"{FORMAT_VERSION}; re-record the log or upgrade emdp_drive"
        )
    required = (*_FLOAT_FIELDS, "valid", "ids", "dt", "t0", "ego", "metadata")
    for key in required:
        if key not in keys:
            raise LogFormatError(f"{where(name, key)}missing from the log file")
    key = "road"
    try:
        road = None
        if "road_centerline" in keys:
            road = RoadGeometry(
                centerline=npz["road_centerline"],
                point_valid=npz["road_point_valid"],
                width=npz["road_width"],
                lane_ids=npz["road_lane_ids"],
                speed_limit=npz["road_speed_limit"] if "road_speed_limit" in keys else None,
            )
            far = ~(np.abs(road.centerline) <= limits.max_abs_position)
            if far.any() or not np.all(road.width <= limits.max_size):
                raise LogFormatError(
                    f"{where(name, 'road')}lane points beyond Limits.max_abs_position="
                    f"{limits.max_abs_position:g} m or widths beyond Limits.max_size; re-save the log"
                )
        key = "ego"
        ego = int(npz["ego"])
        key = "metadata"
        metadata = parse_json(
            str(npz["metadata"]), name, "metadata", "re-save the log", limits=limits
        )
        if not isinstance(metadata, dict):
            raise LogFormatError(f"{where(name, 'metadata')}must be a JSON object")
        key = "valid"
        if npz["valid"].dtype != bool:
            raise LogFormatError(f"{where(name, 'valid')}must be boolean, has {npz['valid'].dtype}")
        key = "dt"
        dt = float(npz["dt"])
        key = "t0"
        t0 = float(npz["t0"])
        key = "fields"
        log = DrivingLog(
            **{item: npz[item].astype(getattr(np, dtype)) for item, dtype in _DTYPES.items()},
            ids=npz["ids"].astype(str),
            dt=dt,
            t0=t0,
            ego=None if ego < 0 else ego,
            metadata=metadata,
            road=road,
            agent_type=npz["agent_type"].astype(str) if "agent_type" in keys else None,
        )
    except LogFormatError as exc:
        message = str(exc)
        raise LogFormatError(
            message if message.startswith(name) else f"{name}: {message}"
        ) from None
    except (KeyError, ValueError, TypeError, OverflowError, RecursionError, IndexError) as exc:
        raise LogFormatError(
            f"{where(name, key)}corrupt log file ({type(exc).__name__}: {exc})"
        ) from None
    log.validate(name, limits=limits)
    return log


_REAL_KINDS = frozenset("iuf")
"""NumPy dtype kinds of real numbers: signed and unsigned integers, floats."""
_KIND_NAMES = {
    "b": "booleans",
    "c": "complex numbers",
    "U": "text",
    "S": "bytes",
    "O": "Python objects",
    "M": "dates",
    "m": "time spans",
}


def _real_scalar(value: Any, name: str, source: str | None) -> float:
    """``value`` (a real number or a 0-d array of one) as a float; :class:`LogFormatError`
    for text, booleans, complex numbers and anything else (``dt="0.1"`` must not load)."""
    array = np.asarray(value)
    if (
        isinstance(value, (bool, np.bool_))
        or array.shape != ()
        or array.dtype.kind not in _REAL_KINDS
    ):
        shown = repr(value)[:40]
        raise LogFormatError(
            f"{where(source, name)}must be a real number (float or integer), got "
            f"{type(value).__name__} {shown}"
        )
    return float(array)


def _one_line(text: str, limit: int) -> str:
    """``text`` on one line (runs of whitespace as one space), cut to ``limit`` characters."""
    flat = " ".join(text.split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def _starts_with(path: Path, magic: bytes) -> bool:
    """Whether the file begins with ``magic`` (False when it cannot be read)."""
    try:
        with path.open("rb") as handle:
            return handle.read(len(magic)) == magic
    except OSError:
        return False
