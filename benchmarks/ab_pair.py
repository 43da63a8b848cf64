"""A/B of the compiled step: this checkout's emdp_drive against another's, in alternating turns.

On a shared, noisy machine two benchmark runs minutes apart differ by more than a few percent
of code does. Here each checkout gets a worker process of its own that builds the task once
and keeps it (``bench_step.py --sweep``'s setting and timing loop, ``bench_step.timed_policy``:
B = 1024, K = 8, collision + proximity, serial, masked reset; by default egos that track the
logged expert plus noise, as a trained policy's do, ``--policy random`` for uniformly random
actions). The workers then time short turns in alternation (the order flips every round), so a
busy spell hits both. ``--null`` runs the other checkout against itself: the method's own
spread (memory placement differs between the two processes), to read the ratios against.
``--clock cpu`` times each turn in the CPU time of the worker's thread instead of wall time,
so on a loaded machine the spells another process holds the core are not counted (the
caches it evicts still are).

    python benchmarks/ab_pair.py --base ../base --cases 32,512,2048
    python benchmarks/ab_pair.py --base ../base --cases city --city out/city.npz
    python benchmarks/ab_pair.py --base ../base --cases 32 --rounds 20 --null
    python benchmarks/ab_pair.py --base ../base --cases 32,2048 --policy random   # random actions
    python benchmarks/ab_pair.py --base ../base --cases 32,2048 --rounds 12 --clock cpu

Why not both in one process (this script's first version, ``ab_inprocess.py``): numba's
dispatcher caches the type of an argument by a fingerprint of its contents, and two packages'
``Scene`` records with the same fields have the same fingerprint. The package whose task was
built second then went through numba's slow dispatch on every kernel call: 0.7 ms per step
against 0.02 ms. At B = 1024 that made it 2.3x slower at N = 32 and 1.3-1.4x slower at
N = 2,048. When the two checkouts' records differed, the bias vanished, so it showed only for
some branches.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np


def make(case: str, city: Path | None, scale: float = 1.0) -> tuple[Any, list[np.ndarray]]:
    """(task, 16 normalised actions) of ``bench_step.py --sweep`` for sweep size or "city",
    built by the importable emdp_drive (the worker's checkout); the actions are uniform in
    [-scale, scale] (1: the benchmark's; small: egos that keep near their lanes)."""
    from bench_step import TERMS, sweep_log

    from emdp_drive.envs import DrivingTask
    from emdp_drive.log_replay import load_log

    if case == "city":
        if city is None:
            raise SystemExit("ab_pair.py: case 'city' needs --city PATH (bench_city.py --log)")
        log = load_log(city)
    else:
        log = sweep_log(int(case))
    task = DrivingTask(log, ego="all", num_slots=1024, seed=0, backend="numba", **TERMS)
    rng = np.random.default_rng(0)
    return task, [rng.uniform(-scale, scale, (1024, 2)) for _ in range(16)]


def worker(
    case: str, city: Path | None, scale: float, policy: str = "expert", clock: str = "wall"
) -> int:
    """Build the task, say ``ready PATH``, then answer each ``SECONDS`` line with a rate (of
    ``bench_step.timed_policy``: with ``policy`` "expert" egos that track the logged expert,
    with "random" the random actions), timed by ``clock`` ("wall" or "cpu": the thread's CPU
    time, ``bench_step.CLOCK``)."""
    import time

    import bench_step
    from bench_step import timed_policy

    import emdp_drive

    if clock == "cpu":
        bench_step.CLOCK = time.thread_time

    task, actions = make(case, city, scale)
    timed_policy(task, actions, 0.2, policy)  # compile and warm
    print("ready", Path(emdp_drive.__file__).parent, flush=True)
    for line in sys.stdin:
        print(f"{timed_policy(task, actions, float(line), policy):.1f}", flush=True)
    return 0


class Worker:
    """A worker process over ``checkout``'s emdp_drive (first on its PYTHONPATH)."""

    def __init__(
        self, checkout: Path, case: str, city: Path | None, scale: float = 1.0,
        policy: str = "expert", clock: str = "wall",
    ) -> None:  # fmt: skip
        command = [sys.executable, __file__, "--worker", "--cases", case]
        command += ["--action-scale", str(scale), "--policy", policy, "--clock", clock]
        if city is not None:
            command += ["--city", str(city.resolve())]
        environ = {**os.environ, "PYTHONPATH": str(checkout)}
        self.process = subprocess.Popen(
            command, cwd=checkout, env=environ, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            text=True,
        )  # fmt: skip
        self.package = self._answer().removeprefix("ready ")

    def _answer(self) -> str:
        assert self.process.stdout is not None
        line = self.process.stdout.readline()
        if not line:
            raise SystemExit(f"ab_pair.py: the worker for {self.process.args} stopped")
        return line.strip()

    def time(self, seconds: float) -> float:
        assert self.process.stdin is not None
        self.process.stdin.write(f"{seconds}\n")
        self.process.stdin.flush()
        return float(self._answer())

    def close(self) -> None:
        assert self.process.stdin is not None
        self.process.stdin.close()
        self.process.wait()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--base", type=Path, help="the other checkout")
    parser.add_argument("--cases", default="32,512,2048", help="sweep sizes and/or 'city'")
    parser.add_argument("--city", type=Path, help="a saved city log for the 'city' case")
    parser.add_argument("--rounds", type=int, default=8, help="alternations per case")
    parser.add_argument("--seconds", type=float, default=0.5, help="per timing")
    parser.add_argument(
        "--action-scale",
        type=float,
        default=1.0,
        help="--policy random: actions uniform in [-S, S] (default 1, the benchmark's); e.g. 0.05 "
        "keeps the egos near their lanes",
    )
    parser.add_argument(
        "--policy",
        choices=("expert", "random"),
        default="expert",
        help="'expert' (default): egos that track the logged expert plus noise "
        "(bench_step.timed_tracking); 'random': uniformly random actions",
    )
    parser.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="'cpu': time each turn in the worker thread's CPU time (time.thread_time), which "
        "leaves out the spells a loaded machine gives the core to another process",
    )
    parser.add_argument("--null", action="store_true", help="the other checkout against itself")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        return worker(args.cases, args.city, args.action_scale, args.policy, args.clock)
    if args.base is None:
        parser.error("--base is required")
    here = Path(__file__).resolve().parent.parent
    base = args.base.resolve()
    new = base if args.null else here
    actions = (
        "the expert tracked plus noise"
        if args.policy == "expert"
        else f"uniform in +-{args.action_scale:g}"
    )
    clock = "CPU time" if args.clock == "cpu" else "wall time"
    print(
        f"A = {new}, B = {base}; {args.rounds} alternations of {args.seconds} s ({clock}); "
        f"actions {actions}"
    )
    print("| case | A env-steps/s (median, range) | B | A / B (median of pairs, range) |")
    print("|---|---:|---:|---:|")
    for case in args.cases.split(","):
        a = Worker(new, case, args.city, args.action_scale, args.policy, args.clock)
        b = Worker(base, case, args.city, args.action_scale, args.policy, args.clock)
        try:
            rates_a, rates_b = [], []
            for i in range(args.rounds):
                for side in (b, a) if i % 2 else (a, b):
                    (rates_a if side is a else rates_b).append(side.time(args.seconds))
        finally:
            a.close()
            b.close()
        ratio = np.array(rates_a) / np.array(rates_b)
        print(
            f"| {case} | {np.median(rates_a) / 1e6:.3f} M ({min(rates_a) / 1e6:.2f}-"
            f"{max(rates_a) / 1e6:.2f}) | {np.median(rates_b) / 1e6:.3f} M "
            f"({min(rates_b) / 1e6:.2f}-{max(rates_b) / 1e6:.2f}) | {np.median(ratio):.3f} "
            f"({ratio.min():.2f}-{ratio.max():.2f}) |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
