"""How exactly live SUMO reproduces a recording under expert replay (issue 18).

For each shipped SUMO family and seed: record, cut the replay-gap benchmark's window (15 s from
1 s after the ego enters), run expert replay in live SUMO (:func:`emdp_drive.evaluation.live_sumo.
evaluate_live`) and compare every other vehicle with its logged path: the largest deviation [m],
steps where a vehicle exists in one and not the other, and how many vehicles drift over 0.1 m.

    python benchmarks/live_sumo_fidelity.py            # every family x 3 seeds, ~1 min
    python benchmarks/live_sumo_fidelity.py --lanechange-duration 0   # instant lane changes
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from emdp_drive.evaluation import Scenario
from emdp_drive.evaluation.live_sumo import evaluate_live
from emdp_drive.sources.sumo import list_scenarios, record_sumo


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--window", type=float, default=15.0)
    parser.add_argument(
        "--lanechange-duration",
        type=float,
        default=3.0,
        help="SUMO's --lanechange.duration of the recordings [s] (0: instant lane changes)",
    )
    args = parser.parse_args(argv)
    print(
        "| family | seed | ego ADE [m] | others: max deviation [m] | presence mismatches "
        "[vehicle-steps] | vehicles off by > 0.1 m | first such step |"
    )
    print("|---|---|---|---|---|---|---|")
    for family in list_scenarios():
        for seed in range(args.seeds):
            log = record_sumo(
                family,
                duration=args.window + 8.0,
                seed=seed,
                lanechange_duration=args.lanechange_duration,
            )
            first, stop = log.presence_intervals(log.index_of("ego"))[0]
            start = float(log.times[first]) + 1.0
            end = min(start + args.window, float(log.times[stop - 1]))
            scenario = Scenario(name=family, log=log, ego="ego", start=start, end=end)
            result = evaluate_live("expert", [scenario], workers=1).results[0]
            a, b = scenario.window()
            count = log.num_vehicles
            logged = log.valid[a:b].copy()
            logged[:, log.index_of("ego")] = False
            others = result.rollout.others
            live = others["valid"][0][:, :count]
            both = logged & live
            deviation = np.hypot(
                others["x"][0][:, :count] - log.x[a:b], others["y"][0][:, :count] - log.y[a:b]
            )
            off = (deviation > 0.1) & both
            first_off = int(np.argmax(off.any(axis=1))) if off.any() else "-"
            print(
                f"| {family} | {seed} | {result.metrics['ade']:.2g} | "
                f"{deviation[both].max():.3g} | {int((logged != live).sum())} | "
                f"{int(off.any(axis=0).sum())} | {first_off} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
