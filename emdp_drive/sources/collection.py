"""Many scenarios as one dataset: the files a folder, a glob or a list names, read with whatever
reader fits each, and split by file.

Every entry point that takes logs (``DrivingTask``, the vector envs, the training recipe, BC,
``evaluate``, the ``emdp-drive`` commands) goes through :func:`load_logs`, so each accepts:

* a :class:`~emdp_drive.driving_log.DrivingLog`;
* a path to one file of any readable format (:mod:`emdp_drive.sources.detect`);
* a folder: every scenario file under it (:func:`~emdp_drive.sources.detect.scenario_files`,
  subfolders included, companion files such as maps left out; files of no log format, such
  as a README, are skipped with a warning);
* a glob (``"data/**/*.json"``, expanded with ``recursive=True``, sorted);
* a :class:`~emdp_drive.dataset.LogDataset`;
* a list of any of these, in order.

Each log read from a file carries the file in ``metadata["path"]``, which per-log ego specs
(:mod:`emdp_drive.egos`) and reports use. :func:`split_files` splits by file, seeded, never by
time within a file.
"""

from __future__ import annotations

import glob
import os
import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..dataset import LogDataset
from ..driving_log import DrivingLog
from ..errors import ConfigError, LogFormatError
from ..limits import DEFAULT_LIMITS, Limits, check_limits
from ._stream import exists, is_folder
from .detect import load_log, read_logs

__all__ = ["LogsSpec", "is_many", "load_logs", "log_files", "split_files"]

LogsSpec = Any
"""A log, a file, a folder, a glob, a LogDataset, or a list of them."""

_GLOB_CHARS = frozenset("*?[")


def _is_glob(text: str) -> bool:
    return bool(_GLOB_CHARS & set(text)) and not exists(text)


def is_many(item: Any) -> bool:
    """True for a folder or a glob (specs that name any number of files)."""
    if isinstance(item, str | os.PathLike):
        text = os.fspath(item)
        return _is_glob(text) or is_folder(text)
    return False


def log_files(spec: LogsSpec) -> list[Path]:
    """The files ``spec`` names (a file, a folder, a glob or a list of them), in order;
    ConfigError naming the path that does not exist, or the pattern or folder that matches
    nothing."""
    from .detect import scenario_files

    items = [spec] if isinstance(spec, str | os.PathLike) else list(spec)
    out: list[Path] = []
    for item in items:
        if not isinstance(item, str | os.PathLike):
            raise ConfigError(f"expected a file, a folder or a glob, got {type(item).__name__}")
        text = os.fspath(item)
        if _is_glob(text):
            found = sorted(Path(p) for p in glob.glob(text, recursive=True) if Path(p).is_file())
            if not found:
                raise ConfigError(f"{text}: the pattern matches no file")
            out.extend(found)
        elif is_folder(text):
            found = scenario_files(text)
            if not found:
                raise ConfigError(f"{text}: the folder holds no scenario file")
            out.extend(found)
        elif not os.path.lexists(text):
            raise ConfigError(f"{text}: no such file or folder")
        else:
            out.append(Path(text))
    return out


def _with_path(log: DrivingLog, path: Path) -> DrivingLog:
    if log.metadata.get("path"):
        return log
    return replace(log, metadata={**log.metadata, "path": str(path)})


def load_logs(spec: LogsSpec, *, limits: Limits | None = None, **options: Any) -> list[DrivingLog]:
    """Every scenario ``spec`` names as logs, in order (a file of several scenarios, such as
    an INTERACTION split, gives each of them). ``options`` go to the readers
    (:func:`~emdp_drive.sources.detect.read_logs`, e.g. ``clean=False``).

    ``limits`` (:class:`~emdp_drive.limits.Limits`) goes to every reader; None: the defaults for
    files, and a :class:`~emdp_drive.dataset.LogDataset`'s own limits for its logs."""
    if limits is not None:
        check_limits(limits, "load_logs")
    file_limits = DEFAULT_LIMITS if limits is None else limits
    if isinstance(spec, DrivingLog):
        return [spec]
    if isinstance(spec, LogDataset):  # each with its metadata['path']
        return [spec.load(i, limits=limits) for i in range(len(spec))]
    if isinstance(spec, str | os.PathLike):
        items: list[Any] = [spec]
    elif isinstance(spec, Sequence):
        items = list(spec)
    else:
        raise ConfigError(
            f"field 'log': expected a DrivingLog, a path, a folder, a glob, a LogDataset or a list of "
            f"them, got {type(spec).__name__}"
        )
    if not items:
        raise ConfigError(
            "field 'log': an empty list; pass a DrivingLog, a file, a folder or a glob"
        )
    logs: list[DrivingLog] = []
    skipped: list[str] = []
    for item in items:
        if isinstance(item, DrivingLog | LogDataset):
            logs.extend(load_logs(item, limits=limits))
            continue
        if not isinstance(item, str | os.PathLike):
            raise ConfigError(
                f"field 'log': items must be DrivingLog, paths, folders or globs, got "
                f"{type(item).__name__}"
            )
        named = is_many(item)
        for path in log_files(item):
            if named and not _readable(path):
                skipped.append(path.name)
                continue
            if not exists(path):
                load_log(path, limits=file_limits)  # its error names the file and how to make one
            logs.extend(
                _with_path(log, path) for log in read_logs(path, limits=file_limits, **options)
            )
    if skipped:
        warnings.warn(
            f"logs: skipped {len(skipped)} file(s) of no log format in the folders / globs "
            f"given: {', '.join(skipped[:5])}{' ...' if len(skipped) > 5 else ''}",
            UserWarning,
            stacklevel=2,
        )
    if not logs:
        raise ConfigError(f"field 'log': {spec!r} holds no log of a readable format")
    return logs


def _readable(path: Path) -> bool:
    """Whether the file is of a format the readers know (a folder's README or suite file is
    not); a damaged file of a known format is readable here and fails when read."""
    from .detect import UNKNOWN_FORMAT, detect_format

    try:
        detect_format(path)
    except LogFormatError as exc:
        return UNKNOWN_FORMAT not in str(exc)
    return True


def split_files(files: Sequence[Any], sizes: Sequence[float], *, seed: int = 0) -> list[list[Any]]:
    """``files`` shuffled with ``seed`` and cut into parts of ``sizes`` (counts that add up to
    ``len(files)``, or fractions that add up to 1, e.g. ``(0.7, 0.15, 0.15)``); every file goes
    to exactly one part, and each part keeps the input order. Same seed, same split."""
    files = list(files)
    sizes = [float(s) for s in sizes]
    if not files or not sizes or any(s < 0 for s in sizes):
        raise ConfigError(f"split_files: need files and non-negative sizes, got {sizes}")
    if all(s == int(s) for s in sizes) and sum(sizes) == len(files):
        counts = [int(s) for s in sizes]
    elif abs(sum(sizes) - 1.0) < 1e-9:
        counts = [int(np.floor(s * len(files))) for s in sizes]
        for k in np.argsort([-(s * len(files) % 1) for s in sizes], kind="stable"):
            if sum(counts) == len(files):
                break
            counts[int(k)] += 1
    else:
        raise ConfigError(
            f"split_files: sizes {sizes} neither count the {len(files)} files nor add up to 1"
        )
    order = np.random.default_rng(seed).permutation(len(files))
    parts, at = [], 0
    for count in counts:
        chosen = sorted(int(i) for i in order[at : at + count])
        parts.append([files[i] for i in chosen])
        at += count
    return parts
