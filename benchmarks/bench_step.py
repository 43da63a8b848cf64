"""Driving step rates: batched core, SB3 vec env, single gymnasium env, and highway-env beside us.

Setting: N = 32 replayed vehicles, K = 8 observed neighbours, collision termination and
proximity shaping on, auto-reset of finished slots; the egos track the logged expert plus
N(0, 0.1) noise (a trained policy's regime; the tracking is NumPy work of the benchmark and is
not timed), with uniformly random actions as a second row of the batched core. Every row is timed
``--repeats`` times (interleaved with the other rows; the table shows the median) and measured
in this one run, so the ratios compare like with like on the same (noisy) machine.

    python benchmarks/bench_step.py            # full table
    python benchmarks/bench_step.py --quick    # a few seconds per row
    python benchmarks/bench_step.py --json out/bench_step.json
    python benchmarks/bench_step.py --sweep    # the compiled step at N = 32 ... 2,048 (issue 17)
    python benchmarks/bench_step.py --sweep --lanes 3   # N grows, the neighbourhood does not
    python benchmarks/bench_step.py --sweep --threads 2 --compete   # 2 threads, a core taken
    python benchmarks/bench_step.py --sweep --city out/city.npz    # and the SUMO city's row
    python benchmarks/bench_step.py --sweep --policy expert,random  # and random egos beside

``--sweep`` times the serial compiled step (and ``--threads`` threads beside it) on
``synthetic.lane_change_log`` roads of 3 to 12 lanes, with highway-env in the same run as the
ratio; each log is built once and its task set-up (the spatial index) is timed as well.
Egos that track the logged expert (``--policy expert``, the default) stay on the road among
their neighbours; random actions (``--policy random``) soon take them off it, where a scan finds
little, and flatter the step by 1.3-1.8x.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from _files import atomic_write_bytes  # beside this script

# public names only (tests/test_benchmark_imports.py); emdp_drive.envs.profiling is imported
# where it is used, so ab_pair.py's workers, which import this file's timing loops, also run
# over checkouts from before it
from emdp_drive.envs import DrivingTask, EgoReplayEnv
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


SWEEP = {32: (3, 11), 128: (4, 32), 512: (8, 64), 2048: (12, 171)}
"""Nominal N -> (lanes, vehicles per lane) of ``lane_change_log``: 45 m between vehicles in a
lane, so traffic density stays that of the benchmark log and the road grows (10.8 km at 2,048)."""


def sweep_log(size: int, duration: float = 120.0, lanes: int | None = None):
    """The sweep's log for nominal N ``size``, ``duration`` [s] long at 0.1 s. ``lanes`` fixes
    the lane count instead (the road only grows in length, so every ego's neighbourhood stays
    that of the ``lanes``-lane road and only N grows)."""
    if lanes is not None:
        return lane_change_log(
            num_lanes=lanes, vehicles_per_lane=-(-(size + 1) // lanes), duration=duration, seed=0
        )
    lanes, per_lane = SWEEP[size]
    return lane_change_log(num_lanes=lanes, vehicles_per_lane=per_lane, duration=duration, seed=0)


TERMS = dict(
    reward_terms=(position_log_distance(), ProximityCost()),
    terminations=(CollisionTermination(),),
)


CLOCK = time.perf_counter
"""The clock the step timings read (:func:`timed_steps`, :func:`timed_tracking`): wall time.
``ab_pair.py --clock cpu`` sets ``time.thread_time``, the CPU time of the timing thread, so the
spells in which a loaded machine runs another process instead are not counted."""


def timed_steps(task: DrivingTask, actions: list[np.ndarray], seconds: float) -> float:
    """env-steps/s of ``task`` over about ``seconds`` [s] of the benchmark's loop: scale the
    next of the normalised ``actions`` [B, 2], step, observe, reset the finished slots (after
    5 loops that compile and warm the caches)."""

    def one(k: int) -> None:
        physical = task.physical_action(actions[k % len(actions)])
        _reward, terminated, truncated, _ = task.step(physical)
        task.observe()
        task.reset(terminated | truncated)

    task.reset()
    for k in range(5):
        one(k)
    clock = CLOCK
    steps, start = 0, clock()
    while clock() - start < seconds:
        for k in range(10):
            one(k)
        steps += 10
    return steps * task.num_slots / (clock() - start)


TRACKING_NOISE = 0.1
"""Standard deviation of the Gaussian noise [normalised action units] that ``--policy expert``
adds to the closed-loop expert action (a policy that drives like the expert, not exactly)."""


def tracking_actions(task: DrivingTask, rng: np.random.Generator) -> np.ndarray:
    """``[B, 2]`` normalised actions that track the logged expert from the simulated state
    (``DrivingTask.expert_action``) plus Gaussian noise of :data:`TRACKING_NOISE`, clipped to
    [-1, 1]: the egos of a trained policy, on the road among their logged neighbours."""
    noise = rng.normal(0.0, TRACKING_NOISE, (task.num_slots, 2))
    return np.clip(task.expert_action() + noise, -1.0, 1.0).astype(np.float32)


def timed_tracking(task: DrivingTask, seconds: float, seed: int = 0) -> float:
    """env-steps/s of :func:`timed_steps`' loop (scale, step, observe, masked reset) on
    :func:`tracking_actions`, over about ``seconds`` [s] of timed loops. The expert's tracking
    is NumPy work of the benchmark, not of the step, so it is left out of the time."""
    rng = np.random.default_rng(seed)
    task.reset()
    clock = CLOCK
    elapsed, steps = 0.0, 0
    while steps < 5 or elapsed < seconds:  # the first 5 compile and warm the caches
        physical = task.physical_action(tracking_actions(task, rng))
        start = clock()
        _reward, terminated, truncated, _ = task.step(physical)
        task.observe()
        task.reset(terminated | truncated)
        if steps >= 5:
            elapsed += clock() - start
        steps += 1
    return (steps - 5) * task.num_slots / elapsed


POLICIES = ("expert", "random")
"""The benchmarks' action regimes (``--policy``): :func:`tracking_actions`' egos that track the
logged expert (the default), or uniformly random actions."""


def timed_policy(
    task: DrivingTask, actions: list[np.ndarray], seconds: float, policy: str = "expert"
) -> float:
    """env-steps/s of ``task`` under ``policy``: :func:`timed_steps` on ``actions`` ("random")
    or :func:`timed_tracking` ("expert", which ignores ``actions``)."""
    if policy == "expert":
        return timed_tracking(task, seconds)
    return timed_steps(task, actions, seconds)


def time_batched(
    log, batch: int, backend: str, seconds: float, threads: int = 1, policy: str = "expert",
    task_keywords: dict | None = None,
) -> float:  # fmt: skip
    """env-steps/s of the task over ``log`` with ``batch`` slots (terms and observation from
    ``task_keywords``, default :data:`TERMS`) under ``policy`` (:func:`timed_policy`)."""
    keywords = TERMS if task_keywords is None else task_keywords
    task = DrivingTask(
        log, ego="all", num_slots=batch, seed=0, backend=backend, threads=threads, **keywords
    )
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (batch, 2)).astype(np.float32) for _ in range(16)]
    return timed_policy(task, actions, seconds, policy)


def time_vec_env(log, batch: int, seconds: float) -> float:
    """env-steps/s of ``EgoReplayVecEnv.step`` (SB3's VecEnv) whose egos track the expert
    (:func:`tracking_actions` on its task, outside the timed part)."""
    from emdp_drive.envs import EgoReplayVecEnv

    env = EgoReplayVecEnv(log, num_envs=batch, ego="all", seed=0, **TERMS)
    rng = np.random.default_rng(0)
    env.reset()
    clock = CLOCK
    elapsed, steps = 0.0, 0
    while steps < 5 or elapsed < seconds:  # the first 5 warm the caches
        actions = tracking_actions(env.task, rng)
        start = clock()
        env.step(actions)
        if steps >= 5:
            elapsed += clock() - start
        steps += 1
    return (steps - 5) * batch / elapsed


def time_single(log, backend: str, seconds: float) -> float:
    """env-steps/s of one gymnasium ``EgoReplayEnv`` whose ego tracks the expert (outside the
    timed part), reset when its episode ends."""
    env = EgoReplayEnv(log, ego="all", seed=0, backend=backend, **TERMS)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    clock = CLOCK
    elapsed, steps = 0.0, 0
    while steps < 5 or elapsed < seconds:
        action = tracking_actions(env.task, rng)[0]
        start = clock()
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
        if steps >= 5:
            elapsed += clock() - start
        steps += 1
    return (steps - 5) / elapsed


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
    from emdp_drive.log_replay import packed_replay

    replay = packed_replay(task.demos)  # the [S, T, N, 8] block the replayed fields view
    assert replay is not None
    return {
        "log_array_mib": arrays / 2**20,
        "rss_growth_on_load_mib": after_load - before,
        "demonstrations_mib": (
            replay.nbytes + task.demos.unresponsive["valid"].nbytes + task.demos.responsive.nbytes
        )
        / 2**20,
        "steps": float(max(1, total_steps // batch) * batch),
        "rss_growth_over_steps_mib": rss_mib() - start_rss,
    }


def index_stats(log) -> dict[str, float]:
    """Set-up time of a compiled task [s] and its spatial index
    (``emdp_drive.envs.profiling.spatial_index_stats``): build time [s], memory [MiB] against
    the log arrays' [MiB]; index fields NaN where the task scans the replay whole (fewer than
    32 columns)."""
    from emdp_drive.envs.profiling import spatial_index_stats

    start = time.perf_counter()
    task = DrivingTask(log, ego="all", num_slots=1024, seed=0, backend="numba", **TERMS)
    setup = time.perf_counter() - start
    arrays = sum(
        getattr(log, k).nbytes for k in ("x", "y", "heading", "speed", "length", "width", "valid")
    )
    out = {
        "replayed": float(task.demos.unresponsive["valid"].shape[-1] - 1),
        "vehicle_steps": float(log.valid.sum()),
        "setup_s": setup,
        "log_mib": arrays / 2**20,
        "index_mib": math.nan,
        "index_build_s": math.nan,
    }
    index = spatial_index_stats(task)
    if index is not None:
        out["index_build_s"] = index.build_s
        out["index_mib"] = index.mib
    return out


POLICY_NAMES = {
    "random": "uniformly random",
    "expert": f"the expert tracked plus N(0, {TRACKING_NOISE}) noise",
}


def run_sweep(args) -> int:
    """The N sweep of issue 17: serial (and threaded) compiled step against highway-env."""
    seconds = 1.0 if args.quick else 2.0
    repeats = 1 if args.quick else args.repeats
    sizes: list[int | str] = [int(size) for size in args.sizes.split(",")]
    logs = {size: sweep_log(int(size), args.duration, args.lanes) for size in sizes}
    if args.city is not None:  # the city scale row (sources/sumo_city.py, 2,670 vehicles)
        from emdp_drive.log_replay import load_log

        sizes.append("city")
        logs["city"] = load_log(args.city)
    threads = [1] + ([args.threads] if args.threads > 1 else [])
    policies = args.policy.split(",")
    if not set(policies) <= set(POLICIES):
        raise SystemExit(f"bench_step.py: --policy takes random and/or expert, got {args.policy!r}")
    plan = [(size, count, policy) for size in sizes for count in threads for policy in policies]
    samples: dict[tuple[int | str, int, str], list[float]] = {key: [] for key in plan}
    # --compete: a CPU-bound process beside us the whole time (another job holding a core)
    rival = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.compete else None
    try:
        for _ in range(repeats):  # interleaved, so a busy spell spreads over every row
            for size, count, policy in plan:
                samples[size, count, policy].append(
                    time_batched(logs[size], args.batch, "numba", seconds, count, policy)
                )
    finally:
        if rival is not None:
            rival.kill()
            rival.wait()
    highway = math.nan if args.no_highway else time_highway_env(seconds * 2)
    stats = {size: index_stats(logs[size]) for size in sizes}
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {sys.version.split()[0]}; "
        f"B = {args.batch}, K = 8, collision + proximity, default observation; actions: "
        + ", ".join(POLICY_NAMES[policy] for policy in policies)
        + ("; a CPU-bound process competing" if args.compete else "")
    )
    print(f"highway-env highway-fast-v0 env.step: {highway:,.0f} steps/s\n")
    print(
        "| N replayed | threads | actions | env-steps/s (median) | all timings | x highway-env "
        "| task set-up [s] | index [MiB] | log [MiB] | index build [s per 10^6 vehicle-steps] |"
    )
    print("|---:|---:|---|---:|---|---:|---:|---:|---:|---:|")
    rows = []
    for size, count, policy in plan:
        values = samples[size, count, policy]
        rate = float(np.median(values))
        stat = stats[size]
        per_million = stat["index_build_s"] / stat["vehicle_steps"] * 1e6
        print(
            f"| {stat['replayed']:,.0f} | {count} | {policy} | {rate:,.0f} | "
            f"{', '.join(f'{v / 1e6:.2f} M' for v in values)} | {rate / highway:,.0f}x | "
            f"{stat['setup_s']:.2f} | {stat['index_mib']:.1f} | {stat['log_mib']:.1f} | "
            f"{per_million:.3f} |"
        )
        rows.append(
            {
                "size": size,
                "threads": count,
                "policy": policy,
                "steps_per_s": rate,
                "samples": values,
            }
        )
    if args.json:
        payload = {
            "date": time.strftime("%Y-%m-%d"),
            "machine": {"arch": platform.machine(), "cores": os.cpu_count()},
            "batch": args.batch,
            "compete": args.compete,
            "duration_s": args.duration,
            "highway_env_steps_per_s": highway,
            "rows": rows,
            "index": {str(size): stat for size, stat in stats.items()},
        }
        write_json(args.json, payload)
    return 0


def write_json(path: Path, payload: dict) -> None:
    atomic_write_bytes(path, json.dumps(payload, indent=2).encode())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="about 1 s per row")
    parser.add_argument("--json", type=Path, help="also write the results here")
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--no-highway", action="store_true", help="skip the highway-env row")
    parser.add_argument("--repeats", type=int, default=3, help="timings per row (median shown)")
    parser.add_argument("--sweep", action="store_true", help="the N sweep (issue 17) instead")
    parser.add_argument("--sizes", default="32,128,512,2048", help="--sweep: nominal N values")
    parser.add_argument(
        "--lanes",
        type=int,
        default=None,
        help="--sweep: this many lanes at every N (the road grows only in length, so the "
        "neighbourhood stays fixed); default: 3 to 12 lanes as SWEEP",
    )
    parser.add_argument("--threads", type=int, default=1, help="--sweep: also time this many")
    parser.add_argument(
        "--compete", action="store_true", help="--sweep: with a CPU-bound process running beside"
    )
    parser.add_argument(
        "--duration", type=float, default=120.0, help="--sweep: length of the logs [s]"
    )
    parser.add_argument(
        "--city", type=Path, help="--sweep: also a saved city log (bench_city.py --log) as a row"
    )
    parser.add_argument(
        "--policy",
        default="expert",
        help="--sweep: the actions, 'expert' (the default: the logged expert tracked, plus "
        "noise; its NumPy tracking is not timed), 'random' (uniform) or both: expert,random",
    )
    args = parser.parse_args(argv)
    if args.sweep:
        return run_sweep(args)
    seconds = 1.0 if args.quick else 2.0
    repeats = 1 if args.quick else args.repeats
    from emdp_drive.envs.profiling import compiled_available, compiled_threads

    log = benchmark_log()
    compiled, cores = compiled_available(), compiled_threads()
    backends = ["numpy"] + (["numba"] if compiled else [])
    runs = [("numpy", 1)]
    if compiled:
        runs += [("numba", 1)] + ([("numba", cores)] if cores > 1 else [])
    # (name, backend, B, timer, note); every timer runs once per repeat, interleaved, so that a
    # busy spell of the machine spreads over all rows; the table gives each row's median
    plan = [
        (
            "DrivingTask.step (batched core)",
            backend,
            args.batch,
            lambda b=backend, t=threads, p=policy: time_batched(log, args.batch, b, seconds, t, p),
            f"{threads} thread{'s' if threads > 1 else ''}"
            + ("" if policy == "expert" else ", random actions"),
        )
        for policy in ("expert", "random")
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
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {sys.version.split()[0]}, numba {'yes' if compiled else 'no'}"
    )
    print(
        "setting: 32 replayed vehicles, K = 8 neighbours, collision + proximity terms; egos track "
        f"the expert plus N(0, {TRACKING_NOISE}) noise unless the row says random actions\n"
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
        write_json(args.json, payload)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
