"""How often live SUMO crashes under an erratic ego, with and without continuous lane changes.

Issue 18 found libsumo segfaulting inside ``simulationStep`` in a few live runs of erratic egos
(PPO, random). This script counts the crashes for uniform random egos on highway windows
recorded two ways: with SUMO's continuous lane changes (``--lanechange.duration 3``, the shipped
families' setting) and with instant ones (``lanechange_duration=0``). Both live reruns
reproduce their own recording (the run's options come from the log's metadata), so the only
difference is SUMO's lane-change setting.

    python benchmarks/live_sumo_crashes.py                  # 3 windows x 12 random egos x 2 (~3 min)
    python benchmarks/live_sumo_crashes.py --egos 34        # the count docs/replay_gap.md quotes
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from _files import atomic_write_bytes  # beside this script

from emdp_drive.evaluation import RandomPolicy, Scenario
from emdp_drive.evaluation.live_sumo import evaluate_live
from emdp_drive.sources.sumo import record_sumo


def windows(family: str, seeds: int, duration: float | None, length: float) -> list[Scenario]:
    """One ``length`` [s] scenario per SUMO seed, from 1 s after the ego enters."""
    out = []
    for seed in range(seeds):
        log = record_sumo(family, duration=length + 8.0, seed=seed, lanechange_duration=duration)
        first, stop = log.presence_intervals(log.index_of("ego"))[0]
        start = float(log.times[first]) + 1.0
        end = min(start + length, float(log.times[stop - 1]))
        out.append(Scenario(name=f"{family}-{seed}", log=log, ego="ego", start=start, end=end))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--family", default="highway")
    parser.add_argument("--seeds", type=int, default=3, help="recordings (windows)")
    parser.add_argument("--egos", type=int, default=12, help="random-policy seeds per window")
    parser.add_argument("--window", type=float, default=15.0, help="scenario length [s]")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    rows = []
    print("| lane changes | live runs | crashed (SIGSEGV) | other errors | wall [s] |")
    print("|---|---:|---:|---:|---:|")
    for label, duration in (("continuous, 3 s", 3.0), ("instant", 0.0)):
        scenarios = windows(args.family, args.seeds, duration, args.window)
        began = time.perf_counter()
        crashed = errors = runs = 0
        for ego in range(args.egos):
            report = evaluate_live(
                RandomPolicy(seed=ego),
                scenarios,
                workers=args.workers,
                terminate_on_collision=False,
                keep_rollouts=False,
            )
            for result in report.results:
                runs += 1
                if "SIGSEGV" in result.termination:
                    crashed += 1
                elif result.termination.startswith("error"):
                    errors += 1
        wall = time.perf_counter() - began
        rows.append(
            {
                "lane_changes": label,
                "runs": runs,
                "crashed": crashed,
                "errors": errors,
                "wall_s": wall,
            }
        )
        print(f"| {label} | {runs} | {crashed} | {errors} | {wall:.0f} |", flush=True)
    if args.json is not None:
        atomic_write_bytes(
            args.json, json.dumps({"family": args.family, "rows": rows}, indent=2).encode()
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
