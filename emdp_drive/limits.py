"""Size and value limits of a driving log: what the readers and :meth:`DrivingLog.validate`
accept.

One :class:`Limits` instance holds both kinds:

* **size limits**, checked by every reader *before* it allocates the ``[T, N]`` grid (a few
  kilobytes of file must not claim hundreds of gigabytes of memory);
* **value limits**, checked on every value by the readers and by :meth:`DrivingLog.validate`,
  so a log built in memory obeys the same rules as one read from a file.

The defaults (:data:`DEFAULT_LIMITS`) hold any real recording we know of; a reader or
``validate`` that refuses a file names the field, the value and the limit. To read a larger
log, pass your own limits, e.g. ``load_log(path, limits=Limits(max_cells=10**9))`` or
``read_table(path, limits=replace(DEFAULT_LIMITS, max_steps=10**8))``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields

from .errors import ConfigError, LogFormatError, where

__all__ = [
    "DEFAULT_LIMITS",
    "UNKNOWN_MEMORY",
    "Limits",
    "available_memory",
    "check_limits",
    "largest_fitting",
    "machine_memory",
    "memory_budget",
    "require_memory",
]

_GiB = 1 << 30


def _cgroup_memory() -> int | None:
    """The memory limit of this process's container (cgroup v2 or v1) [B], None when none."""
    for name in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(name, encoding="ascii") as handle:
                text = handle.read().strip()
        except (OSError, ValueError):
            continue
        if text.isdigit() and 0 < int(text) < 1 << 62:  # "max" or a huge v1 value: no limit
            return int(text)
    return None


def machine_memory() -> int | None:
    """Memory this process may use [B]: the physical memory, or the container's limit when that
    is lower; None where neither can be read."""
    try:
        physical = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        physical = None
    limit = _cgroup_memory()
    known = [size for size in (physical, limit) if size is not None and size > 0]
    return min(known) if known else None


UNKNOWN_MEMORY = 1 << 40
"""Memory [B] :func:`require_memory` assumes where :func:`machine_memory` cannot read it (1 TiB,
so only absurd requests are refused)."""


def available_memory() -> int:
    """The memory [B] :func:`require_memory` compares against: :func:`machine_memory`, or
    :data:`UNKNOWN_MEMORY` where it cannot be read."""
    return machine_memory() or UNKNOWN_MEMORY


def largest_fitting(bytes_of: Callable[[float], float], upper: float) -> float:
    """The largest ``x`` in ``[0, upper]`` whose estimate ``bytes_of(x)`` [B] fits in
    :func:`available_memory`, by bisection (``bytes_of`` must not decrease with ``x``), rounded
    down to 3 significant digits; for a message's fix, e.g. the longest recording that fits."""
    memory = available_memory()
    low, high = 0.0, float(upper)
    if bytes_of(high) <= memory:
        return high
    for _ in range(64):
        middle = 0.5 * (low + high)
        if bytes_of(middle) <= memory:
            low = middle
        else:
            high = middle
        if high - low <= 1e-4 * high:
            break
    if low <= 0:
        return 0.0
    unit = 10.0 ** (math.floor(math.log10(low)) - 2)
    return math.floor(low / unit) * unit


def require_memory(
    need: int, what: str, fix: str, *, parts: Mapping[str, int] | None = None
) -> None:
    """Refuse, before it is allocated, a request estimated at ``need`` bytes [B] that is larger
    than this process may use (:func:`machine_memory`, :data:`UNKNOWN_MEMORY` where unknown):
    a :class:`ConfigError` ``"<what> needs about X GiB (N bytes[: part X GiB, ...]), more than
    this machine's Y GiB of memory; <fix>"``. ``what`` names the entry point and the sizes
    that make the estimate, ``parts`` the estimate's parts [B] (those over 1 % are named),
    ``fix`` says what to change."""
    memory = available_memory()
    if need <= memory:
        return
    named = [
        f"{name.replace('_', ' ')} {_gib(size)}"
        for name, size in (parts or {}).items()
        if size > need / 100
    ]
    detail = f": {', '.join(named)}" if named else ""
    raise ConfigError(
        f"{what} needs about {_gib(need)} ({int(need)} bytes{detail}), more than this "
        f"machine's {_gib(memory)} of memory; {fix}"
    )


def _gib(size: float) -> str:
    """``size`` [B] in GiB for a message: ``"1,167 GiB"``, ``"23.5 GiB"``, ``"0.00128 GiB"``."""
    gib = size / _GiB
    return f"{gib:,.0f} GiB" if gib >= 100 else f"{gib:.3g} GiB"


def memory_budget(memory: int | None = None) -> int:
    """Default of :attr:`Limits.max_decompressed_bytes` [B]: a quarter of ``memory`` (default
    :func:`machine_memory`), at least 256 MiB and at most 4 GiB (4 GiB where the memory is
    unknown). Inflated bytes are held a second time while a reader converts them, so a quarter
    keeps one input well inside the machine."""
    memory = machine_memory() if memory is None else memory
    if memory is None:
        return 4 * _GiB
    return int(min(4 * _GiB, max(256 << 20, memory // 4)))


@dataclass(frozen=True, slots=True)
class Limits:
    """What a log may hold. Every field is a positive number.

    Attributes:
        max_steps: steps T of one log (10 million: 11.5 days at 10 Hz).
        max_vehicles: vehicle columns N of one log.
        max_cells: grid cells T x N of one log. A cell costs about 33 bytes in a
            :class:`DrivingLog` and up to about 140 bytes while a reader builds it (SUMO FCD,
            measured), so the default (100 million) peaks near 14 GB.
        max_cells_per_record: how sparse a grid may be: a file with R records (table rows, FCD
            vehicle entries) may span at most ``max(dense_cells, R * max_cells_per_record)``
            cells, so a few rows with absurd times cannot make a huge, empty grid.
        dense_cells: grid size [cells] below which sparseness is never questioned.
        max_id_length: characters of one vehicle id.
        max_abs_time: |t|, |t0| [s] (31 years).
        min_dt, max_dt: the step [s].
        max_abs_position: |x|, |y| [m] (map-projected coordinates stay below 1e7 m).
        max_abs_heading: |heading| [rad] as a file gives it, before wrapping (a stored log's
            headings are wrapped to [-pi, pi]).
        max_abs_speed: |speed| [m/s].
        max_size: box length and width [m].
        max_decompressed_bytes: bytes a reader may inflate or decode from one input (a ``.gz``
            file, the needed members of an ``.npz`` together, the columns of a Parquet file)
            [B]; counted while streaming and checked against declared sizes (zip directory,
            Parquet row-group metadata) first. Default :func:`memory_budget`: a quarter of the
            machine's memory (or the container's limit), between 256 MiB and 4 GiB (4 GiB holds
            a log at ``max_cells``).
        max_compression_ratio: inflated bytes per byte of the file on disk, beyond
            ``ratio_free_bytes``: a file of S bytes may inflate to at most
            ``max(ratio_free_bytes, max_compression_ratio * S)`` (and ``max_decompressed_bytes``).
            Real logs stay below ~150 (a sparse ``.npz`` whose vehicles are present 0.5 % of
            its steps); deflated zeros reach ~1000.
        ratio_free_bytes: inflated bytes [B] any input may reach whatever its compression
            ratio (256 MiB), so small, repetitive files always load.
        max_line_length: characters (bytes, for binary reads) of one line of a text input
            (CSV rows, header lines), so one endless line cannot fill memory.
        max_json_depth: nesting of arrays and objects in a JSON document (sidecars, Parquet
            metadata, scenario JSON); deeper documents are refused before they reach the
            recursive decoder.
        max_json_number_length: digits of one number in a JSON document.
        max_xml_depth: nesting of elements in an XML document (SUMO FCD, networks and
            configurations, CommonRoad), counted while streaming: expat holds every open
            element, so a few MB of ``<a><a><a>...`` would take gigabytes.
    """

    max_steps: int = 10_000_000
    max_vehicles: int = 1_000_000
    max_cells: int = 100_000_000
    max_cells_per_record: int = 10_000
    dense_cells: int = 1_000_000
    max_id_length: int = 1_000
    max_abs_time: float = 1e9
    min_dt: float = 1e-6
    max_dt: float = 3600.0
    max_abs_position: float = 1e8
    max_abs_heading: float = 1e6
    max_abs_speed: float = 1e3
    max_size: float = 1e4
    max_decompressed_bytes: int = memory_budget()
    max_compression_ratio: float = 200.0
    ratio_free_bytes: int = 256 << 20
    max_line_length: int = 1_000_000
    max_json_depth: int = 64
    max_json_number_length: int = 1_000
    max_xml_depth: int = 64

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"Limits: field {item.name!r} must be a number, got {value!r}")
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"Limits: field {item.name!r} must be > 0, got {value!r}")
        if self.min_dt > self.max_dt:
            raise ConfigError("Limits: 'min_dt' must not exceed 'max_dt'")

    def inflate_budget(self, file_bytes: int) -> int:
        """Bytes [B] an input of ``file_bytes`` bytes on disk may inflate or decode to:
        ``min(max_decompressed_bytes, max(ratio_free_bytes, max_compression_ratio *
        file_bytes))``."""
        by_ratio = max(self.ratio_free_bytes, math.ceil(self.max_compression_ratio * file_bytes))
        return int(min(self.max_decompressed_bytes, by_ratio))

    def value_limit(self, field_name: str) -> float:
        """The largest magnitude of a log field (``x``, ``heading``, ``t``...) a file may hold."""
        return {
            "t": self.max_abs_time,
            "t0": self.max_abs_time,
            "time": self.max_abs_time,
            "x": self.max_abs_position,
            "y": self.max_abs_position,
            "heading": self.max_abs_heading,
            "angle": self.max_abs_heading,
            "speed": self.max_abs_speed,
            "length": self.max_size,
            "width": self.max_size,
        }[field_name]

    def check_grid(
        self,
        source: str | None,
        num_steps: int,
        num_vehicles: int,
        records: int | None = None,
        *,
        field: str | None = None,
    ) -> None:
        """Raise :class:`LogFormatError` when a ``[num_steps, num_vehicles]`` grid (built from
        ``records`` records, when known) is beyond these limits; call it before allocating.
        ``field`` names the field in the message (default: ``t``, ``id`` or ``t/id``)."""
        fix = "; if the log is real, raise the limit (limits=Limits(...), see emdp_drive.limits)"
        if num_steps > self.max_steps:
            raise LogFormatError(
                f"{where(source, field or 't')}the times span {num_steps} steps, beyond "
                f"Limits.max_steps={self.max_steps}: the time column, the step or a header's "
                f"num_steps is wrong{fix}"
            )
        if num_vehicles > self.max_vehicles:
            raise LogFormatError(
                f"{where(source, field or 'id')}{num_vehicles} vehicles, beyond "
                f"Limits.max_vehicles={self.max_vehicles}{fix}"
            )
        cells = num_steps * num_vehicles
        if cells > self.max_cells:
            raise LogFormatError(
                f"{where(source, field or 't/id')}{num_steps} steps x {num_vehicles} vehicles = {cells} "
                f"cells, beyond Limits.max_cells={self.max_cells}; split the log{fix}"
            )
        if (
            records is not None
            and cells > self.dense_cells
            and cells > records * self.max_cells_per_record
        ):
            raise LogFormatError(
                f"{where(source, field or 't')}{records} records spread over {num_steps} steps x "
                f"{num_vehicles} vehicles ({cells} cells, more than "
                f"Limits.max_cells_per_record={self.max_cells_per_record} per record): the times "
                f"(or a header's num_steps) are absurd{fix}"
            )


DEFAULT_LIMITS = Limits()
"""The limits every reader and :meth:`DrivingLog.validate` use unless given others."""


def check_limits(limits: object, who: str) -> Limits:
    """``limits`` when it is a :class:`Limits`; :class:`ConfigError` naming ``who`` (the entry
    point) otherwise, before anything is read."""
    if not isinstance(limits, Limits):
        raise ConfigError(
            f"{who}: 'limits' must be an emdp_drive.limits.Limits, got {type(limits).__name__}; "
            "e.g. limits=Limits(max_cells=10**9)"
        )
    return limits
