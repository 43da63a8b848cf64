"""The spatial index's cell size, timed in one process (issue 17).

The cell size (length along the road x height across it [m]) is data handed to the index
when a task is made, not code, so tasks built with different sizes
(``emdp_drive.envs.profiling.index_cell``) run the same compiled step. This builds one task per size on the same log and times
them in turns (``--rounds`` turns of ``--seconds`` each; median shown), so a busy spell of
the shared machine hits every size alike. The loop is ``bench_step.py --sweep``'s
(``bench_step.timed_steps``): B = 1024, serial, collision + proximity, the default observation,
random actions (or, with ``--policy expert``, ``bench_step.timed_tracking``'s egos that track
the logged expert), observe, masked reset.

    python benchmarks/index_cells.py                                 # N = 2,048, 12 lanes
    python benchmarks/index_cells.py --size 512 --cells 8x32,8x128
    python benchmarks/index_cells.py --size 2048 --lanes 3
    python benchmarks/index_cells.py --city out/city.npz --json out/index_cells.json
    python benchmarks/index_cells.py --cells 8x32,8x128 --policy expert   # egos tracking the log
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from _files import atomic_write_bytes  # beside this script
from bench_step import POLICIES, TERMS, sweep_log, timed_policy

from emdp_drive import load_log
from emdp_drive.envs import DrivingTask, profiling


def parse_cells(text: str) -> list[tuple[float, float]]:
    """``"8x32,8x128"`` -> [(8.0, 32.0), (8.0, 128.0)]."""
    cells = []
    for item in text.split(","):
        along, _, across = item.partition("x")
        try:
            cells.append((float(along), float(across)))
        except ValueError:
            raise SystemExit(
                f"--cells: {item!r} is not LENGTHxHEIGHT in metres, e.g. 8x128"
            ) from None
    return cells


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", type=int, default=2048, help="nominal N of the sweep log")
    parser.add_argument("--lanes", type=int, help="lanes of the sweep road (default: SWEEP's)")
    parser.add_argument("--city", type=Path, help="a saved city log (bench_city.py --log)")
    parser.add_argument("--cells", default="8x8,8x32,8x64,8x128,8x256", help="sizes [m]")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--json", type=Path, help="also write the results here")
    parser.add_argument(
        "--policy",
        choices=POLICIES,
        default="random",
        help="random actions (the benchmark's) or egos tracking the expert (bench_step)",
    )
    args = parser.parse_args(argv)
    cells = parse_cells(args.cells)
    log = load_log(args.city) if args.city else sweep_log(args.size, lanes=args.lanes)
    tasks = []
    for cell in cells:
        with profiling.index_cell(cell):
            tasks.append(
                DrivingTask(log, ego="all", num_slots=1024, seed=0, backend="numba", **TERMS)
            )
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (1024, 2)) for _ in range(16)]
    timings: list[list[float]] = [[] for _ in cells]
    for _ in range(args.rounds):
        for k, task in enumerate(tasks):
            timings[k].append(timed_policy(task, actions, args.seconds, args.policy))
    name = f"city {args.city}" if args.city else f"sweep N = {args.size}, lanes {args.lanes}"
    print(
        f"{name}; N replayed = {tasks[0].demos.unresponsive['valid'].shape[-1] - 1}; "
        f"B = 1024, serial; "
        f"{args.policy} actions"
    )
    print("| cell [m] | env-steps/s (median) | all timings | rows of cells (most in a step) |")
    print("|---|---:|---|---:|")
    rows = []
    for cell, task, values in zip(cells, tasks, timings, strict=True):
        index = profiling.spatial_index_stats(task, time_build=False)
        strips = 0 if index is None else index.strips  # 0: the replay is scanned whole
        median = float(np.median(values))
        shown = ", ".join(f"{v / 1e6:.2f} M" for v in values)
        print(f"| {cell[0]:g} x {cell[1]:g} | {median:,.0f} | {shown} | {strips} |")
        rows.append({"cell": list(cell), "median": median, "timings": values, "rows": strips})
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        payload = {"log": name, "policy": args.policy, "rows": rows}
        atomic_write_bytes(args.json, json.dumps(payload, indent=1).encode())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
