"""The cost of reactive replay (issue 18 item 3), and that the pure eMDP did not get slower.

Rows (``bench_step.py``'s setting: N = 32 replayed vehicles on 3 lanes, K = 8, collision and
proximity on, random actions, auto-reset; B slots of one DrivingTask, one thread):

* ``off``: the compiled step without ``reactive`` (the pure eMDP, the default);
* ``on``: the compiled step with ``reactive=ReactiveReplay()`` (the egos brake a lot, so
  many slots have reactive vehicles: their rows are copied and scanned whole);
* ``numpy off`` / ``numpy on``: the same on the NumPy path;
* with ``--baseline PATH``: ``off`` once more, run from the emdp_drive checkout at PATH (e.g. a
  clone of main before reactive replay), to compare the default step with the code before it.

Each (row, checkout) is timed in its own process (``--repeats`` times, interleaved, the table
shows the median), so all rows share the machine's state of the moment.

    python benchmarks/bench_reactive.py                              # ~1 min
    python benchmarks/bench_reactive.py --baseline /path/to/main     # + the code before it
    python benchmarks/bench_reactive.py --json out/bench_reactive.json
    python benchmarks/bench_reactive.py --rows off --baseline /path/to/main --repeats 7
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

ROWS = ("off", "on", "numpy off", "numpy on")


def measure(row: str, batch: int, seconds: float) -> float:
    """Steps per second (slot steps) of one row, in this process."""
    import numpy as np
    from bench_step import timed_steps  # beside this script, first on sys.path

    from emdp_drive.envs import DrivingTask
    from emdp_drive.shaping import CollisionTermination, ProximityCost, position_log_distance
    from emdp_drive.synthetic import lane_change_log

    log = lane_change_log(num_lanes=3, vehicles_per_lane=11, duration=120.0, seed=0)
    options: dict = {}
    if row.endswith("on"):
        from emdp_drive.envs.reactive import ReactiveReplay

        options["reactive"] = ReactiveReplay()
    task = DrivingTask(
        log,
        ego="all",
        num_slots=batch,
        seed=0,
        backend="numpy" if row.startswith("numpy") else "numba",
        reward_terms=(position_log_distance(), ProximityCost()),
        terminations=(CollisionTermination(),),
        **options,
    )
    rng = np.random.default_rng(0)
    # mostly braking: the egos fall back into the traffic behind them (reactive vehicles)
    actions = [
        (rng.uniform(-1, 0.4, (batch, 2)) * [1.0, 0.2]).astype(np.float32) for _ in range(16)
    ]
    return timed_steps(task, actions, seconds)


def run_child(checkout: Path, row: str, batch: int, seconds: float) -> float:
    """One row timed in a fresh process that imports ``checkout``'s emdp_drive (first on its
    PYTHONPATH); this script is the child, so ``bench_step`` is found beside it."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    done = subprocess.run(
        [sys.executable, __file__, "--measure", row, str(batch), str(seconds)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=checkout,
    )
    return float(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--seconds", type=float, default=3.0, help="timing per sample")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline", type=Path, default=None, help="checkout before reactive")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--rows", default=",".join(ROWS), help=f"some of {', '.join(ROWS)}")
    parser.add_argument("--measure", nargs=3, help=argparse.SUPPRESS)  # ROW BATCH SECONDS
    args = parser.parse_args(argv)
    if args.measure is not None:  # the child of run_child
        row, batch, seconds = args.measure
        print(measure(row, int(batch), float(seconds)))
        return 0
    rows = [row.strip() for row in args.rows.split(",")]
    unknown = [row for row in rows if row not in ROWS]
    if unknown or "off" not in rows:
        parser.error(f"--rows: unknown {unknown} (or no 'off' row); choose from {ROWS}")
    jobs = [(REPO, row, row) for row in rows]
    if args.baseline is not None:
        jobs.insert(1, (args.baseline.resolve(), "off", "off (baseline)"))
    for checkout, row, _ in jobs:  # compile (numba's cache) outside the timings
        run_child(checkout, row, 16, 0.1)
    samples: dict[str, list[float]] = {label: [] for _, _, label in jobs}
    for _ in range(args.repeats):
        for checkout, row, label in jobs:
            samples[label].append(run_child(checkout, row, args.batch, args.seconds))
    median = {label: statistics.median(values) for label, values in samples.items()}
    lines = [
        f"B = {args.batch}, N = 32, {args.repeats} x {args.seconds:g} s per row, "
        f"{platform.processor() or platform.machine()}",
        "",
        "| row | steps/s (median) | samples | vs off |",
        "|---|---|---|---|",
    ]
    for label, value in median.items():
        shown = ", ".join(f"{v:,.0f}" for v in samples[label])
        lines.append(f"| {label} | {value:,.0f} | {shown} | {value / median['off']:.2f} |")
    print("\n".join(lines))
    if args.json is not None:
        from _files import atomic_write_bytes  # beside this script

        data = {"args": {k: str(v) for k, v in vars(args).items()}, "samples": samples}
        atomic_write_bytes(args.json, json.dumps(data, indent=1).encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
