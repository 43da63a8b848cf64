"""Numba's cache of the compiled code, written ahead of use: what ``emdp-drive compile`` runs.

The compiled paths (the batched driving step, reactive replay, the game kernels) are numba
functions with ``cache=True``: the first process that calls one compiles it (seconds to a
minute and a half each on 2 cores) and writes it to numba's cache; later processes load it in
about a second. :func:`warm_up` runs each :class:`WarmUp` group once on a tiny task (the
packaged default log, two-game recordings of 50 steps) so that the cache is there before the
first real run: the README's quick start then steps at once, and the test workers load the
cache instead of each compiling it.

Where numba writes it (its own rules, :func:`cache_folder`): ``NUMBA_CACHE_DIR`` when set;
else the ``__pycache__`` folders next to the modules when they are writable (an editable
install, or a virtual environment the user owns); else the user's cache folder
(``~/.cache/numba`` on Linux). A cache is keyed by the source file's content, numba's
version and the CPU, so an upgrade or another machine compiles again; numba does not see an
edit of a callee in another file (``envs/reactive.py``'s functions inside ``envs/_fused.py``'s
step): after one, delete the cache.
"""

from __future__ import annotations

import importlib
import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import _compile_notice
from ._compile_notice import announce_compilation, is_cached
from .errors import ConfigError

__all__ = [
    "COMPILED_MODULES",
    "GROUPS",
    "NOT_WARMED",
    "GroupResult",
    "WarmUp",
    "announce_compilation",
    "cache_folder",
    "compiled_functions",
    "expected_seconds",
    "is_cached",
    "resolve",
    "run_group",
    "stale",
    "warm_up",
]

COMPILED_MODULES = (
    "emdp_drive._raster",
    "emdp_drive.core",
    "emdp_drive.envs._fused",
    "emdp_drive.envs.reactive",
    "emdp_drive.games._paint",
    "emdp_drive.games.task",
    "emdp_drive.games.pong",
    "emdp_drive.games.surround",
    "emdp_drive.games.boxing",
    "emdp_drive.games.tennis",
    "emdp_drive.games.assault",
    "emdp_drive.games.carnival",
    "emdp_drive.games.breakout",
)
"""The modules that define cached numba functions (the tests check that no other does)."""

_FUSED = "emdp_drive.envs._fused"
_REACTIVE = "emdp_drive.envs.reactive"
_DRIVING = (
    f"{_FUSED}:fused_step",
    f"{_FUSED}:fused_reset",
    f"{_FUSED}:fused_observe",
    f"{_FUSED}:scale_actions",
    f"{_FUSED}:_collides_slot",
    f"{_FUSED}:_build_index",
    f"{_FUSED}:_build_lane_index",
    f"{_FUSED}:_lane_nearest_indexed",
    f"{_REACTIVE}:overlay_slot",
    "emdp_drive.core:_draw_starts",
)
_GAMES = (
    "emdp_drive.games._paint:paint_rects_clipped",
    "emdp_drive.games._paint:paint_cells",
    "emdp_drive.games._paint:paint_digits",
    "emdp_drive.games.task:_finish_compiled",
    "emdp_drive.games.pong:_paddle_compiled",
    "emdp_drive.games.pong:_draw_compiled",
    "emdp_drive.games.surround:_step_compiled",
    "emdp_drive.games.surround:_draw_compiled",
    "emdp_drive.games.surround:_redraw_compiled",
    "emdp_drive.games.boxing:_draw_compiled",
    "emdp_drive.games.tennis:_draw_compiled",
    "emdp_drive.games.assault:_draw_compiled",
    "emdp_drive.games.assault:_step_compiled",
    "emdp_drive.games.carnival:_draw_compiled",
    "emdp_drive.games.carnival:_step_compiled",
    "emdp_drive.games.breakout:_draw_compiled",
)


def _driving(**task_kwargs: Any) -> Callable[[], None]:
    """Reset and step the packaged default log as the README's quick start does (one
    :class:`~emdp_drive.envs.gym_env.EgoReplayEnv`) and as training does (a two-env
    :class:`~emdp_drive.envs.sb3.EgoReplayVecEnv`), with ``task_kwargs``."""

    def run() -> None:
        from .default_log import DEFAULT_LOG
        from .envs.gym_env import EgoReplayEnv
        from .envs.sb3 import EgoReplayVecEnv

        if not task_kwargs:  # what the quick start runs (threads belong to the batched task)
            env = EgoReplayEnv(DEFAULT_LOG)
            env.reset(seed=0)
            env.step(env.expert_action())
        venv = EgoReplayVecEnv(DEFAULT_LOG, 2, seed=0, **task_kwargs)
        venv.reset()
        for _ in range(3):
            venv.step(np.zeros((2, 2), np.float32))

    return run


NOT_WARMED = {
    "emdp_drive._raster:_compiled": "the road raster of top-down frames (reports' clips, "
    "render()): a small loop that compiles in about 2 s the first time a frame has a road",
    "emdp_drive.games._paint:paint_rects": "nothing in the package calls it (Canvas.fill_rects "
    "paints clipped boxes, paint_rects_clipped)",
}
"""Cached numba functions no group compiles, and why."""


def _games() -> None:
    """Every game port on frames (rendered with the expert overlay, as ``render()`` does) and
    on object states, two slots, a few steps; and the :class:`~emdp_drive.games.render.Canvas`
    painters a port of your own draws with (the shipped ports have fused draw kernels)."""
    from .games import available_games
    from .games.render import Canvas
    from .games.vec_env import GameVecEnv

    canvas = Canvas(2)
    corners = np.array([[2, 30], [4, 40]])
    canvas.fill_rects(corners, corners, corners + 6, corners + 3, np.array([90, 200]))
    canvas.fill_cells(np.ones((2, 3, 4), bool), 4, (10, 50), 120)
    canvas.draw_digits(np.array([3, 14]), 40, 2, 255)

    for name in available_games():
        for obs in ("frames", "objects"):
            render = "rgb_array" if obs == "frames" else None
            env = GameVecEnv(name, 2, num_demos=2, max_len=50, seed=0, obs=obs, render_mode=render)
            env.reset()
            for _ in range(3):
                env.step(np.zeros(2, np.int64))
            env.get_images()


def _reactive() -> dict[str, Any]:
    from .envs.reactive import ReactiveReplay

    return {"reactive": ReactiveReplay()}


@dataclass(frozen=True, slots=True)
class WarmUp:
    """A group of compiled functions and the tiny run that compiles them.

    Attributes:
        name: what ``emdp-drive compile --only`` takes.
        what: the words the output says about it.
        functions: ``"module:attribute"`` of every cached numba function the run compiles
            (the callees of another compiled function included: numba caches them too).
        run: the run (seconds once the cache is there).
        seconds: its compilation [s], measured December 22 on 2 cores with another job
            running, after ``driving`` (whose reset and observation the other driving groups
            share); what the notices before a first run expect.
        threads: the numba threads it needs (``NUMBA_NUM_THREADS``); skipped with fewer.
    """

    name: str
    what: str
    functions: tuple[str, ...]
    run: Callable[[], None]
    seconds: float
    threads: int = 1


GROUPS: dict[str, WarmUp] = {
    group.name: group
    for group in (
        WarmUp(
            "driving",
            "the batched driving step (EgoReplayEnv / EgoReplayVecEnv on the packaged log)",
            _DRIVING,
            _driving(),
            35.0,
        ),
        WarmUp(
            "games",
            "the seven game ports' step and draw kernels",
            _GAMES,
            _games,
            43.0,
        ),
        WarmUp(
            "reactive-threads",
            "reactive replay's step on 2 threads",
            (f"{_FUSED}:fused_step_reactive_parallel", f"{_FUSED}:_reactive_step"),
            lambda: _driving(threads=2, **_reactive())(),
            97.0,
            threads=2,
        ),
        WarmUp(
            "driving-threads",
            "the batched driving step on 2 threads (DrivingTask(threads=2))",
            (f"{_FUSED}:fused_step_parallel",),
            _driving(threads=2),
            42.0,
            threads=2,
        ),
        WarmUp(
            "reactive",
            "reactive replay's step (DrivingTask(reactive=ReactiveReplay()))",
            (
                f"{_FUSED}:fused_step_reactive",
                f"{_FUSED}:_reactive_step",
                f"{_REACTIVE}:update_slot",
            ),
            lambda: _driving(**_reactive())(),
            38.0,
        ),
    )
}
"""Every group, in the order :func:`warm_up` starts them (the longest after ``driving``,
whose reset functions the others share, so that two at a time finish together)."""


def resolve(function: str) -> Any:
    """The numba dispatcher named ``"module:attribute"`` (None without numba)."""
    module_name, attribute = function.split(":")
    module = importlib.import_module(module_name)
    if function == "emdp_drive.core:_draw_starts":  # built on first use, not at import
        return module._draw_starts_compiled()
    return getattr(module, attribute)


def compiled_functions() -> dict[str, Any]:
    """Every cached, separately compiled numba function of :data:`COMPILED_MODULES`
    (``"module:attribute"`` -> dispatcher; helpers numba inlines into their callers have no
    cache of their own and are left out); empty without numba."""
    try:
        from numba.core.dispatcher import Dispatcher
    except ImportError:  # pragma: no cover - only without the "fast" extra
        return {}
    found = {}
    for module_name in COMPILED_MODULES:
        module = importlib.import_module(module_name)
        for attribute, value in vars(module).items():
            if (
                isinstance(value, Dispatcher)
                and value.py_func.__module__ == module_name  # not an import of another's
                and value.stats.cache_path is not None
                and value.targetoptions.get("inline", "never") != "always"
            ):
                found[f"{module_name}:{attribute}"] = value
    draw_starts = resolve("emdp_drive.core:_draw_starts")
    if draw_starts is not None:
        found["emdp_drive.core:_draw_starts"] = draw_starts
    return found


def stale(groups: Iterable[str] | None = None) -> list[str]:
    """The groups (all when None) some of whose functions numba's cache does not hold: what a
    first run compiles. Empty without numba (nothing is compiled)."""
    names = list(GROUPS) if groups is None else list(groups)
    _check(names)
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover
        return []
    return [
        name for name in names if not all(is_cached(resolve(f)) for f in GROUPS[name].functions)
    ]


def cache_folder() -> tuple[str, str]:
    """(the folder numba's cache of this package is in, why there): ``NUMBA_CACHE_DIR``, next
    to the package's modules, or the user's cache folder when the package's folder is not
    writable."""
    from numba.core import config

    dispatcher = resolve(_DRIVING[0])
    path = str(dispatcher.stats.cache_path)
    package = str(Path(__file__).resolve().parent)
    if config.CACHE_DIR:
        return str(config.CACHE_DIR), "NUMBA_CACHE_DIR"
    if path.startswith(package):
        return package, "the __pycache__ folders next to the package's modules"
    return str(Path(path).parent), "the user's cache folder: the package's folder is read-only"


@dataclass(frozen=True, slots=True)
class GroupResult:
    """What one group's run did.

    Attributes:
        name: the group.
        compiled: builds numba compiled (and wrote to its cache).
        loaded: builds numba loaded from its cache.
        seconds: the run's wall time [s].
        skipped: why it did not run ("" when it ran).
        unwritten: functions numba's cache still lacks after the run: a group that does not
            run them (a bug), or callees whose callers loaded from an older cache.
    """

    name: str
    compiled: int
    loaded: int
    seconds: float
    skipped: str = ""
    unwritten: tuple[str, ...] = ()

    def line(self) -> str:
        """One line of ``emdp-drive compile``'s output."""
        if self.skipped:
            return f"  {self.name:<17} skipped: {self.skipped}"
        if self.compiled:
            text = f"compiled {self.compiled} builds in {self.seconds:.1f} s"
        elif self.loaded:
            text = f"cached: loaded {self.loaded} builds in {self.seconds:.1f} s"
        else:
            text = f"cached (already in this process, {self.seconds:.1f} s)"
        if self.unwritten:
            text += f"; NOT in numba's cache afterwards: {', '.join(self.unwritten)}"
        return f"  {self.name:<17} {text}"


def _counts(dispatcher: Any) -> tuple[int, int]:
    stats = dispatcher.stats
    return sum(stats.cache_misses.values()), sum(stats.cache_hits.values())


def run_group(name: str) -> GroupResult:
    """Run the group ``name`` once in this process and say what numba did."""
    _check([name])
    group = GROUPS[name]
    import numba

    if int(numba.config.NUMBA_NUM_THREADS) < group.threads:
        return GroupResult(name, 0, 0, 0.0, skipped=f"needs NUMBA_NUM_THREADS >= {group.threads}")
    _compile_notice.ANNOUNCED.append(True)  # the warm-up says what it compiles itself
    before = {f: (d, _counts(d)) for f in group.functions for d in [resolve(f)]}
    started = time.perf_counter()
    group.run()
    seconds = time.perf_counter() - started
    compiled = loaded = 0
    for function in group.functions:
        dispatcher = resolve(function)
        old, (misses, hits) = before[function]
        if old is not dispatcher:  # rebuilt meanwhile (a reloaded module): count it all
            misses = hits = 0
        new_misses, new_hits = _counts(dispatcher)
        compiled += new_misses - misses
        loaded += new_hits - hits
    unwritten = tuple(f for f in group.functions if not is_cached(resolve(f)))
    return GroupResult(name, compiled, loaded, seconds, unwritten=unwritten)


def _check(names: Sequence[str]) -> None:
    unknown = [n for n in names if n not in GROUPS]
    if unknown:
        raise ConfigError(f"compile: unknown group {unknown}; the groups are {list(GROUPS)}")


def warm_up(
    groups: Iterable[str] | None = None,
    *,
    jobs: int = 1,
    say: Callable[[str], Any] | None = print,
) -> list[GroupResult]:
    """Run every group of ``groups`` (all when None) once so that numba writes its cache;
    ``jobs`` > 1 runs that many groups at once, each in a process of its own (numba compiles
    on one core). ``say`` gets a line as each group starts and ends (None: quiet). Returns
    what each did, in the order of ``groups``."""
    names = list(GROUPS) if groups is None else list(groups)
    _check(names)
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover
        if say is not None:
            say("numba is not installed: nothing to compile (the NumPy paths run instead)")
        return []
    if jobs <= 1 or len(names) <= 1:
        results = []
        for name in names:
            if say is not None:
                say(f"  {name:<17} {GROUPS[name].what} ...")
            results.append(run_group(name))
            if say is not None:
                say(results[-1].line())
        return results
    import multiprocessing

    from ._process import die_with_parent

    if say is not None:
        for name in names:
            say(f"  {name:<17} {GROUPS[name].what}")
        say(f"  ({min(jobs, len(names))} at a time, a process each; each line below as one ends)")
    done: dict[str, GroupResult] = {}
    context = multiprocessing.get_context("spawn")  # no forked numba or OpenMP state
    # the workers die with this process (SIGTERM, Ctrl-C, a kill) instead of compiling on
    pool = context.Pool(min(jobs, len(names)), die_with_parent, (os.getpid(),))
    try:
        for result in pool.imap_unordered(run_group, names):
            done[result.name] = result
            if say is not None:
                say(result.line())
    finally:
        pool.terminate()
        pool.join()
    return [done[name] for name in names]


def expected_seconds(names: Iterable[str], jobs: int = 1) -> float:
    """About how long compiling ``names`` takes on 2 cores, ``jobs`` at a time [s]."""
    seconds = sorted((GROUPS[n].seconds for n in names), reverse=True)
    lanes = [0.0] * max(1, min(jobs, len(seconds) or 1))
    for value in seconds:  # longest first, each to the least loaded process
        lanes[lanes.index(min(lanes))] += value
    return max(lanes)
