"""Child processes that die with us, and SIGTERM turned into a clean exit.

Two failure modes this module closes:

* a simulator started by :func:`subprocess.Popen` outlives its parent when the parent is killed
  (it is re-parented to PID 1 and keeps writing). :func:`start_child` starts it in its own
  process group (so it can be killed as a group) and, on Linux, with ``PR_SET_PDEATHSIG`` =
  SIGKILL, so the kernel kills it when its parent dies, even by SIGKILL. Elsewhere only the
  Python-level cleanup (:func:`stop_child` in a ``finally``) applies.
* Python's default SIGTERM action ends the process without running ``finally`` blocks, so
  temp files and folders stay behind. :func:`sigterm_raises` turns SIGTERM into
  :class:`Terminated` (a ``SystemExit`` with code 143) in the main thread while a block runs.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["Terminated", "die_with_parent", "sigterm_raises", "start_child", "stop_child"]

_PR_SET_PDEATHSIG = 1


class Terminated(SystemExit):
    """Raised in the main thread by :func:`sigterm_raises` when SIGTERM arrives (exit 143)."""

    def __init__(self) -> None:
        super().__init__(128 + signal.SIGTERM)


def _death_signal_preexec() -> Callable[[], None] | None:
    """A ``preexec_fn`` asking the kernel to SIGKILL the child when this thread dies (Linux)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        prctl = libc.prctl
    except (OSError, AttributeError):
        return None
    parent = os.getpid()

    def preexec() -> None:  # runs in the child between fork and exec: no locks, no imports
        prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent:  # the parent died before prctl took effect
            os.kill(os.getpid(), signal.SIGKILL)

    return preexec


def die_with_parent(parent: int) -> None:
    """Called first thing in a child Python process (e.g. a ``multiprocessing`` spawn worker):
    ask the kernel to SIGKILL it when its parent dies (Linux), and exit at once when the parent
    ``parent`` (its pid) is already gone. Elsewhere a no-op."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before prctl took effect
        os.kill(os.getpid(), signal.SIGKILL)


def start_child(args: list[str], **popen_kwargs: Any) -> subprocess.Popen[bytes]:
    """``subprocess.Popen(args, **popen_kwargs)`` in a new session (its own process group)
    that the kernel kills when the calling thread's process dies (Linux)."""
    return subprocess.Popen(
        args,
        start_new_session=True,
        preexec_fn=_death_signal_preexec(),  # a prctl call only: safe between fork and exec
        **popen_kwargs,
    )


def stop_child(process: subprocess.Popen[bytes], grace: float = 2.0) -> None:
    """Kill ``process`` and its group if still running (SIGTERM, then SIGKILL after ``grace``
    seconds) and reap it; a no-op when it has exited."""
    if process.poll() is not None:
        return
    for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, None)):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(process.pid, sig)
        with contextlib.suppress(ProcessLookupError):
            process.send_signal(sig)
        try:
            process.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """While the block runs, SIGTERM raises :class:`Terminated` in the main thread so
    ``finally`` blocks (temp files, child processes) run. A no-op outside the main thread or
    when someone else installed a SIGTERM handler."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    if previous not in (signal.SIG_DFL, None):
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Terminated()

    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
