"""Which held-out episodes collide, and how: the ego rear-ended by a replayed follower, the
ego running into a vehicle ahead, or a side contact (issue 13).

Trains the driving recipe (``DrivingRecipe()``, as ``driving_comparison.py`` does for one
family and seed: the same SUMO seeds, validation log and held-out logs) and replays the
held-out episodes of constant velocity, IDM and PPO, printing for every collision the step
it happened at, where the other vehicle was in the ego's frame and the ego's speed against
the other's and against the logged expert's.

    python benchmarks/driving_collisions.py --family onramp --seed 1
    python benchmarks/driving_collisions.py --family onramp --seed 1 --learning-rate 1e-4
"""

from __future__ import annotations

import argparse
from typing import Any

import driving_comparison as dc
import numpy as np

from emdp_drive.baselines import reference
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.recipe import (
    DrivingRecipe,
    ValidationScorer,
    train_driving_ppo,
)


def collisions(policy: Any, scorer: ValidationScorer, steps: int = 100) -> list[dict[str, Any]]:
    """Every collided episode of ``policy`` on ``scorer``'s pins: its pin, the first collision
    step, the nearest replayed vehicle then (ahead [m] / left [m] of the ego, ego minus its
    speed [m/s]) and the ego's speed minus the expert's [m/s]."""
    task, pins = scorer.task, scorer.pins
    if hasattr(policy, "for_task"):
        policy = policy.for_task(task)
    episode = np.array([p[0] for p in pins])
    start = np.array([p[1] for p in pins])
    task.reset(None, episode=episode, start=start)
    active = np.ones(len(pins), bool)
    out = []
    seen = np.zeros(len(pins), bool)
    for step in range(steps):
        action, _ = policy.predict(task.observe(), deterministic=True)
        _, term, trunc, _ = task.step(task.physical_action(action), active=active)
        new = task.collided() & active & ~seen
        seen |= new
        sim, others = task.sim, task.sim.unresponsive
        for b in np.flatnonzero(new):  # reporting only, a handful of rows
            x, y, heading, speed = sim.responsive[b, :4]
            dx, dy = others["x"][b] - x, others["y"][b] - y
            distance = np.where(others["valid"][b], np.hypot(dx, dy), np.inf)
            j = int(np.argmin(distance))
            ahead = np.cos(heading) * dx[j] + np.sin(heading) * dy[j]
            left = -np.sin(heading) * dx[j] + np.cos(heading) * dy[j]
            expert = task.demos.responsive[sim.episode[b], sim.step_index[b]]
            kind = "side" if abs(left) > 1.5 else ("rear-ended" if ahead < 0 else "ran into")
            out.append(
                {
                    "pin": pins[b],
                    "step": step,
                    "kind": kind,
                    "ahead": float(ahead),
                    "left": float(left),
                    "speed_vs_other": float(speed - others["speed"][b, j]),
                    "speed_vs_expert": float(speed - expert[3]),
                }
            )
        active &= ~(term | trunc)
    return out


def main(argv: list[str] | None = None) -> int:
    import torch

    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--family", default="onramp", choices=sorted(dc.STEERING))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--learning-rate", type=float, help="the recipe's (default: DrivingRecipe's, 3e-4)"
    )
    ns = parser.parse_args(argv)
    recipe = DrivingRecipe()
    if ns.learning_rate is not None:
        recipe = DrivingRecipe(learning_rate=ns.learning_rate)
    family, seed, args = ns.family, ns.seed, dc.Args()
    warmup = dc.WARMUP.get(family, 10.0)
    train_seeds = [100 + 10 * seed + k for k in range(args.train_logs)]
    held_seeds = [200 + 10 * seed + k for k in range(args.heldout_logs)]
    train_logs, source = tr.driving_logs(family, train_seeds, args.duration, warmup)
    val_logs, _ = tr.driving_logs(family, [300 + seed], args.duration, warmup)
    held_logs, _ = tr.driving_logs(family, held_seeds, args.duration, warmup)
    task_kwargs = {"kernel": tr.highway_kernel(train_logs, dc.STEERING[family])}
    egos = sorted({e for log in train_logs for e in tr.longest_present(log, 10**6, 40)})

    def everyone(logs: list) -> list[str]:
        return sorted({e for log in logs for e in tr.longest_present(log, 10**6, 20)})

    validate = ValidationScorer(val_logs, everyone(val_logs), task_kwargs, args.eval_window)
    held = ValidationScorer(held_logs, everyone(held_logs), task_kwargs, args.eval_window)
    trained = train_driving_ppo(
        train_logs, validate, ego=egos, task_kwargs=task_kwargs, recipe=recipe, seed=seed
    )
    print(f"{source}; PPO validation ADE along training {trained.curve}")
    policies = {
        "cv": reference.ConstantVelocityPolicy(held.task),
        "idm": reference.IDMPolicy(held.task),
        "ppo": trained.policy,
    }
    for name, policy in policies.items():
        rows = collisions(policy, held, args.eval_window)
        kinds = {k: sum(r["kind"] == k for r in rows) for k in ("rear-ended", "ran into", "side")}
        print(f"{name}: {len(rows)} of {len(held.pins)} held-out episodes collide {kinds}")
        for r in rows:
            print(
                f"  pin {r['pin']} step {r['step']:3d} {r['kind']:<10} other {r['ahead']:+5.1f} m "
                f"ahead {r['left']:+4.1f} m left; ego - other {r['speed_vs_other']:+5.2f} m/s, "
                f"ego - expert {r['speed_vs_expert']:+5.2f} m/s"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
