"""What one slot's scan of the replay touches: rows of cells, vehicles visited, records read.

Runs the compiled task of ``bench_step.py --sweep`` (and the city log with ``--city``) for a
few steps, then replays every slot's next scan once more in plain Python on arrays that count
their reads (``emdp_drive.envs.profiling.scan_counts``): rows of cells of the spatial index
looked up, vehicles visited, replay records read (the hint, the near tests; distinct vehicles
per slot) and the K nearest found. The compiled scan runs the same code, so these are its
counts; the timings are in ``bench_step.py``.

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
from dataclasses import asdict
from functools import partial
from pathlib import Path

import numpy as np

if __package__:  # imported as benchmarks.scan_counts (tests/test_scan_counts.py)
    from .bench_step import POLICIES, TERMS, sweep_log, time_batched
else:  # run as a script: Python puts this folder first on sys.path
    from bench_step import POLICIES, TERMS, sweep_log, time_batched

from emdp_drive.envs import DrivingTask, profiling


def counts(task: DrivingTask, slots: int, steps: int, seed: int = 0) -> dict[str, float]:
    """Mean per-slot counts of the next scan of ``slots`` slots after ``steps`` steps
    (``emdp_drive.envs.profiling.scan_counts``)."""
    return asdict(profiling.scan_counts(task, slots, steps, seed))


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
    egos = np.flatnonzero((task.demos.offset == 0) & (task.demos.lengths > LOCALITY_START + 200))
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
            f"| {name} | {task.demos.unresponsive['valid'].shape[-1] - 1:,} | {out['strips']:.1f} | "
            f"{out['visited']:.1f} | {out['records']:.1f} | {out['candidates']:.1f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
