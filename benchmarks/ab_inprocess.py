"""A/B of the compiled step in one process: this checkout's emdp_drive against another's.

On a shared, noisy machine two benchmark runs minutes apart differ by more than a few percent
of code does. Here both versions live in one process: the other checkout's package is copied
to a temporary folder as ``emdp_drive_base`` (its imports renamed), both build the same task
(``bench_step.py --sweep``'s setting: B = 1024, K = 8, collision + proximity, serial, random
actions, masked reset), and their timings alternate in short turns (the order flips every
round), so a busy spell hits both. ``--null`` runs the other checkout against itself: the
method's own bias (the second-built task, memory placement) to read the ratios against.

    python benchmarks/ab_inprocess.py --base ../base --cases 32,512,2048
    python benchmarks/ab_inprocess.py --base ../base --cases city --city out/city.npz
    python benchmarks/ab_inprocess.py --base ../base --cases 32 --rounds 20 --null
"""

from __future__ import annotations

import argparse
import importlib
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

SWEEP = {"32": (3, 11), "128": (4, 32), "512": (8, 64), "2048": (12, 171)}
"""Nominal N -> (lanes, vehicles per lane), as ``bench_step.SWEEP``."""


def load_renamed(checkout: Path, folder: Path) -> ModuleType:
    """The ``emdp_drive`` package of ``checkout`` imported as ``emdp_drive_base``."""
    target = folder / "emdp_drive_base"
    shutil.copytree(checkout / "emdp_drive", target, ignore=shutil.ignore_patterns("__pycache__"))
    for path in target.rglob("*.py"):
        text = path.read_text()
        path.write_text(re.sub(r"\bemdp_drive\b", "emdp_drive_base", text))
    sys.path.insert(0, str(folder))
    return importlib.import_module("emdp_drive_base")


def make(package: ModuleType, case: str, city: Path | None) -> tuple[Any, list[Any]]:
    """(task, 16 physical actions) of ``package`` for sweep size or "city" ``case``."""
    name = package.__name__
    envs = importlib.import_module(f"{name}.envs")
    shaping = importlib.import_module(f"{name}.shaping")
    if case == "city":
        if city is None:
            raise SystemExit("ab_inprocess.py: case 'city' needs --city PATH (bench_city.py --log)")
        log = importlib.import_module(f"{name}.log_replay").load_log(city)
    else:
        lanes, per_lane = SWEEP[case]
        synthetic = importlib.import_module(f"{name}.synthetic")
        log = synthetic.lane_change_log(
            num_lanes=lanes, vehicles_per_lane=per_lane, duration=120.0, seed=0
        )
    terms = dict(
        reward_terms=(shaping.position_log_distance(), shaping.ProximityCost()),
        terminations=(shaping.CollisionTermination(),),
    )
    task = envs.DrivingTask(log, ego="all", num_slots=1024, seed=0, backend="numba", **terms)
    rng = np.random.default_rng(0)
    actions = [task.physical_action(rng.uniform(-1, 1, (1024, 2))) for _ in range(16)]
    task.reset()
    return task, actions


def timed(task: Any, actions: list[Any], seconds: float) -> float:
    """env-steps/s over about ``seconds`` [s] of step + observe + masked reset."""

    def one(k: int) -> None:
        _reward, terminated, truncated, _ = task.step(actions[k % 16])
        task.observe()
        task.reset(terminated | truncated)

    for k in range(3):
        one(k)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for k in range(5):
            one(k)
        steps += 5
    return steps * task.num_slots / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--base", type=Path, required=True, help="the other checkout")
    parser.add_argument("--cases", default="32,512,2048", help="sweep sizes and/or 'city'")
    parser.add_argument("--city", type=Path, help="a saved city log for the 'city' case")
    parser.add_argument("--rounds", type=int, default=8, help="alternations per case")
    parser.add_argument("--seconds", type=float, default=0.5, help="per timing")
    parser.add_argument("--null", action="store_true", help="the other checkout against itself")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="ab_inprocess_") as folder:
        base = load_renamed(args.base.resolve(), Path(folder))
        new = base if args.null else importlib.import_module("emdp_drive")
        print(
            f"A = {'the other checkout' if args.null else 'this checkout'}, B = {args.base}; "
            f"{args.rounds} alternations of {args.seconds} s"
        )
        print("| case | A env-steps/s (median, range) | B | A / B (median of pairs, range) |")
        print("|---|---:|---:|---:|")
        for case in args.cases.split(","):
            a, b = make(new, case, args.city), make(base, case, args.city)
            rates_a, rates_b = [], []
            for i in range(args.rounds):
                for side in (b, a) if i % 2 else (a, b):
                    (rates_a if side is a else rates_b).append(timed(*side, args.seconds))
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
