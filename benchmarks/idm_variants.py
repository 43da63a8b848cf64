"""IDM's desired-speed variants on the driving comparison's held-out logs (issue 13):
constant velocity, IDM "hold" (the default: keep the speed unless braking) and IDM "leader"
(also follow a faster leader closer than ``follow_gap``), per family and seed. Held-out ADE
[m] / collided episodes, no training.

    python benchmarks/idm_variants.py                      # all five families
    python benchmarks/idm_variants.py --families stop_and_go grid
"""

from __future__ import annotations

import argparse

import driving_comparison as dc

from emdp_drive.baselines import reference
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.recipe import ValidationScorer


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--families", nargs="*", default=list(dc.Args().families))
    parser.add_argument("--seeds", type=int, default=3)
    ns = parser.parse_args(argv)
    args = dc.Args()
    print("family | seed | episodes | cv | hold | leader 10 m | leader 20 m | leader 40 m")
    for family in ns.families:
        for seed in range(ns.seeds):
            warmup = dc.WARMUP.get(family, 10.0)
            train_seeds = [100 + 10 * seed + k for k in range(args.train_logs)]
            held_seeds = [200 + 10 * seed + k for k in range(args.heldout_logs)]
            train_logs, _ = tr.driving_logs(family, train_seeds, args.duration, warmup)
            held_logs, _ = tr.driving_logs(family, held_seeds, args.duration, warmup)
            kwargs = {"kernel": tr.highway_kernel(train_logs, dc.STEERING[family])}
            egos = sorted({e for log in held_logs for e in tr.longest_present(log, 10**6, 20)})
            held = ValidationScorer(held_logs, egos, kwargs, args.eval_window)
            task, count = held.task, len(held.pins)
            policies = [reference.ConstantVelocityPolicy(task), reference.IDMPolicy(task)] + [
                reference.IDMPolicy(task, desired_speed="leader", follow_gap=gap)
                for gap in (10.0, 20.0, 40.0)
            ]
            cells = []
            for policy in policies:
                result = held(policy)
                cells.append(f"{result['ade']:.3f} / {result['collision_rate'] * count:.0f}")
            print(f"{family} | {seed} | {count} | " + " | ".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
