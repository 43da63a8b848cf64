"""The city-scale case: our batched step on a SUMO city log against SUMO stepping the same city.

The log comes from :func:`emdp_drive.sources.sumo_city.record_city` (a 10 x 10 signalised grid,
about 2,500 cars on the network at once, 30 s at 0.1 s after a 300 s warm-up); ``--log`` reuses
a saved one. Rows, interleaved ``--repeats`` times (median shown):

- ``DrivingTask.step`` with collision + proximity, B = 1024, K = 8, serial, on that log
  (env-steps/s: one ego advanced one step among every replayed car);
- SUMO itself (``libsumo.simulationStep`` on the same scenario, warmed up the same way, in a
  child process since libsumo runs one simulation per process): simulation steps/s, each of
  which moves every car.

    python benchmarks/bench_city.py                       # records the city first (~2 min)
    python benchmarks/bench_city.py --log out/city.npz --json out/bench_city.json
    python benchmarks/bench_city.py --log out/city.npz --no-sumo   # our row only (A/B runs)

It also prints the lane group's grid of the city's lane segments (cells, memory, build time;
``emdp_drive.envs.profiling.lane_index_stats``), or "none" for a log without a road.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import statistics
import tempfile
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np


def time_ours(log: Any, batch: int, seconds: float) -> float:
    from bench_step import TERMS

    from emdp_drive.envs import DrivingTask

    task = DrivingTask(log, ego="all", num_slots=batch, seed=0, backend="numba", **TERMS)
    task.reset()
    rng = np.random.default_rng(0)
    actions = task.physical_action(rng.uniform(-0.2, 0.2, (batch, 2)).astype(np.float32))
    _, terminated, truncated, _ = task.step(actions)  # compile
    task.reset(terminated | truncated)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, terminated, truncated, _ = task.step(actions)
        done = terminated | truncated
        if done.any():
            task.reset(done)
        steps += 1
    return steps * batch / (time.perf_counter() - start)


def lane_index_stats(log: Any) -> dict[str, float]:
    """The city road's lane grid (``emdp_drive.envs.profiling.lane_index_stats``): segments,
    cells, cell side [m], memory [MiB] and build time [s]; empty for a log without a road."""
    from emdp_drive.envs import profiling

    if log.road is None:
        return {}
    return {
        key: float(value) for key, value in asdict(profiling.lane_index_stats(log.road)).items()
    }


def _sumo_child(folder: str, warmup: float, seconds: float, queue: Any) -> None:
    import libsumo

    config = str(Path(folder) / "scenario.sumocfg")
    libsumo.start(["sumo", "-c", config, "--step-length", "0.1", "--seed", "0", "--no-warnings"])
    try:
        while libsumo.simulation.getTime() < warmup:
            libsumo.simulationStep()
        vehicles = libsumo.vehicle.getIDCount()
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            libsumo.simulationStep()
            steps += 1
        queue.put((steps / (time.perf_counter() - start), vehicles))
    finally:
        libsumo.close()


def time_sumo(folder: Path, warmup: float, seconds: float) -> tuple[float, int]:
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    child = context.Process(target=_sumo_child, args=(str(folder), warmup, seconds, queue))
    child.start()
    try:
        rate, vehicles = queue.get(timeout=900)
    finally:
        child.join(timeout=60)
        if child.is_alive():
            child.kill()
    return rate, vehicles


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--log", type=Path, help="a saved city log (recorded when missing)")
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--seconds", type=float, default=3.0, help="per timing")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--warmup", type=float, default=300.0, help="SUMO warm-up [s]")
    parser.add_argument("--json", type=Path, help="also write the results here")
    parser.add_argument("--no-sumo", action="store_true", help="skip the SUMO row")
    args = parser.parse_args(argv)

    from emdp_drive import load_log
    from emdp_drive.sources.sumo_city import make_city_scenario, record_city

    with tempfile.TemporaryDirectory(prefix="bench_city_") as tmp:
        folder = Path(tmp) / "city"
        make_city_scenario(folder)
        if args.log is not None and args.log.exists():
            log = load_log(args.log)
        else:
            log = record_city(duration=30.0, seed=0, warmup=args.warmup)
            if args.log is not None:
                log.save(args.log)
        present = log.valid.sum(axis=1)
        ours, sumo, vehicles = [], [], 0
        for _ in range(args.repeats):  # interleaved, so a busy spell hits both rows
            ours.append(time_ours(log, args.batch, args.seconds))
            if not args.no_sumo:
                rate, vehicles = time_sumo(folder, args.warmup, args.seconds)
                sumo.append(rate)
    result = {
        "log_columns": len(log.ids),
        "vehicles_per_step": [int(present.min()), int(present.max())],
        "sumo_vehicles_at_start": vehicles,
        "ours_env_steps_per_s": statistics.median(ours),
        "ours_samples": ours,
        "sumo_sim_steps_per_s": statistics.median(sumo) if sumo else float("nan"),
        "lane_index": lane_index_stats(log),
        "batch": args.batch,
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
    }
    print(f"city log: {len(log.ids)} columns, {present.min()}-{present.max()} vehicles per step")
    print("| row | rate |")
    print("|---|---:|")
    print(f"| DrivingTask.step, numba, serial, B = {args.batch} | "
          f"{result['ours_env_steps_per_s']:,.0f} env-steps/s |")  # fmt: skip
    if sumo:
        print(f"| SUMO (libsumo) on the same city, {vehicles} cars | "
              f"{result['sumo_sim_steps_per_s']:,.1f} sim-steps/s |")  # fmt: skip
        ratio = result["ours_env_steps_per_s"] / result["sumo_sim_steps_per_s"]
        print(f"ours / SUMO: {ratio:,.0f}x (env-steps of one ego against steps of the whole city)")
    print(f"all timings of ours: {', '.join(f'{rate:,.0f}' for rate in ours)} env-steps/s")
    lanes = result["lane_index"]
    if lanes:
        print(
            f"lane grid: {lanes['segments']:,.0f} segments in {lanes['cells']:,.0f} cells of "
            f"{lanes['cell_m']:.1f} m, {lanes['mib']:.2f} MiB, built in {lanes['build_s']:.3f} s"
        )
    else:
        print("lane grid: none")
    if args.json:
        from _files import atomic_write_bytes  # beside this script

        atomic_write_bytes(args.json, json.dumps(result, indent=2).encode())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
