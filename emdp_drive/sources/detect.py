"""Loading by path: the format of a log file told from its content (the suffix only breaks ties),
and the reader that goes with it.

==============  ======================================================================
format          recognised by (the reader in parentheses)
==============  ======================================================================
``npz``         zip magic ``PK`` (``DrivingLog.load``)
``parquet``     magic ``PAR1`` and the tabular columns (``tabular.read_table``)
``argoverse2``  magic ``PAR1`` and ``track_id, timestep, position_x`` (``read_argoverse``)
``waymo-json``  a JSON object with ``objects`` or ``roads`` (``read_waymo_json``)
``waymo-       a TFRecord whose first length checksum matches (``read_waymo_tfrecord``: the
tfrecord``      official ``Scenario`` protobufs, every scenario of the shard)
``sumo-fcd``    XML root ``<fcd-export>`` (``sumo.read_fcd``)
``commonroad``  XML root ``<commonRoad>`` (``read_commonroad``)
``interaction`` CSV header with ``track_id, frame_id, timestamp_ms, x, y``
                (``read_interaction_cases``)
``levelx``      CSV header with ``frame``, ``id``/``trackId``, ``xVelocity`` (``read_levelx``)
``ngsim``       CSV header with ``Vehicle_ID, Frame_ID, Local_X, Local_Y``, or 18
                whitespace-separated numbers: the original ``.txt`` (``read_ngsim``)
``csv``         CSV header with ``t, id, x, y, heading, speed, length, width``
                (``tabular.read_table``)
==============  ======================================================================

Gzipped files are sniffed after decompression. Companion files (an Argoverse 2
``log_map_archive_*.json``, a levelX ``*_tracksMeta.csv`` / ``*_recordingMeta.csv``, an
INTERACTION ``pedestrian_tracks_*.csv`` beside its ``vehicle_tracks_*.csv``) are read with the
file they belong to; handed in alone they get a :class:`LogFormatError` that names the file to
pass instead.

Formats of your own: :func:`~emdp_drive.registry.register_format` (also importable from here)
or an entry point of group ``emdp_drive.formats`` (:mod:`emdp_drive.registry`); they are tried
before the built-in ones.

API: :func:`load_log` (a log file of any format: a ``.npz`` or what :func:`read_any` reads),
:func:`as_log` (a log, or the file that holds it), :func:`detect_format` (the name),
:func:`read_any` (exactly one log: what ``EgoReplayEnv(path)`` uses), :func:`read_logs` (every
scenario of a file or a folder, as a list) and :func:`scenario_files` (the files of a folder that
start a scenario).
"""

from __future__ import annotations

import importlib
import inspect
import os
import re
import warnings
from collections.abc import Callable, Iterator
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from .. import registry
from .._progress import progress_iter
from ..driving_log import DrivingLog, checked_log_path, is_npz
from ..errors import ConfigError, LogFormatError
from ..limits import DEFAULT_LIMITS, Limits, check_limits
from ..registry import LogFormat, register_format
from ._stream import check_input_file, exists, is_folder, open_maybe_gzip

if TYPE_CHECKING:
    from .cleaning import CleaningConfig

__all__ = [
    "CLEANED_FORMATS",
    "FORMATS",
    "Converted",
    "as_log",
    "convert_folder",
    "detect_format",
    "load_log",
    "read_any",
    "read_logs",
    "register_format",
    "scenario_files",
]

FORMATS = (
    "npz",
    "parquet",
    "argoverse2",
    "waymo-json",
    "waymo-tfrecord",
    "sumo-fcd",
    "commonroad",
    "interaction",
    "levelx",
    "ngsim",
    "csv",
)
"""Formats :func:`detect_format` names."""


def _read_builtin(kind: str, path: Path, **options: Any) -> Any:
    return _builtin_reader(kind)(path, **options)


def _is_builtin(kind: str, path: Path, head: bytes) -> bool:
    """A built-in format's sniff: :func:`detect_format`'s own rules."""
    try:
        return detect_format(path) == kind
    except LogFormatError:
        return False


for _kind in FORMATS:  # the built-in formats in the one registry (emdp_drive.registry)
    registry.FORMATS.register(
        _kind, LogFormat(partial(_read_builtin, _kind), partial(_is_builtin, _kind)), builtin=True
    )
del _kind


_SNIFF_BYTES = 1 << 16
_COMPANION = re.compile(
    r"(^log_map_archive_.*\.json$)|(_tracksMeta\.csv$)|(_recordingMeta\.csv$)|"
    r"(\.osm$)|(^pedestrian_tracks_.*\.csv$)",
    re.IGNORECASE,
)
UNKNOWN_FORMAT = "unknown log format"
"""The start of the message of a file whose format no reader knows."""
_UNKNOWN = (
    f"{UNKNOWN_FORMAT}; use .npz, SUMO FCD .xml, CommonRoad .xml, Waymo Open Motion .json, "
    "Argoverse 2 scenario .parquet, INTERACTION / highD / levelX / NGSIM .csv, or our "
    ".csv(.gz) / .parquet columns (see docs/sources.md)"
)


def _head(path: Path) -> bytes:
    with open_maybe_gzip(path) as handle:
        try:
            return handle.read(_SNIFF_BYTES)
        except (EOFError, OSError) as exc:
            raise LogFormatError(f"{path}: unreadable or truncated ({exc}); re-write it") from None


def _csv_header(head: bytes) -> list[str]:
    """The column names of the first non-comment line (lower case, stripped)."""
    text = head.decode("utf-8", "replace").lstrip("\ufeff")
    for line in text.splitlines():
        if line.strip() and not line.startswith("#"):
            return [name.strip().strip('"').lower() for name in line.split(",")]
    return []


def _parquet_columns(path: Path) -> list[str]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ConfigError("reading Parquet needs pyarrow: `pip install emdp_drive[data]`") from None
    try:
        return list(pq.read_schema(path).names)
    except (pa.ArrowException, OSError, ValueError, UnicodeDecodeError) as exc:
        raise LogFormatError(f"{path}: not a readable Parquet file ({exc})") from None


def detect_format(path: str | os.PathLike[str]) -> str:
    """The name (one of :data:`FORMATS`) of the format of the log file ``path``.

    :class:`LogFormatError` when the file is missing, a companion file (named in the message
    with the file to pass instead) or of no supported format.
    """
    path = Path(path)
    if is_folder(path):
        raise LogFormatError(f"{path}: is a folder, not a file; pass a file or use read_logs")
    check_input_file(path, "a log file")  # missing, a pipe, a device: named, never opened
    head = _head(path)
    name = path.name
    for kind in registry.FORMATS.names(builtin=False):  # yours first, in registration order
        try:
            sniff = registry.FORMATS.get(kind).sniff
        except ConfigError as exc:  # a broken extension must not stop every other format
            warnings.warn(str(exc), UserWarning, stacklevel=2)
            continue
        if sniff(path, head):
            return kind
    if head.startswith(b"PK"):
        return "npz"
    from .waymo_tfrecord import looks_like_tfrecord

    if looks_like_tfrecord(head):
        return "waymo-tfrecord"
    if head.startswith(b"PAR1"):
        columns = set(_parquet_columns(path))
        if {"track_id", "timestep", "position_x", "position_y"} <= columns:
            return "argoverse2"
        return "parquet"
    stripped = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if stripped.startswith(b"{"):
        if b'"lane_segments"' in head or b'"drivable_areas"' in head:
            raise LogFormatError(
                f"{path}: this is an Argoverse 2 map (log_map_archive); pass the scenario's "
                ".parquet, which reads the map beside it"
            )
        if b'"objects"' in head or b'"roads"' in head:
            return "waymo-json"
        return _unknown(path)
    if stripped.startswith(b"<"):
        match = re.search(rb"<([A-Za-z_][\w.\-]*)[\s/>]", _skip_prolog(stripped))
        root = match.group(1).decode() if match else ""
        if root == "fcd-export":
            return "sumo-fcd"
        if root == "commonRoad":
            return "commonroad"
        if root == "osm":
            raise LogFormatError(
                f"{path}: this is a lanelet2 / OSM map; pass the tracks (.csv) it belongs to, "
                "with map= (read_interaction / read_levelx), or read it with "
                "sources.lanelet2.read_lanelet2"
            )
        return _unknown(path)
    columns = set(_csv_header(head))
    if {"track_id", "frame_id", "timestamp_ms", "x", "y"} <= columns:
        if name.lower().startswith("pedestrian_tracks_"):
            sibling = path.with_name("vehicle_tracks_" + name[len("pedestrian_tracks_") :])
            if exists(sibling):
                raise LogFormatError(
                    f"{path}: an INTERACTION pedestrian file; pass {sibling.name}, which reads "
                    "it too"
                )
        return "interaction"
    if {"vehicle_id", "frame_id", "local_x", "local_y"} <= columns:
        return "ngsim"
    if "frame" in columns and ("id" in columns or "trackid" in columns) and "xvelocity" in columns:
        return "levelx"
    if _COMPANION.search(name) and ("numframes" in columns or "framerate" in columns):
        tracks = re.sub(r"_(tracksMeta|recordingMeta)\.csv$", "_tracks.csv", name)
        raise LogFormatError(
            f"{path}: a levelX meta file; pass {tracks}, which reads its meta files too"
        )
    if {"t", "id", "x", "y", "heading", "speed", "length", "width"} <= columns:
        return "csv"
    from .ngsim import is_ngsim_text

    if is_ngsim_text(path):
        return "ngsim"
    return _unknown(path)


def _skip_prolog(text: bytes) -> bytes:
    """XML text after its declaration, comments and doctype."""
    text = re.sub(rb"<\?.*?\?>", b"", text, flags=re.S)
    text = re.sub(rb"<!--.*?-->", b"", text, flags=re.S)
    return re.sub(rb"<!DOCTYPE[^>]*>", b"", text, flags=re.S)


_BY_SUFFIX = {
    ".npz": "npz",
    ".csv": "csv",
    ".parquet": "parquet",
    ".pq": "parquet",
    ".json": "waymo-json",
    ".xml": "sumo-fcd",
}
"""The suffix's format, the hint used when the content matches no format (so the reader that
the file claims to be names what is wrong with it)."""


def _unknown(path: Path) -> str:
    suffixes = [s.lower() for s in path.suffixes if s.lower() != ".gz"]
    if suffixes and suffixes[-1] in _BY_SUFFIX:
        return _BY_SUFFIX[suffixes[-1]]
    raise LogFormatError(f"{path}: {_UNKNOWN}")


def _reader(kind: str) -> Callable[..., Any]:
    """The reader of a registered format (built in, registered or installed)."""
    if kind in FORMATS:  # directly, so the readers' warnings point where they always did
        return _builtin_reader(kind)
    if kind not in registry.FORMATS:
        known = registry.FORMATS.names()
        raise ConfigError(f"unknown format {kind!r}; use one of {', '.join(known)}")
    return registry.FORMATS.get(kind).read  # type: ignore[no-any-return]


_READERS = {
    "csv": ("tabular", "read_table"),
    "parquet": ("tabular", "read_table"),
    "sumo-fcd": ("sumo", "read_fcd"),
    "waymo-json": ("waymo", "read_waymo_json"),
    "waymo-tfrecord": ("waymo_tfrecord", "read_waymo_tfrecord"),
    "argoverse2": ("argoverse", "read_argoverse"),
    "interaction": ("interaction", "read_interaction_cases"),
    "levelx": ("levelx", "read_levelx"),
    "ngsim": ("ngsim", "read_ngsim"),
    "commonroad": ("commonroad", "read_commonroad"),
}
"""(module of :mod:`emdp_drive.sources`, function) of the reader of each built-in format but
``npz``; none of these modules imports this one."""


def _builtin_reader(kind: str) -> Callable[..., Any]:
    """The reader of a built-in format (its module imported when first asked for: each pulls its
    own dependencies)."""
    if kind == "npz":
        return DrivingLog.load
    if kind not in _READERS:
        raise ConfigError(f"unknown format {kind!r}; use one of {', '.join(FORMATS)}")
    module, name = _READERS[kind]
    return getattr(importlib.import_module(f"{__package__}.{module}"), name)


def _read(kind: str, path: Path, limits: Limits, options: dict[str, Any]) -> Any:
    """The reader of ``kind`` called on ``path`` with ``limits``. A format of your own whose
    reader has no ``limits`` parameter (nor ``**kwargs``) is called without, and refused when
    ``limits`` are not the defaults (they could not be honoured)."""
    reader = _reader(kind)
    if kind not in FORMATS and not _takes_limits(reader):
        if limits != DEFAULT_LIMITS:
            raise ConfigError(
                f"{path}: the reader of format {kind!r} takes no 'limits', so limits other than "
                "the defaults cannot be honoured; give its read() a limits= parameter"
            )
        return reader(path, **options)
    return reader(path, limits=limits, **options)


def _takes_limits(reader: Callable[..., Any]) -> bool:
    try:
        parameters = inspect.signature(reader).parameters.values()
    except (TypeError, ValueError):  # no signature to look at: call it without
        return False
    return any(p.name == "limits" or p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters)


def read_logs(
    path: str | os.PathLike[str],
    *,
    format: str | None = None,
    limits: Limits = DEFAULT_LIMITS,
    **options: Any,
) -> list[DrivingLog]:
    """Every scenario in ``path`` as logs: a file gives its scenarios (one for most formats;
    INTERACTION prediction files give one per ``case_id``), a folder the scenarios of every
    file :func:`scenario_files` lists, in name order. ``options`` go to the reader, except:

    ``clean``: logs of the real-data formats (:data:`CLEANED_FORMATS`) go through
    :func:`~emdp_drive.sources.cleaning.clean_log` (speed and heading repairs, static agents
    frozen, broken agents and overlaps flagged, the report in ``metadata["cleaning"]``; see
    ``docs/sources.md``, "Cleaning real logs"). ``True`` (the default) uses the default
    :class:`~emdp_drive.sources.cleaning.CleaningConfig`, a ``CleaningConfig`` its thresholds,
    ``False`` reads the log as the file has it. Simulated formats (``npz``, ``parquet``,
    ``csv``, ``sumo-fcd``) are never cleaned.

    ``limits`` (:class:`~emdp_drive.limits.Limits`) goes to the reader of every file: sizes,
    values and what may be inflated or decoded from it."""
    check_limits(limits, "read_logs")
    path = Path(path)
    if is_folder(path):
        logs: list[DrivingLog] = []
        for item in scenario_files(path):
            logs.extend(read_logs(item, format=format, limits=limits, **options))
        return logs
    clean = _cleaning_config(options.pop("clean", True), path)
    kind = detect_format(path) if format is None else format
    result = _read(kind, path, limits, options)
    logs = list(result) if isinstance(result, list) else [result]
    if clean is not None and kind in CLEANED_FORMATS:
        from .cleaning import clean_log

        logs = [clean_log(log, clean) for log in logs]
    return logs


CLEANED_FORMATS = (
    "argoverse2",
    "waymo-json",
    "waymo-tfrecord",
    "commonroad",
    "interaction",
    "levelx",
    "ngsim",
)
"""Formats of recorded real traffic whose logs :func:`read_logs` cleans by default."""


def _cleaning_config(clean: Any, path: Path) -> CleaningConfig | None:
    """The :class:`~emdp_drive.sources.cleaning.CleaningConfig` that ``clean=`` asks for, or
    None for no cleaning."""
    from .cleaning import CleaningConfig

    if clean is True:
        return CleaningConfig()
    if clean is False or clean is None:
        return None
    if isinstance(clean, CleaningConfig):
        return clean
    raise ConfigError(
        f"{path}: 'clean' must be True, False or a CleaningConfig, got {clean!r}; pass "
        "clean=False to read the log raw"
    )


def read_any(
    path: str | os.PathLike[str],
    *,
    format: str | None = None,
    limits: Limits = DEFAULT_LIMITS,
    **options: Any,
) -> DrivingLog:
    """The one scenario of the file ``path`` as a log, its format detected by content (or
    named by ``format``, one of :data:`FORMATS`); ``limits`` and ``options`` go to the
    format's reader.

    A file with several scenarios (an INTERACTION prediction split) raises
    :class:`ConfigError`: pick one with the reader's ``case_id=`` or use :func:`read_logs`.
    """
    logs = read_logs(path, format=format, limits=limits, **options) if not is_folder(path) else None
    if logs is None:
        raise LogFormatError(f"{path}: is a folder; use read_logs for a folder of scenarios")
    if len(logs) != 1:
        raise ConfigError(
            f"{path}: holds {len(logs)} scenarios; pick one (e.g. case_id=) or use read_logs"
        )
    return logs[0]


def load_log(path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS) -> DrivingLog:
    """Read a ``.npz`` written by :meth:`~emdp_drive.driving_log.DrivingLog.save`, or any file a
    reader of :mod:`emdp_drive.sources` understands (format detected by content, see
    :func:`read_any`).

    Every member's header is checked against ``limits`` before its data is read, and any damage
    (bad CRC, truncated or foreign file, wrong shapes, dtypes or values) raises
    :class:`LogFormatError` naming the file and the field.
    """
    path = checked_log_path(path, limits, "load_log")
    if is_npz(path):
        return DrivingLog.load(path, limits=limits)
    return read_any(path, limits=limits)


def as_log(item: DrivingLog | str | os.PathLike[str]) -> DrivingLog:
    """``item`` itself, or the log in the file it names (:func:`load_log`): what every function
    that takes a log also takes."""
    if isinstance(item, DrivingLog):
        return item
    if isinstance(item, (str, os.PathLike)):
        return load_log(item)
    raise ConfigError(f"expected a DrivingLog or a path, got {type(item).__name__}")


def scenario_files(
    folder: str | os.PathLike[str],
    *,
    recursive: bool = True,
    exclude: str | os.PathLike[str] | None = None,
) -> list[Path]:
    """The files in ``folder`` (and its subfolders when ``recursive``: Argoverse 2 keeps one
    folder per scenario) that start a scenario, companion files such as maps and meta files left
    out, sorted by path; hidden files and folders and the folder ``exclude`` are skipped."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ConfigError(f"{folder}: not a folder")
    skip = Path(exclude).resolve() if exclude is not None else None
    out = []
    for item in sorted(folder.iterdir()):
        if item.name.startswith("."):
            continue
        if item.is_dir():
            if recursive and (skip is None or item.resolve() != skip):
                out.extend(scenario_files(item, recursive=True, exclude=exclude))
            continue
        if not item.is_file():
            continue
        if _COMPANION.search(item.name):
            partner = re.sub(r"^pedestrian_tracks_", "vehicle_tracks_", item.name)
            if partner == item.name or (folder / partner).exists():
                continue
        out.append(item)
    return out


class Converted(NamedTuple):
    """One item of :func:`convert_folder`: the input file, the ``.npz`` written (None when the
    file was skipped), the log (None when skipped) and why it was skipped."""

    source: Path
    out: Path | None
    log: DrivingLog | None
    skipped: str | None


def _read_file(item: Path, options: dict[str, Any]) -> tuple[str | None, list[DrivingLog]]:
    """(why it was skipped, or None; its logs): the work of one file, run in a worker."""
    try:
        kind = detect_format(item)
    except LogFormatError as exc:
        return str(exc), []
    return None, read_logs(item, format=kind, **options)


def _read_all(
    items: list[Path], options: dict[str, Any], executor: str, workers: int | None
) -> Iterator[tuple[str | None, list[DrivingLog]]]:
    """:func:`_read_file` of every item, in item order, with at most ``2 * workers`` files in
    flight (so memory stays that of a few scenarios)."""
    if executor == "local":
        for item in items:
            yield _read_file(item, options)
        return
    count = max(1, int(workers or os.cpu_count() or 1))
    window = 2 * count
    if executor == "process":
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        context = multiprocessing.get_context("spawn")  # no forked numba / SUMO state
        with ProcessPoolExecutor(max_workers=count, mp_context=context) as pool:
            pending = [pool.submit(_read_file, item, options) for item in items[:window]]
            for index in range(len(items)):
                result = pending[index].result()
                pending[index] = None  # type: ignore[call-overload]
                if index + window < len(items):
                    pending.append(pool.submit(_read_file, items[index + window], options))
                yield result
        return
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "convert: executor='ray' needs the 'ray' package (the 'ray' extra); or use "
            "executor='process'"
        ) from None
    if not ray.is_initialized():
        ray.init(include_dashboard=False, log_to_driver=False, num_cpus=count)
    remote = ray.remote(_read_file)
    futures = [remote.remote(item, options) for item in items[:window]]
    for index in range(len(items)):
        result = ray.get(futures[index])
        futures[index] = None
        if index + window < len(items):
            futures.append(remote.remote(items[index + window], options))
        yield result


def convert_folder(
    folder: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    executor: str = "local",
    workers: int | None = None,
    progress: bool = False,
    **options: Any,
) -> Iterator[Converted]:
    """Convert every scenario of ``folder`` and its subfolders (:func:`scenario_files`), or of
    one file with several scenarios (an INTERACTION prediction split), into
    ``out/<subfolder>/<name>.npz`` (``<name>_<scenario>.npz`` for a file with several). Files
    of no supported format are skipped (yielded with the reason); a malformed file of a known
    format raises its :class:`LogFormatError`.

    ``executor``: ``"local"`` reads one file at a time, so memory stays that of one scenario;
    ``"process"`` (a pool of ``workers`` processes, default one per CPU) or ``"ray"`` (Ray
    tasks, on a running cluster when ``ray.init`` was called, else a local one) read files in
    parallel, at most ``2 * workers`` at once. The output (names, files, order) is the same
    for all three. ``progress`` shows a tqdm bar over the files."""
    if executor not in ("local", "process", "ray"):
        raise ConfigError(
            f"convert: 'executor' must be 'local', 'process' or 'ray', got {executor!r}"
        )
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise ConfigError(f"convert: 'workers' must be >= 1, got {workers!r}")
    out = Path(out)
    folder = Path(folder)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: --out must be a folder when converting a folder")
    items = scenario_files(folder, exclude=out) if folder.is_dir() else [folder]
    if not folder.is_dir():
        detect_format(folder)  # a missing or unknown file is an error, not a skip
        folder = folder.parent
    out.mkdir(parents=True, exist_ok=True)
    taken: set[Path] = set()
    results: Iterator[tuple[str | None, list[DrivingLog]]] = _read_all(
        items, options, executor, workers
    )
    results = progress_iter(results, progress, total=len(items), desc="convert", unit="file")
    for item, (skipped, logs) in zip(items, results, strict=True):
        target = out / item.parent.relative_to(folder)
        if skipped is not None:
            yield Converted(item, None, None, skipped)
            continue
        for log in logs:
            stem = item.name.split(".")[0] or item.name
            if len(logs) > 1:  # one file, several scenarios: name each by its own part of the id
                scenario = str(log.metadata.get("scenario", ""))
                scenario = scenario.removeprefix(stem).lstrip("#_-") or scenario
                stem += "_" + re.sub(r"[^\w.-]+", "_", scenario)
            name, count = stem, 1
            while target / name in taken:
                count += 1
                name = f"{stem}_{count}"
            taken.add(target / name)
            yield Converted(item, log.save(target / f"{name}.npz"), log, None)
