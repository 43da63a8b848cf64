"""Datasets larger than memory: a folder of saved logs, indexed once, trained on shard by shard.

:class:`LogDataset` is a folder of ``.npz`` logs (``emdp-drive convert DIR --out DIR`` writes
one) with a manifest (``.emdp_drive/manifest.json``: each file's path, steps, vehicles, ``dt``, road, size),
built on first open by reading the arrays' headers only and reused after that, so opening a
dataset of 10^4 logs reads one small file.

:class:`~emdp_drive.envs.sharded.ShardedVecEnv` trains on it with bounded memory: it holds one *shard* (``shard_logs``
logs drawn without replacement, a fresh shuffle each epoch) as a batched
:class:`~emdp_drive.envs.sb3.EgoReplayVecEnv`, loads the next shard in a background thread, and
every ``rotate_every`` env-steps swaps to it. At a swap every env ends its episode as
time-limit truncated (``infos[i]["TimeLimit.truncated"]``, with its ``terminal_observation``),
so PPO bootstraps across it correctly, and starts in the new shard. Resident memory is about
two shards (the one stepped and the one loading), whatever the size of the dataset; rho_0 is
uniform over the shard's (episode, start) pairs, and over an epoch every log is visited once.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import replace
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from ._atomic import atomic_write_bytes
from ._stream import check_input_file, exists, is_folder, parse_json, read_bounded
from .driving_log import DrivingLog, npy_header
from .errors import ConfigError, LogFormatError
from .limits import DEFAULT_LIMITS, Limits, check_limits
from .sources.detect import load_log

__all__ = ["MANIFEST", "LogDataset"]

MANIFEST = ".emdp_drive/manifest.json"
"""Where the manifest lives under a dataset's root (a hidden folder of its own, so writing it
does not touch the root folder's modification time, which tells whether logs were added)."""
_FORMAT = "emdp_drive.LogDataset/1"


_MANIFEST_BYTES = 64 << 20
"""Bytes a manifest may hold [B] (about 200 B per log: 300,000 logs)."""


def _header(path: Path) -> dict[str, Any]:
    """Steps, vehicles, dt, road and size of a saved log from its arrays' headers (no data but
    the 8 bytes of ``dt``): a special file (a named pipe named ``*.npz``) is refused before it
    is opened, and any damage is a :class:`LogFormatError`. :func:`_check_header` then checks
    the sizes against the dataset's limits."""
    check_input_file(path, "a saved log (.npz)")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            with archive.open("x.npy") as member:
                shape, _ = npy_header(member)
            with archive.open("dt.npy") as member:
                dt_shape, dt_type = npy_header(member)
                dt_type = np.dtype(dt_type)
                if dt_shape != () or dt_type.kind not in "fiu":
                    raise ValueError(f"'dt' holds {dt_shape} of {dt_type}, not one number")
                dt = float(np.frombuffer(member.read(dt_type.itemsize), dt_type)[0])
    except LogFormatError:
        raise
    except Exception as exc:  # zipfile, zlib and numpy's header parser (SyntaxError, ...)
        raise LogFormatError(
            f"{path}: not a saved log ({type(exc).__name__}: {str(exc)[:200]}); convert it first"
        ) from None
    if not (
        isinstance(shape, tuple)
        and len(shape) == 2
        and all(isinstance(n, int) and n >= 0 for n in shape)
    ):
        raise LogFormatError(f"{path}: field 'x' has shape {shape}, expected [T, N]")
    return {
        "num_steps": int(shape[0]),
        "num_vehicles": int(shape[1]),
        "dt": dt,
        "road": "road_centerline.npy" in names,
        "bytes": path.stat().st_size,
    }


def _check_header(path: Path, header: dict[str, Any], limits: Limits) -> dict[str, Any]:
    """``header`` (from :func:`_header`) when its grid and step are inside ``limits``."""
    limits.check_grid(str(path), header["num_steps"], header["num_vehicles"], field="x")
    dt = header["dt"]
    if not (math.isfinite(dt) and limits.min_dt <= dt <= limits.max_dt):
        raise LogFormatError(
            f"{path}: field 'dt' is {dt:g} s, outside Limits.min_dt..max_dt = "
            f"{limits.min_dt:g}..{limits.max_dt:g} s; re-save the log"
        )
    return header


class LogDataset:
    """The saved logs (``.npz``) under ``root`` (subfolders included), in path order.

    Args:
        root: the folder.
        rebuild: re-read every file's header even when a manifest exists.
        limits: what each log may hold and what reading it may cost
            (:class:`~emdp_drive.limits.Limits`): headers are checked against it when the
            manifest is built, and :meth:`load` reads every log with it.

    The manifest is (re)built when missing, when ``rebuild`` is set, or when the folder's
    file list differs from it (a file added or removed); ``len(dataset)``, ``paths``,
    ``num_steps`` [L], ``num_vehicles`` [L], ``dt`` and ``all_have_roads`` come from it.
    """

    def __init__(
        self,
        root: str | os.PathLike[str],
        *,
        rebuild: bool = False,
        limits: Limits = DEFAULT_LIMITS,
    ) -> None:
        check_limits(limits, "LogDataset")
        self.limits = limits
        self.root = Path(root)
        if not is_folder(self.root):
            raise ConfigError(f"LogDataset: {self.root} is not a folder of saved logs")
        manifest = self.root / MANIFEST
        entries = None if rebuild else self._read_manifest(manifest)
        if entries is None:
            entries = self._build(manifest)
        self._set_entries(entries)

    def _set_entries(self, entries: list[dict[str, Any]]) -> None:
        """The dataset's logs: ``paths``, ``num_steps``, ``num_vehicles``, ``dt`` and
        ``all_have_roads`` from manifest ``entries``."""
        self._entries = entries
        self.paths = [self.root / e["path"] for e in entries]
        self.num_steps = np.array([e["num_steps"] for e in entries], np.int64)
        self.num_vehicles = np.array([e["num_vehicles"] for e in entries], np.int64)
        steps = {round(e["dt"], 9) for e in entries}
        if len(steps) != 1:
            raise ConfigError(
                f"LogDataset: {self.root} mixes steps {sorted(steps)} s; resample the logs to one "
                "dt (DrivingLog.resample) before training on them together"
            )
        self.dt = float(entries[0]["dt"])
        self.all_have_roads = all(e["road"] for e in entries)

    def __len__(self) -> int:
        return len(self.paths)

    def subset(self, indices: Any) -> LogDataset:
        """The logs ``indices`` ([K] dataset indices, in that order) as a dataset of their own,
        with the same root and limits (no file is read), e.g. the training part of a split."""
        picked = [int(i) for i in np.asarray(indices, np.int64).reshape(-1)]
        if not picked or min(picked) < 0 or max(picked) >= len(self):
            raise ConfigError(
                f"LogDataset.subset: indices must be 1 or more of 0..{len(self) - 1}, got "
                f"{picked[:8]}"
            )
        view = object.__new__(LogDataset)
        view.limits, view.root = self.limits, self.root
        view._set_entries([self._entries[i] for i in picked])
        return view

    def __repr__(self) -> str:
        return f"LogDataset({str(self.root)!r}, {len(self)} logs)"

    def load(self, index: int, *, limits: Limits | None = None) -> DrivingLog:
        """Log ``index``, read from disk with ``limits`` (default the dataset's own) (its file in
        ``metadata["path"]``, which per-log ego specs name)."""
        path = self.paths[int(index)]
        log = load_log(path, limits=self.limits if limits is None else limits)
        if log.metadata.get("path"):
            return log
        return replace(log, metadata={**log.metadata, "path": str(path)})

    def _files(self) -> list[Path]:
        return sorted(
            p for p in self.root.rglob("*.npz") if not any(part.startswith(".") for part in p.parts)
        )

    def _read_manifest(self, manifest: Path) -> list[dict[str, Any]] | None:
        if not exists(manifest):
            return None
        try:
            raw = read_bounded(manifest, _MANIFEST_BYTES, "LogDataset manifest")
            data = parse_json(raw, str(manifest), None, "rebuilt", limits=self.limits)
        except LogFormatError:
            return None  # unreadable, too large, too deep: rebuilt
        if not isinstance(data, dict) or data.get("format") != _FORMAT:
            return None
        entries = data.get("logs")
        if not isinstance(entries, list) or not entries or not all(map(_entry_ok, entries)):
            return None
        # a file added, removed or renamed changes its folder's mtime: one stat per folder (not
        # per file), so opening stays fast however many logs there are
        folders = data.get("folders")
        if not isinstance(folders, dict) or folders != self._folder_times(folders):
            return None
        return entries

    def _folder_times(self, folders: dict[str, Any]) -> dict[str, int | None]:
        times: dict[str, int | None] = {}
        for name in folders:
            try:
                times[name] = (self.root / name).stat().st_mtime_ns
            except OSError:
                times[name] = None
        return times

    def _build(self, manifest: Path) -> list[dict[str, Any]]:
        files = self._files()
        if not files:
            raise ConfigError(
                f"LogDataset: no .npz logs under {self.root}; convert a dataset into it with "
                "`emdp-drive convert DIR --out DIR`"
            )
        entries = [
            {
                "path": p.relative_to(self.root).as_posix(),
                **_check_header(p, _header(p), self.limits),
            }
            for p in files
        ]
        manifest.parent.mkdir(parents=True, exist_ok=True)  # before the folder times are taken
        names = {
            parent.as_posix() for p in files for parent in p.relative_to(self.root).parents
        }  # every folder holding a log, and the folders above it up to the root (".")
        folders = self._folder_times(dict.fromkeys(sorted(names)))
        text = json.dumps({"format": _FORMAT, "folders": folders, "logs": entries}, indent=0)
        atomic_write_bytes(manifest, text.encode())
        return entries


def _entry_ok(entry: Any) -> bool:
    """Whether a manifest entry has the fields and types :meth:`LogDataset._build` writes, and a
    path inside the dataset (an edited manifest is rebuilt, never trusted)."""
    if not isinstance(entry, dict):
        return False
    path = entry.get("path")
    counts = (entry.get("num_steps"), entry.get("num_vehicles"), entry.get("bytes"))
    return (
        isinstance(path, str)
        and bool(path)
        and not PurePosixPath(path).is_absolute()
        and ".." not in PurePosixPath(path).parts
        and all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in counts)
        and isinstance(entry.get("dt"), (int, float))
        and not isinstance(entry.get("dt"), bool)
        and math.isfinite(entry["dt"])
        and entry["dt"] > 0
        and isinstance(entry.get("road"), bool)
    )
