"""Driving step rates: batched core, SB3 vec env, single gymnasium env, and highway-env beside us.

Setting (issue 6): N = 32 replayed vehicles, K = 8 observed neighbours, collision termination
and proximity shaping on, random actions, auto-reset of finished slots. Every row is timed
``--repeats`` times (interleaved with the other rows; the table shows the median) and measured
in this one run, so the ratios compare like with like on the same (noisy) machine.

    python benchmarks/bench_step.py            # full table
    python benchmarks/bench_step.py --quick    # a few seconds per row
    python benchmarks/bench_step.py --json out/bench_step.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from emdp_drive.envs import DrivingTask, EgoReplayEnv, _fused

from emdp_drive.shaping import CollisionTermination, ProximityCost, position_log_distance
from emdp_drive.synthetic import lane_change_log


@dataclass
class Row:
    name: str
    backend: str
    batch: int
    steps_per_s: float
    note: str = ""
    samples: list[float] | None = None


def benchmark_log():
    """33 vehicles on 3 lanes over 120 s: every ego sees 32 replayed vehicles."""
    return lane_change_log(num_lanes=3, vehicles_per_lane=11, duration=120.0, seed=0)


TERMS = dict(
    reward_terms=(position_log_distance(), ProximityCost()),
    terminations=(CollisionTermination(),),
)


def time_batched(log, batch: int, backend: str, seconds: float, threads: int = 1) -> float:
    task = DrivingTask(
        log, ego="all", num_slots=batch, seed=0, backend=backend, threads=threads, **TERMS
    )
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (batch, 2)).astype(np.float32) for _ in range(16)]
    task.reset()

    def one(k: int) -> None:
        _reward, terminated, truncated, _ = task.step(task.physical_action(actions[k % 16]))
        task.observe()
        task.reset(terminated | truncated)

    for k in range(5):  # compile and warm caches
        one(k)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for k in range(10):
            one(k)
        steps += 10
    return steps * batch / (time.perf_counter() - start)


def time_vec_env(log, batch: int, seconds: float) -> float:
    from emdp_drive.envs import EgoReplayVecEnv

    env = EgoReplayVecEnv(log, num_envs=batch, ego="all", seed=0, **TERMS)
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (batch, 2)).astype(np.float32) for _ in range(16)]
    env.reset()
    for k in range(5):
        env.step(actions[k])
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for k in range(10):
            env.step(actions[k])
        steps += 10
    return steps * batch / (time.perf_counter() - start)


def time_single(log, backend: str, seconds: float) -> float:
    env = EgoReplayEnv(log, ego="all", seed=0, backend=backend, **TERMS)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (256, 2)).astype(np.float32)
    env.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for k in range(100):
            _, _, terminated, truncated, _ = env.step(actions[k])
            if terminated or truncated:
                env.reset()
        steps += 100
    return steps / (time.perf_counter() - start)


def time_highway_env(seconds: float) -> float:
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers the envs)

    env = gym.make("highway-fast-v0")
    env.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds or steps < 20:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def rss_mib() -> float:
    """Current resident set size [MiB] (Linux /proc), else the peak."""
    try:
        with open("/proc/self/statm") as handle:
            return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:  # pragma: no cover
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def memory_check(log, total_steps: int) -> dict[str, float]:
    """Bytes of a loaded log against its arrays, and RSS growth over ``total_steps`` env-steps."""
    with tempfile.TemporaryDirectory() as folder:
        path = log.save(Path(folder) / "log.npz")
        before = rss_mib()
        from emdp_drive.log_replay import load_log

        loaded = load_log(path)
        after_load = rss_mib()
    arrays = sum(
        getattr(loaded, k).nbytes
        for k in ("x", "y", "heading", "speed", "length", "width", "valid")
    )
    batch = 1024
    task = DrivingTask(loaded, ego="all", num_slots=batch, seed=0, **TERMS)
    actions = np.random.default_rng(0).uniform(-1, 1, (batch, 2))
    task.reset()
    for _ in range(20):
        _, te, tr, _ = task.step(task.physical_action(actions))
        task.reset(te | tr)
    start_rss = rss_mib()
    for _ in range(max(1, total_steps // batch)):
        _r, te, tr, _ = task.step(task.physical_action(actions))
        task.observe()
        task.reset(te | tr)
    return {
        "log_array_mib": arrays / 2**20,
        "rss_growth_on_load_mib": after_load - before,
        "demonstrations_mib": (
            task.demos.unresponsive["x"].base.nbytes
            + task.demos.unresponsive["valid"].nbytes
            + task.demos.responsive.nbytes
        )
        / 2**20,
        "steps": float(max(1, total_steps // batch) * batch),
        "rss_growth_over_steps_mib": rss_mib() - start_rss,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="about 1 s per row")
    parser.add_argument("--json", type=Path, help="also write the results here")
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--no-highway", action="store_true", help="skip the highway-env row")
    parser.add_argument("--repeats", type=int, default=3, help="timings per row (median shown)")
    args = parser.parse_args(argv)
    seconds = 1.0 if args.quick else 2.0
    repeats = 1 if args.quick else args.repeats
    log = benchmark_log()
    backends = ["numpy"] + (["numba"] if _fused.AVAILABLE else [])
    runs = [("numpy", 1)]
    if _fused.AVAILABLE:
        runs += [("numba", 1)] + ([("numba", _fused.threads())] if _fused.threads() > 1 else [])
    # (name, backend, B, timer, note); every timer runs once per repeat, interleaved, so that a
    # busy spell of the machine spreads over all rows; the table gives each row's median
    plan = [
        (
            "DrivingTask.step (batched core)",
            backend,
            args.batch,
            lambda b=backend, t=threads: time_batched(log, args.batch, b, seconds, t),
            f"{threads} thread{'s' if threads > 1 else ''}",
        )
        for backend, threads in runs
    ]
    plan.append(
        (
            "EgoReplayVecEnv.step (SB3 VecEnv)",
            backends[-1],
            args.batch,
            lambda: time_vec_env(log, args.batch, seconds),
            "1 thread (default)",
        )
    )
    plan += [
        (
            "EgoReplayEnv.step (gymnasium, B=1)",
            backend,
            1,
            lambda b=backend: time_single(log, b, seconds),
            "",
        )
        for backend in backends
    ]
    samples: list[list[float]] = [[] for _ in plan]
    for _ in range(repeats):
        for k, (*_, timer, _note) in enumerate(plan):
            samples[k].append(timer())
    rows = [
        Row(name, backend, batch, float(np.median(values)), note, values)
        for (name, backend, batch, _, note), values in zip(plan, samples, strict=True)
    ]
    if not args.no_highway:
        rows.append(
            Row(
                "highway-env highway-fast-v0 env.step",
                "-",
                1,
                time_highway_env(seconds * 2),
                "their ego + IDM traffic",
            )
        )
    memory = memory_check(log, 10**5 if args.quick else 10**6)

    highway = next((r.steps_per_s for r in rows if r.name.startswith("highway")), None)
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {sys.version.split()[0]}, numba {'yes' if _fused.AVAILABLE else 'no'}"
    )
    print(
        "setting: 32 replayed vehicles, K = 8 neighbours, collision + proximity terms, random actions\n"
    )
    print(
        f"| {'what':<38} | {'backend':<7} | {'B':>5} | {'env-steps/s':>12} | {'x highway-env':>13} | note"
    )
    print(f"|{'-' * 40}|{'-' * 9}|{'-' * 7}|{'-' * 14}|{'-' * 15}|------")
    for row in rows:
        ratio = f"{row.steps_per_s / highway:,.0f}x" if highway else "-"
        print(
            f"| {row.name:<38} | {row.backend:<7} | {row.batch:>5} | {row.steps_per_s:>12,.0f} | {ratio:>13} | {row.note}"
        )
    print(
        f"\nmemory: log arrays {memory['log_array_mib']:.1f} MiB (RSS +{memory['rss_growth_on_load_mib']:.1f} MiB on load); "
        f"demonstrations {memory['demonstrations_mib']:.1f} MiB; RSS growth over {memory['steps']:.0f} env-steps: "
        f"{memory['rss_growth_over_steps_mib']:+.1f} MiB"
    )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        payload = {
            "date": time.strftime("%Y-%m-%d"),
            "machine": {
                "arch": platform.machine(),
                "cores": os.cpu_count(),
                "python": sys.version.split()[0],
            },
            "rows": [asdict(row) for row in rows],
            "memory": memory,
        }
        tmp = args.json.with_suffix(".tmp")
        tmp.write_text(json.dumps(payload, indent=2))
        tmp.replace(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
