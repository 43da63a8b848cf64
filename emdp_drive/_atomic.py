"""Atomic file writes: the one helper every writer of the package uses.

A write goes to a temp file beside the target (same folder, so the rename cannot cross file
systems), is flushed to disk, gets the target's mode and is renamed over the target with
:func:`os.replace`. A reader therefore sees the old file or the new one, never half of one.

Modes follow the umask like ``open(path, "w")`` does: a new file gets ``0o666 & ~umask``, an
existing file keeps its mode (``tempfile.mkstemp`` alone would make every file 0600).

Temp files are named ``.<target name>.<pid>-<host>.<random><suffix>``. On any Python exception
(``KeyboardInterrupt`` and ``SystemExit`` included) the temp file is removed. A process killed
by SIGKILL (or a power cut) cannot clean up: the next atomic write to the same target removes
the temp files of that target whose writer process, on this host, no longer exists
(:func:`sweep_stale`); the old target is never touched by a killed write.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import socket
import stat
import tempfile
import threading
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "atomic_path",
    "atomic_savez",
    "atomic_write",
    "atomic_write_bytes",
    "new_file_mode",
    "sweep_stale",
    "temp_prefix",
]

_UMASK_LOCK = threading.Lock()


def _host_tag() -> str:
    return hashlib.sha1(socket.gethostname().encode("utf-8", "replace")).hexdigest()[:8]


def current_umask() -> int:
    """The process umask, read without changing it where Linux allows (``/proc/self/status``)."""
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/self/status", encoding="ascii", errors="replace") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    with _UMASK_LOCK:  # os.umask can only be read by setting it
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def new_file_mode() -> int:
    """The mode ``open(path, "w")`` would give a new file: ``0o666 & ~umask``."""
    return 0o666 & ~current_umask()


def temp_prefix(path: Path) -> str:
    """The name prefix of temp files written for ``path``: ``.<name>.<pid>-<host>.``."""
    return f".{path.name}.{os.getpid()}-{_host_tag()}."


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # exists but belongs to someone else (or we cannot tell): keep its file
    return True


def sweep_stale(path: str | os.PathLike[str]) -> list[Path]:
    """Remove temp files of ``path`` left by killed writers on this host; returns them.

    Only files named by :func:`temp_prefix` whose writer pid is gone are removed, so a write in
    progress in another process is never disturbed. Temp files of other hosts (a shared network
    folder) and of the pre-``pid`` naming (``.<name>.<random>.tmp``) are left alone.
    """
    path = Path(path)
    pattern = re.compile(
        rf"^\.{re.escape(path.name)}\.(\d+)-{_host_tag()}\.[A-Za-z0-9_]+(\.tmp(\.\w+)?)$"
    )
    removed: list[Path] = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    for entry in entries:
        match = pattern.match(entry.name)
        if match is None or int(match.group(1)) == os.getpid():
            continue
        if not _pid_alive(int(match.group(1))):
            with contextlib.suppress(OSError):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temp path beside ``path``; when the block ends without an exception the temp
    file is flushed, given the target's mode and renamed over ``path``; otherwise it is removed.

    For writers that are not a Python call (a subprocess writing ``--fcd-output TEMP``).
    ``suffix`` ends the temp name and must start with ``.tmp`` (``".tmp.gz"`` where the writer
    picks compression by suffix). The temp file exists (empty, mode 0600) when the block starts.
    """
    if not suffix.startswith(".tmp"):
        raise ValueError(f"atomic_path: suffix must start with '.tmp', got {suffix!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sweep_stale(path)
    try:
        handle, tmp_name = tempfile.mkstemp(
            prefix=temp_prefix(path), suffix=suffix, dir=path.parent
        )
    except OSError as exc:  # e.g. a read-only folder: name the target, not the temp file
        raise _retargeted(exc, path) from None
    os.close(handle)
    tmp = Path(tmp_name)
    try:
        yield tmp
        try:
            mode = stat.S_IMODE(os.stat(path).st_mode)
        except FileNotFoundError:
            mode = new_file_mode()
        with open(tmp, "rb+") as written:  # durable before the rename makes it visible
            os.fsync(written.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if exc.filename is not None and Path(exc.filename) == tmp:
            raise _retargeted(exc, path) from None  # the user knows the target, not the temp
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_folder(path.parent)


def _retargeted(exc: OSError, path: Path) -> OSError:
    """The same OSError, naming ``path`` instead of a temp file."""
    return type(exc)(exc.errno, exc.strerror or str(exc), str(path))


def atomic_write(
    path: str | os.PathLike[str],
    writer: Callable[[Path], object],
    *,
    suffix: str = ".tmp",
) -> Path:
    """Call ``writer(temp_path)`` to write the content, then rename the temp file over ``path``.

    ``writer`` receives the temp file's path (it exists, empty) and may open it by name
    (``np.savez``, ``pyarrow.parquet.write_table``, ``torch.save``, ``model.save``,
    ``figure.savefig`` all take a path). ``suffix`` ends the temp name (``".tmp.zip"`` for
    writers that append ``.zip`` otherwise). The parent folder is created. The new file gets
    the mode of the file it replaces, else ``0o666 & ~umask``. Returns ``path`` as a Path.
    """
    path = Path(path)
    with atomic_path(path, suffix=suffix) as tmp:
        writer(tmp)
    return path


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """:func:`atomic_write` of ``data``."""
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


def atomic_savez(path: str | os.PathLike[str], arrays: Mapping[str, Any]) -> Path:
    """``np.savez_compressed`` of ``arrays`` written by :func:`atomic_write`."""

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as handle:
            np.savez_compressed(handle, **arrays)

    return atomic_write(path, write)


def _fsync_folder(folder: Path) -> None:
    """Make the rename durable (POSIX); a no-op where folders cannot be opened."""
    with contextlib.suppress(OSError, AttributeError):
        descriptor = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        try:
            os.fsync(descriptor)
        finally:
            os.close(descriptor)
