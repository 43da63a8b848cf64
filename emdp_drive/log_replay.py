"""`DrivingLog`: every road user of a recording as a struct of ``[T, N]`` arrays, and its replay.

A log is the unit users bring (from SUMO, highway-env or a dataset). Any of its vehicles can be
the ego of a demonstration: :func:`to_demonstrations` makes that vehicle responsive and replays
all the others as they were logged.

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

from ._atomic import atomic_write
from ._stream import check_members, file_kind, file_size, parse_json
from .core import Demonstrations
from .egos import EgoSpec, check_ego_spec, check_keys_match, ego_columns
from .errors import ConfigError, LogFormatError, where
from .fields import (
    REPLAY_CHANNELS,
    REPLAY_COS,
    REPLAY_FIELDS,
    REPLAY_HEADING,
    REPLAY_LENGTH,
    REPLAY_SIN,
    REPLAY_WIDTH,
    REPLAY_X,
    RESPONSIVE_FIELDS,
)
from .limits import DEFAULT_LIMITS, Limits, check_limits
from .road import RoadGeometry

__all__ = [
    "AGENT_TYPES",
    "FORMAT_VERSION",
    "REPLAY_FIELDS",
    "RESPONSIVE_FIELDS",
    "DrivingLog",
    "load_log",
    "packed_replay",
    "to_demonstrations",
]

FORMAT_VERSION = 1
"""Version of the ``.npz`` layout written by :meth:`DrivingLog.save`."""

_CHANNELS = len(REPLAY_CHANNELS)
"""Channels of the packed replay block (8)."""

AGENT_TYPES = ("vehicle", "pedestrian", "cyclist", "other")
"""Kinds of road user a log column may be (:attr:`DrivingLog.agent_type`)."""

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
        """Read a log written by :meth:`save`; :class:`LogFormatError` names the file and field."""
        return load_log(path, limits=limits)

    # -- demonstrations ------------------------------------------------------------------------

    def to_demonstrations(
        self,
        ego: int | str | Sequence[int | str] | None = None,
        *,
        window: int | None = None,
        stride: int | None = None,
        min_length: int = 2,
    ) -> Demonstrations:
        """Demonstrations with ``ego`` responsive and every other vehicle replayed; see
        :func:`to_demonstrations`."""
        return to_demonstrations(
            [self], ego=ego, window=window, stride=stride, min_length=min_length
        )


def atomic_savez(path: Path, arrays: Mapping[str, Any]) -> Path:
    """``np.savez_compressed`` written atomically (:func:`emdp_drive._atomic.atomic_write`):
    a temp file beside ``path`` renamed over it; the mode follows the umask."""

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as handle:
            np.savez_compressed(handle, **arrays)

    return atomic_write(path, write)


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
"""Members :func:`load_log` reads; any other member of an ``.npz`` is never decompressed."""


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


def load_log(path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS) -> DrivingLog:
    """Read a ``.npz`` written by :meth:`DrivingLog.save`, or any file a reader of
    :mod:`emdp_drive.sources` understands (format detected by content, see
    :func:`emdp_drive.sources.detect.read_any`).

    Every member's header is checked against ``limits`` before its data is read, and any damage
    (bad CRC, truncated or foreign file, wrong shapes, dtypes or values) raises
    :class:`LogFormatError` naming the file and the field.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ConfigError(f"load_log: expected a path, got {type(path).__name__}")
    check_limits(limits, "load_log")
    path = Path(path)
    name = str(path)
    try:
        kind = file_kind(path)  # before any open: a named pipe without a writer would block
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
    if path.suffix.lower() != ".npz" and not _starts_with(path, b"PK"):
        from .sources.detect import read_any  # lazy: the sources import this module

        return read_any(path, limits=limits)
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


def _as_log(item: DrivingLog | str | os.PathLike[str]) -> DrivingLog:
    if isinstance(item, DrivingLog):
        return item
    if isinstance(item, (str, os.PathLike)):
        return load_log(item)
    raise ConfigError(f"expected a DrivingLog or a path, got {type(item).__name__}")


def packed_replay(demos: Demonstrations) -> np.ndarray | None:
    """The packed ``[S, T, N, 8]`` float64 block behind the replay of demonstrations made by
    :func:`to_demonstrations` (channels :data:`~emdp_drive.fields.REPLAY_CHANNELS`: those of
    :data:`REPLAY_FIELDS` without ``valid``, then cos and sin of the heading;
    ``demos.unresponsive`` holds views of it), or None for demonstrations packed otherwise. The
    compiled step reads the block in place."""
    block = demos.unresponsive.get("x")
    if not isinstance(block, np.ndarray) or block.ndim != 3:
        return None
    base = block.base
    if not isinstance(base, np.ndarray) or base.dtype != np.float64:
        return None
    if base.ndim == 4:
        return base if base.shape[-1] == _CHANNELS and base.flags.c_contiguous else None
    # to_demonstrations' cache-line-aligned block: a [S, T, N, 8] view into a flat buffer
    shape = (*block.shape, _CHANNELS)
    start = block.ctypes.data - base.ctypes.data - REPLAY_X * 8  # where the block begins
    count = math.prod(shape)
    if base.ndim != 1 or not base.flags.c_contiguous or start < 0 or start % 8:
        return None
    if start // 8 + count > base.size:
        return None
    packed = base[start // 8 : start // 8 + count].reshape(shape)
    return packed if packed[..., REPLAY_X].strides == block.strides else None


def _aligned_zeros(shape: tuple[int, ...], align: int = 64) -> np.ndarray:
    """float64 zeros of ``shape`` whose first element sits on an ``align``-byte boundary (a
    view into a slightly larger flat buffer), so that each 64-byte replay record is one cache
    line rather than two (NumPy aligns its buffers to 16 bytes)."""
    count = math.prod(shape)
    raw = np.zeros(count + align // 8, np.float64)
    skip = (-raw.ctypes.data % align) // 8
    return raw[skip : skip + count].reshape(shape)


def to_demonstrations(
    logs: Sequence[DrivingLog | str | os.PathLike[str]] | DrivingLog | str | os.PathLike[str],
    ego: EgoSpec = None,
    *,
    window: int | None = None,
    stride: int | None = None,
    min_length: int = 2,
) -> Demonstrations:
    """Driving demonstrations from one or more logs.

    Each ego's maximal presence interval becomes one episode (split into windows of ``window``
    steps every ``stride`` steps when given; a shorter tail window is kept if it has at least
    ``min_length`` steps). ``ego`` is chosen per log (:func:`emdp_drive.egos.ego_columns`): None
    (each log's default ego, else column 0), ``"interest"`` (the dataset's own agents of
    interest), ``"moving"``, ``"all"`` (every road user present for at least ``min_length``
    steps), a vehicle id or column or a list of them (the same in every log), ``{log: ids}``, a
    list with one entry per log, or a predicate ``log -> ids | [N] bool``.

    Layout: responsive ``[E, T, 4]`` float64 = (x [m], y [m], heading [rad], speed [m/s]) of the
    ego; unresponsive = the logs' ``[T, N]`` arrays (:data:`REPLAY_FIELDS`), padded to a common
    ``[S, T_max, N_max]`` and shared by every episode of a log, with the ego's own column hidden
    by ``self_index``; the float fields are float64 views of one ``[S, T_max, N_max, 8]`` block; ``episode_info``: ``ego_length`` [E] [m], ``ego_width`` [E] [m],
    ``log_index`` [E], ``ego_column`` [E], ``start_step`` [E] (the log step of episode step 0).
    """
    items = [logs] if isinstance(logs, (DrivingLog, str, os.PathLike)) else list(logs)
    loaded: list[DrivingLog] = [_as_log(item) for item in items]
    if not loaded:
        raise ConfigError(
            "to_demonstrations: 'logs' is empty; pass at least one DrivingLog or path"
        )
    for name, value in (("window", window), ("stride", stride), ("min_length", min_length)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, (int, np.integer))
        ):
            raise ConfigError(
                f"to_demonstrations: {name!r} must be an integer number of steps, got "
                f"{type(value).__name__} {value!r}"
            )
    if min_length < 2:
        raise ConfigError(f"to_demonstrations: 'min_length' must be >= 2, got {min_length}")
    if window is not None and window < 2:
        raise ConfigError(f"to_demonstrations: 'window' must be >= 2 steps, got {window}")
    stride = window if stride is None else stride
    if stride is not None and stride < 1:
        raise ConfigError(f"to_demonstrations: 'stride' must be >= 1, got {stride}")
    dts = {round(log.dt, 9) for log in loaded}
    if len(dts) > 1:
        raise ConfigError(
            f"to_demonstrations: logs have different dt {sorted(dts)}; resample them to one dt "
            "with DrivingLog.resample"
        )

    episodes: list[tuple[int, int, int, int]] = []  # (log, column, start, stop)
    check_ego_spec(ego)
    check_keys_match(loaded, ego)
    for log_index, log in enumerate(loaded):
        columns = ego_columns(log, ego, index=log_index, count=len(loaded))
        for column in columns:
            for start, stop in log.presence_intervals(column):
                if window is None:
                    pieces = [(start, stop)]
                else:
                    assert stride is not None
                    pieces = [(a, min(a + window, stop)) for a in range(start, stop - 1, stride)]
                episodes.extend((log_index, column, a, b) for a, b in pieces if b - a >= min_length)
    if not episodes:
        raise ConfigError(
            f"to_demonstrations: no ego with at least {min_length} consecutive valid steps "
            f"(ego={ego!r}); a one-step log or a vehicle seen once cannot make an episode"
        )

    num_steps = max(log.num_steps for log in loaded)
    num_vehicles = max(log.num_vehicles for log in loaded)
    # one packed float64 [S, T, N, 8] block (x, y, heading, speed, length, width, then cos and
    # sin of the heading for the compiled step) whose first six fields are exposed as views,
    # aligned so the compiled step reads a vehicle from one cache line
    packed = _aligned_zeros((len(loaded), num_steps, num_vehicles, _CHANNELS))
    packed[..., REPLAY_LENGTH] = 1.0  # finite box sizes for padding vehicles
    packed[..., REPLAY_WIDTH] = 1.0
    valid = np.zeros((len(loaded), num_steps, num_vehicles), bool)
    floats = [name for name in REPLAY_FIELDS if name != "valid"]
    for index, log in enumerate(loaded):
        for name in floats:
            channel = REPLAY_CHANNELS.index(name)
            packed[index, : log.num_steps, : log.num_vehicles, channel] = getattr(log, name)
        valid[index, : log.num_steps, : log.num_vehicles] = log.valid
    packed[..., REPLAY_COS] = np.cos(packed[..., REPLAY_HEADING])
    packed[..., REPLAY_SIN] = np.sin(packed[..., REPLAY_HEADING])
    unresponsive = {name: packed[..., REPLAY_CHANNELS.index(name)] for name in floats}
    unresponsive["valid"] = valid

    max_len = max(b - a for _, _, a, b in episodes)
    responsive = np.zeros((len(episodes), max_len, len(RESPONSIVE_FIELDS)), np.float64)
    lengths = np.zeros(len(episodes), np.int64)
    info: dict[str, np.ndarray] = {
        key: np.zeros(len(episodes), dtype)
        for key, dtype in (
            ("ego_length", np.float32),
            ("ego_width", np.float32),
            ("log_index", np.int64),
            ("ego_column", np.int64),
            ("start_step", np.int64),
        )
    }
    for e, (log_index, column, start, stop) in enumerate(episodes):
        log = loaded[log_index]
        span = slice(start, stop)
        n = stop - start
        for k, name in enumerate(RESPONSIVE_FIELDS):
            responsive[e, :n, k] = getattr(log, name)[span, column]
            responsive[e, n:, k] = responsive[e, n - 1, k]  # finite padding, never read
        lengths[e] = n
        info["ego_length"][e] = float(np.median(log.length[span, column]))
        info["ego_width"][e] = float(np.median(log.width[span, column]))
        info["log_index"][e] = log_index
        info["ego_column"][e] = column
        info["start_step"][e] = start
    return Demonstrations(
        responsive=responsive,
        lengths=lengths,
        unresponsive=unresponsive,
        source=info["log_index"],
        offset=info["start_step"],
        episode_info=info,
        self_index=info["ego_column"],
    )
