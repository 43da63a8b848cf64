"""What one slot's scan of the replay touches: rows of cells, vehicles visited, records read.

Runs the compiled task of ``bench_step.py --sweep`` (and the city log with ``--city``) for a
few steps, then replays every slot's next scan (``_fused._scan_vehicles``) once more in plain
Python on arrays that count their reads: rows of cells looked up (``index_bounds`` reads / 2),
vehicles visited (``index_column`` reads), replay records read (``replay``: the hint, the near
tests; distinct (column, channel group) pairs per slot) and candidates ranked. The compiled
scan runs the same code, so these are its counts; the timings are in ``bench_step.py``.

    python benchmarks/scan_counts.py                       # N = 33, 511, 2,052
    python benchmarks/scan_counts.py --city out/city.npz   # and the SUMO city
    python benchmarks/scan_counts.py --latency              # random record reads by replay size
    python benchmarks/scan_counts.py --components --city out/city.npz   # parts switched off
    python benchmarks/scan_counts.py --components --policy expert   # egos tracking the log
    python benchmarks/scan_counts.py --locality --sizes 32,2048   # memory against compute

``--components`` times the compiled step (as ``bench_step.py --sweep``: B = 1024, serial,
random actions, masked reset) with parts of the work switched off one at a time: proximity,
collision, the leader group, the lane group, the K nearest, all of them.

``--locality`` times the same step with its slots' starts pinned, to split the time a step
waits for memory from the time it computes: "random starts" is the benchmark; "one logged
time" starts every slot at the same time of the log (on egos logged from the first step), so
all slots read the same index row and replay row, which stay in cache; "one state" starts
them all on the same ego too. The per-slot work is of the same kind in the three; the memory
traffic is not.
"""

from __future__ import annotations

import argparse
import math
import time
from functools import partial
from pathlib import Path

import numpy as np

if __package__:  # imported as benchmarks.scan_counts (tests/test_scan_counts.py)
    from .bench_step import POLICIES, TERMS, sweep_log, time_batched
else:  # run as a script: Python puts this folder first on sys.path
    from bench_step import POLICIES, TERMS, sweep_log, time_batched

from emdp_drive.envs import DrivingTask, _fused


class Counted(np.ndarray):
    """An array that counts its scalar reads (``reads``) and the distinct leading index
    tuples it was read at (``lines``: the records or cells touched)."""

    def __array_finalize__(self, obj):
        self.reads = 0
        self.lines = set()
        self.key = 3

    def __getitem__(self, item):
        if isinstance(item, tuple) and all(isinstance(i, int | np.integer) for i in item):
            self.reads += 1
            self.lines.add(tuple(int(i) for i in item[: self.key]))
            return np.ndarray.__getitem__(self.view(np.ndarray), item)
        if isinstance(item, int | np.integer):
            self.reads += 1
            self.lines.add(int(item) // 16)  # int32 cell bounds: 16 to a 64-byte line
            return np.ndarray.__getitem__(self.view(np.ndarray), item)
        return np.ndarray.__getitem__(self, item)


def counts(task: DrivingTask, slots: int, steps: int, seed: int = 0) -> dict[str, float]:
    """Mean per-slot counts of the next scan of ``slots`` slots after ``steps`` steps."""
    rng = np.random.default_rng(seed)
    task.reset()
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (task.num_slots, 2))
        _r, terminated, truncated, _ = task.step(task.physical_action(actions))
        task.reset(terminated | truncated)
    scene, sim = task.compiled.scene, task.sim
    terms = scene.terms
    scan = _fused._scan_vehicles.py_func
    totals = {"strips": 0.0, "visited": 0.0, "records": 0.0, "candidates": 0.0}
    # the helpers handed a counting array run in Python too (numba takes no ndarray subclass)
    jitted = {name: getattr(_fused, name) for name in ("_leader_pair", "_strip_cells")}
    for name, helper in jitted.items():
        setattr(_fused, name, helper.py_func)
    for b in range(min(slots, task.num_slots)):
        e, t = int(sim.episode[b]), int(sim.step_index[b])
        row, col, own = int(scene.source[e]), int(scene.offset[e] + t), int(scene.self_index[e])
        ego = sim.responsive
        replay = scene.replay.view(Counted)
        bounds = scene.index_bounds.view(Counted)
        column = scene.index_column.view(Counted)
        scratch = np.zeros_like(scene.scratch_dist[:1])
        lane_index = (scene.lane_grid, scene.lane_cells) if hasattr(scene, "lane_grid") else ()
        offset, _segment, band = _fused._lane_context(
            b, ego, terms, scene.lanes, scene.lane_count, int(scene.episode_road[e]), *lane_index
        )  # fmt: skip
        near = scene.near_index.copy()
        heading = float(ego[b, 2])
        scan(
            b, float(ego[b, 0]), float(ego[b, 1]), math.cos(heading), math.sin(heading),
            float(task._ego_size[e, 0]), float(task._ego_size[e, 1]), float(ego[b, 3]), replay,
            scene.replay_valid, terms, near, scratch, np.zeros_like(scratch, np.int64),
            np.zeros((1, 16)), row, col, own, terms[_fused.Term.PROX_ON] > 0.5, offset, band,
            scene.index_grid, scene.index_shape, bounds, column, scene.index_position,
        )  # fmt: skip
        indexed = terms[_fused.Term.INDEX_ON] > 0.5
        totals["strips"] += bounds.reads / 2 if indexed else 1
        totals["visited"] += column.reads if indexed else scene.replay.shape[2]
        totals["records"] += len(replay.lines)
        totals["candidates"] += float((near[b] >= 0).sum())
    for name, helper in jitted.items():
        setattr(_fused, name, helper)
    count = min(slots, task.num_slots)
    return {key: value / count for key, value in totals.items()}


def _read_records(replay, rows, columns, rounds):
    """Sum of channel 0 of ``rows.size`` x ``columns.shape[1]`` scattered records of
    ``replay`` [T, N, 8], ``rounds`` times: independent reads, as a scan's 8-9 records are."""
    total = 0.0
    for _ in range(rounds):
        for i in range(rows.shape[0]):
            for j in range(columns.shape[1]):
                total += replay[rows[i], columns[i, j], 0]
    return total


def _chase_records(flat, start, count):
    """Follow ``count`` links of ``flat`` [R, 8] (channel 1: the next record): every read waits
    for the one before, as the index's reads (grid, bounds, positions, records) wait in turn."""
    r = start
    for _ in range(count):
        r = np.int64(flat[r, 1])
    return r


def record_latency(steps: int, num: int, seed: int = 0) -> float:
    """ns per read of a random 64-byte record of a [steps, num, 8] float64 replay: (9 per slot
    for 1,024 slots each at its own random step, independent; in a chain of dependent reads)."""
    import time

    import numba

    read = numba.njit(cache=False)(_read_records)
    rng = np.random.default_rng(seed)
    replay = rng.random((steps, num, 8))
    rounds = 20
    best = math.inf
    for _ in range(3):
        rows = rng.integers(0, steps, 1024 * rounds)
        columns = rng.integers(0, num, (1024 * rounds, 9))
        read(replay, rows[:8], columns[:8], 1)  # compile
        start = time.perf_counter()
        read(replay, rows, columns, 1)
        best = min(best, (time.perf_counter() - start) / columns.size * 1e9)
    chase = numba.njit(cache=False)(_chase_records)
    flat = replay.reshape(-1, 8)
    flat[:, 1] = np.roll(order := rng.permutation(flat.shape[0]), -1)[np.argsort(order)]
    chase(flat, 0, 10)  # compile
    chained, r = math.inf, np.int64(0)
    for _ in range(10):  # the best of 10 short chains: a busy machine takes the core away
        start = time.perf_counter()
        r = chase(flat, r, 20_000)
        chained = min(chained, (time.perf_counter() - start) / 20_000 * 1e9)
    return best, chained


def component_configs() -> dict[str, dict]:
    """The task keywords of each ``--components`` row."""
    from emdp_drive.observation import ObservationConfig
    from emdp_drive.shaping import CollisionTermination, ProximityCost, position_log_distance

    log_only = (position_log_distance(),)
    no_neighbours = ObservationConfig(num_neighbors=0, leader_features=False)
    return {
        "everything (bench_step --sweep)": dict(TERMS),
        "no proximity": dict(reward_terms=log_only, terminations=(CollisionTermination(),)),
        "no collision": dict(reward_terms=(*log_only, ProximityCost()), terminations=()),
        "no leader group": dict(TERMS, observation=ObservationConfig(leader_features=False)),
        "no lane group": dict(TERMS, observation=ObservationConfig(lane_features=False)),
        "no leader group, K = 0": dict(TERMS, observation=no_neighbours),
        "none of them": dict(
            reward_terms=log_only,
            terminations=(),
            observation=ObservationConfig(
                num_neighbors=0, leader_features=False, lane_features=False
            ),
        ),
    }


def time_task(log, seconds: float, policy: str = "random", **kwargs) -> float:
    """env-steps/s of the serial compiled step of ``bench_step.time_batched`` (B = 1024) with
    the task keywords ``kwargs`` under ``policy``."""
    return time_batched(log, 1024, "numba", seconds, policy=policy, task_keywords=kwargs)


LOCALITY_START = 300
"""The logged step [0.1 s] at which ``--locality`` pins its slots' starts."""


def time_locality(log, seconds: float, mode: str) -> float:
    """env-steps/s of the ``time_task`` step (all parts on) with starts pinned by ``mode``:
    "random starts", "one logged time" or "one state" (see the module's docstring)."""
    task = DrivingTask(log, ego="all", num_slots=1024, seed=0, backend="numba", **TERMS)
    rng = np.random.default_rng(0)
    actions = [task.physical_action(rng.uniform(-1, 1, (1024, 2))) for _ in range(16)]
    # egos on the road from the log's first step and long after the pinned start
    egos = np.flatnonzero(
        (task.compiled.scene.offset == 0) & (task.demos.lengths > LOCALITY_START + 200)
    )
    if egos.size == 0:
        raise SystemExit("scan_counts.py --locality: no ego logged over steps 0-500")

    def pinned(count: int) -> dict:
        if mode == "random starts":
            return {}
        episode = rng.choice(egos, count) if mode == "one logged time" else np.full(count, egos[0])
        return {"episode": episode, "start": np.full(count, LOCALITY_START)}

    def one(k: int) -> None:
        _reward, terminated, truncated, _ = task.step(actions[k % 16])
        task.observe()
        done = terminated | truncated
        if done.any():
            task.reset(done, **pinned(int(done.sum())))

    task.reset(**pinned(task.num_slots))
    for k in range(5):  # compile and warm
        one(k)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        one(steps)
        steps += 1
    return steps * task.num_slots / (time.perf_counter() - start)


def best_of_two(title: str, logs: dict, timers: dict) -> None:
    """Print a table of env-steps/s, one row per ``timers`` entry (a function of (log,
    seconds)), one column per log: the better of two 1 s timings, interleaved."""
    rates: dict[str, dict[str, float]] = {name: {} for name in timers}
    for _ in range(2):
        for name, timer in timers.items():
            for key, log in logs.items():
                rates[name][key] = max(rates[name].get(key, 0.0), timer(log, 1.0))
    print(f"| {title} | " + " | ".join(logs) + " |")
    print("|---|" + "---:|" * len(logs))
    for name, row in rates.items():
        print(f"| {name} | " + " | ".join(f"{row[key] / 1e6:.2f} M" for key in logs) + " |")
    print()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sizes", default="32,512,2048", help="nominal N of the sweep logs")
    parser.add_argument("--city", type=Path, help="also a saved city log (bench_city.py)")
    parser.add_argument("--slots", type=int, default=200, help="slots counted per log")
    parser.add_argument(
        "--latency", action="store_true", help="also time random record reads by replay size"
    )
    parser.add_argument(
        "--components", action="store_true", help="time the step with parts switched off"
    )
    parser.add_argument(
        "--locality", action="store_true", help="time the step with its slots' starts pinned"
    )
    parser.add_argument(
        "--policy",
        choices=POLICIES,
        default="random",
        help="--components: random actions (the benchmark's) or egos tracking the expert "
        "(bench_step --policy expert)",
    )
    args = parser.parse_args(argv)
    if args.latency:
        print(
            "| replay [T, N, 8] float64 | size | ns per random record read, independent "
            "| one waiting for the other |"
        )
        print("|---|---:|---:|---:|")
        for steps, num in ((1201, 34), (1201, 512), (1201, 2053), (301, 2670)):
            size = steps * num * 64 / 2**20
            free, chained = record_latency(steps, num)
            print(f"| [{steps}, {num}, 8] | {size:.1f} MiB | {free:.1f} | {chained:.1f} |")
        print()
    logs = {f"sweep N = {size}": sweep_log(int(size)) for size in args.sizes.split(",")}
    if args.city is not None:
        from emdp_drive.log_replay import load_log

        logs["city"] = load_log(args.city)
    if args.components:
        configs = component_configs()
        best_of_two(
            f"switched off ({args.policy} actions)",
            logs,
            {name: partial(time_task, policy=args.policy, **kw) for name, kw in configs.items()},
        )
    if args.locality:
        modes = ("random starts", "one logged time", "one state")
        best_of_two(
            "slots start at", logs, {mode: partial(time_locality, mode=mode) for mode in modes}
        )
    print(
        "| log | N replayed | rows of cells per scan | vehicles visited | replay records read "
        "| K nearest found |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for name, log in logs.items():
        task = DrivingTask(log, ego="all", num_slots=1024, seed=0, backend="numba", **TERMS)
        out = counts(task, args.slots, steps=20)
        print(
            f"| {name} | {task.compiled.replay.shape[2] - 1:,} | {out['strips']:.1f} | "
            f"{out['visited']:.1f} | {out['records']:.1f} | {out['candidates']:.1f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
