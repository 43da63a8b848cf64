"""Evaluate saved policies (PPO ``.zip``, BC ``.pt``) and the references in a driving eMDP.

    python examples/evaluate.py --log runs/ppo_driving/train_log.npz \
        --models runs/ppo_driving/model.zip runs/bc/bc.pt

Prints return, ADE, collision and divergence rates on ``--window``-step episodes.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import torch
from _common import parse_args

from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.bc import BehaviourCloning
from emdp_drive.baselines.reference import reference_policies
from emdp_drive.env import ObservationConfig
from emdp_drive.log_replay import load_log


@dataclass
class Args:
    log: str = ""
    """A saved DrivingLog (.npz) to evaluate on (every vehicle present 2 s is an ego)."""
    models: str = ""
    """Comma-separated model files: .zip (SB3 PPO) or .pt (BC)."""
    window: int = 100
    """Episode length [steps], one episode from every window-th step."""
    limit: int = 50
    """At most this many episodes."""
    seed: int = 0
    """Seed of the random reference policy."""
    lane_features: bool = True
    """Observe the offset and heading to the nearest lane
    (``ObservationConfig(lane_features=True)``); train and evaluate a model the same way."""


def main(argv: list[str] | None = None) -> dict:
    args = parse_args(Args, argv, __doc__)
    torch.set_num_threads(1)
    log = load_log(args.log)
    env = tr.driving_env(
        log,
        ego=tr.longest_present(log, 10**6, 20),
        kernel=tr.highway_kernel(log),
        observation=ObservationConfig(lane_features=args.lane_features),
    )
    pins = ev.evaluation_pins(env, window=args.window, limit=args.limit)
    policies = dict(reference_policies(env, args.seed))
    for path in filter(None, args.models.split(",")):
        if path.endswith(".pt"):
            policies[Path(path).name] = BehaviourCloning.load(path)
        else:
            from stable_baselines3 import PPO

            policies[Path(path).name] = PPO.load(path, device="cpu")
    rows = {}
    print(f"{'policy':<22}{'return':>10}{'ADE [m]':>10}{'collision':>11}{'divergence':>12}")
    for name, policy in policies.items():
        s = ev.summarise(ev.run_episodes(policy, env, pins, max_steps=args.window))
        rows[name] = s
        print(
            f"{name:<22}{s['return']:>10.1f}{s['ade']:>10.2f}{s['collision_rate']:>11.2f}{s['divergence_rate']:>12.2f}"
        )
    return rows


if __name__ == "__main__":
    main()
