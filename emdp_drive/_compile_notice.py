"""The one-line notice before numba compiles the batched step, and the check of numba's cache
behind it. Below the envs (the compiled backend calls it); :mod:`emdp_drive.warmup`, above
them, builds the cache ahead with ``emdp-drive compile``."""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["ANNOUNCED", "announce_compilation", "is_cached"]


def is_cached(dispatcher: Any) -> bool:
    """Whether numba's cache holds an up-to-date build of ``dispatcher`` (an index written by
    this numba version for the source as it is now); False when numba's cache layout is not
    the one read here (it then compiles, and says so, as usual)."""
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # numba's internals moved: assume nothing is cached
        return False


ANNOUNCED: list[bool] = []  # the notice is said once per process (and not while warming up)


def announce_compilation(*functions: Any) -> None:
    """One line on stderr, once per process, when numba's cache does not hold one of
    ``functions`` (the compiled step a task runs, its reset and observation): the first build
    takes about a minute on 2 cores, later processes load it in about a second."""
    if ANNOUNCED:
        return
    ANNOUNCED.append(True)
    if all(is_cached(f) for f in functions):
        return
    print(
        "emdp_drive: compiling the batched step once (about a minute on 2 cores; later runs "
        "load it from numba's cache; `emdp-drive compile` builds the whole cache ahead)",
        file=sys.stderr,
        flush=True,
    )
