"""Evaluate saved policies (PPO ``.zip``, BC ``.pt``) and the references in a driving eMDP.

    python examples/evaluate.py --log runs/ppo_driving/train_log.npz \
        --models runs/ppo_driving/model.zip runs/bc/bc.pt

Prints return, ADE, collision and divergence rates on ``--window``-step episodes. Each model is
evaluated in the task layout saved with it (observation, kernel, action mode; see
``emdp_drive.layout``); the reference policies in the one ``--lane-features`` gives. A model
that does not fit (an old file without a layout, another observation size) exits 2 with the
reason.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import torch
from _common import parse_args

from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.reference import reference_policies
from emdp_drive.errors import ConfigError, EmdpError
from emdp_drive.layout import load_policy
from emdp_drive.log_replay import load_log
from emdp_drive.observation import ObservationConfig


@dataclass
class Args:
    log: str = ""
    """A saved DrivingLog (.npz) to evaluate on (every vehicle present 2 s is an ego)."""
    models: tuple[str, ...] = ()
    """Model files, space- (or comma-) separated: .zip (SB3 PPO) or .pt (BC)."""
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
    egos = tr.longest_present(log, 10**6, 20)
    env = tr.driving_env(
        log,
        ego=egos,
        kernel=tr.highway_kernel(log),
        observation=ObservationConfig(lane_features=args.lane_features),
    )
    pins = ev.evaluation_pins(env, window=args.window, limit=args.limit)
    policies: dict[str, tuple[Any, Any]] = {
        name: (policy, env) for name, policy in reference_policies(env, args.seed).items()
    }
    for path in [p for item in args.models for p in item.split(",") if p]:
        saved = load_policy(path)
        model_env = env
        if saved.task_layout is not None:
            model_env = tr.driving_env(log, ego=egos, **saved.task_layout.env_kwargs(log.dt))
        expected = tuple(getattr(saved.model, "observation_shape", ()) or ()) or tuple(
            saved.model.observation_space.shape
        )
        if expected != model_env.observation_space.shape:
            raise ConfigError(
                f"{path}: the model reads observations of shape {expected}, the task gives "
                f"{model_env.observation_space.shape}; "
                + (
                    "the file has no saved task layout: pass the --lane-features it was trained with"
                    if saved.task_layout is None
                    else f"its layout ({saved.task_layout.describe()}) does not fit this log"
                )
            )
        policies[Path(path).name] = (saved.model, model_env)
    rows = {}
    print(f"{'policy':<22}{'return':>10}{'ADE [m]':>10}{'collision':>11}{'divergence':>12}")
    for name, (policy, policy_env) in policies.items():
        s = ev.summarise(ev.run_episodes(policy, policy_env, pins, max_steps=args.window))
        rows[name] = s
        print(
            f"{name:<22}{s['return']:>10.1f}{s['ade']:>10.2f}{s['collision_rate']:>11.2f}{s['divergence_rate']:>12.2f}"
        )
    return rows


if __name__ == "__main__":
    try:
        main()
    except EmdpError as exc:
        print(f"evaluate.py: error: {' '.join(str(exc).split())}", file=sys.stderr)
        raise SystemExit(2) from None
