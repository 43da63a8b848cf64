"""``emdp-drive compile``: write numba's cache of the compiled code once, ahead of use.

    emdp-drive compile                  # every group, two at a time (a few minutes on 2 cores)
    emdp-drive compile --only driving   # the batched driving step alone (about half a minute)
    emdp-drive compile --list           # the groups, their functions and what the cache holds

Runs each :data:`~emdp_drive.warmup.GROUPS` group once on a tiny task (the packaged default
log, short game recordings) so that numba writes its cache (:mod:`emdp_drive.warmup`); a group
the cache already holds loads in about a second and is reported as cached. ``make`` runs it
when it builds ``.venv``. Exit code 1 when numba's cache lacks a function after the run.
numba picks a writable place itself (``NUMBA_CACHE_DIR``, next to the modules, or the user's
cache folder), so a read-only install works.
"""

from __future__ import annotations

import argparse
import functools
import os
import time

from ..errors import ConfigError
from ._command import Command

__all__ = ["COMPILE", "add_compile_parser", "cmd_compile"]


def cmd_compile(args: argparse.Namespace) -> int:
    """Handler of ``emdp-drive compile``."""
    from .. import warmup

    try:
        import numba  # noqa: F401
    except ImportError:
        print(
            "emdp-drive compile: numba is not installed; nothing to compile (the NumPy paths run)"
        )
        return 0
    names = list(args.only or warmup.GROUPS)
    unknown = [name for name in names if name not in warmup.GROUPS]
    if unknown:
        raise ConfigError(
            f"--only {' '.join(unknown)}: no such group; the groups are {', '.join(warmup.GROUPS)}"
        )
    folder, why = warmup.cache_folder()
    if args.list:
        for name in names:
            group = warmup.GROUPS[name]
            print(f"{name}: {group.what} (about {group.seconds:.0f} s to compile)")
            for function in group.functions:
                state = "cached" if warmup.is_cached(warmup.resolve(function)) else "not cached"
                print(f"  {function:<52} {state}")
        print(f"numba's cache: {folder} ({why})")
        return 0
    stale = warmup.stale(names)
    jobs = max(1, args.jobs)
    if not stale:
        plan = "all cached: each loads in about a second"
    else:
        plan = (
            f"{len(stale)} to compile, about {warmup.expected_seconds(stale, jobs):.0f} s on 2 "
            f"cores, {min(jobs, len(stale))} at a time"
            + ("; the others load from the cache" if len(stale) < len(names) else "")
        )
    print(f"emdp-drive compile: numba's cache of {', '.join(names)} ({plan})", flush=True)
    print(f"numba's cache: {folder} ({why})", flush=True)
    started = time.perf_counter()
    say = functools.partial(print, flush=True)
    fresh = [name for name in names if name not in stale]
    results = warmup.warm_up(fresh, say=say)
    results += warmup.warm_up(stale, jobs=jobs, say=say)
    problems = [r for r in results if r.unwritten]
    compiled = sum(r.compiled for r in results)
    print(
        f"done in {time.perf_counter() - started:.1f} s: "
        + (f"compiled {compiled} builds; " if compiled else "everything was cached; ")
        + "later processes load them from numba's cache",
        flush=True,
    )
    if problems:
        missing = ", ".join(f for r in problems for f in r.unwritten)
        print(
            f"emdp-drive compile: numba's cache still lacks {missing}: its group does not "
            "compile it (a bug, please report it), or its callers loaded from a cache older "
            f"than its source (delete numba's cache under {folder} and run this again)"
        )
        return 1
    return 0


def _add_compile_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``emdp-drive compile``."""
    parser.add_argument(
        "--only", nargs="+", metavar="GROUP", default=None, help="only these groups (see --list)"
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="groups compiled at once, one process each (default: 2, or 1 on one CPU)",
    )
    parser.add_argument(
        "--list", action="store_true", help="list the groups and what numba's cache holds"
    )


COMPILE = Command(
    name="compile",
    help="write numba's cache of the compiled step and game kernels once (after install)",
    description="Compile every numba function once, on a tiny task, so that numba's cache "
    "holds it and the first real run starts at once.",
    add_arguments=_add_compile_arguments,
    handler=cmd_compile,
)
add_compile_parser = COMPILE.add_to
