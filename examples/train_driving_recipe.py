"""The driving recipe: PPO in the eMDP as a residual on IDM, checkpoints kept by a validation
log, compared on a held-out log with BC, constant velocity and IDM.

    python examples/train_driving_recipe.py --steps 200000 --out runs/driving_recipe

Records three SUMO logs of one scenario (train, validation, held out; synthetic logs when SUMO
is missing), trains by :func:`emdp_drive.baselines.recipe.train_driving_ppo`, and writes
``model.zip`` (the selected checkpoint: a residual on IDM that reads the ego's recent motion,
saved with a task layout that rebuilds its observation and the residual, so
``emdp-drive eval --policy model.zip --suite ...`` and ``evaluate(load_policy(path), ...)``
act as the trained policy) and ``heldout.md`` to ``--out``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import torch
from _common import parse_args, run_folder

from emdp_drive._atomic import atomic_write
from emdp_drive.baselines import reference
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs
from emdp_drive.baselines.recipe import DrivingRecipe, ValidationScorer, train_driving_ppo


@dataclass
class Args:
    scenario: str = "highway_calm"
    """SUMO scenario family (emdp_drive/scenarios/)."""
    seed: int = 0
    """Seed of the recordings (train = seed, validation = seed + 1, held out = seed + 2)."""
    duration: float = 50.0
    """Seconds of traffic per log (after 10 s of warm-up)."""
    steps: int = 200_000
    """PPO timesteps."""
    num_envs: int = 64
    """Parallel envs."""
    checkpoints: int = 5
    """Validation evaluations along training."""
    out: str = "runs/driving_recipe"
    """Output folder."""


def main(argv: list[str] | None = None) -> dict[str, float]:
    args = parse_args(Args, argv, __doc__)
    torch.set_num_threads(1)
    (train, validation, held), source = tr.driving_logs(
        args.scenario, [args.seed, args.seed + 1, args.seed + 2], duration=args.duration
    )
    print(f"logs: {source}")
    task = {"kernel": tr.highway_kernel([train])}
    egos = tr.longest_present(train, 10**6, 40)
    trained = train_driving_ppo(
        [train],
        ValidationScorer([validation], tr.longest_present(validation, 10**6, 20), task),
        ego=egos,
        task_kwargs=task,
        recipe=DrivingRecipe(
            steps=args.steps, num_envs=args.num_envs, checkpoints=args.checkpoints
        ),
        seed=args.seed,
    )
    print(f"validation ADE along training: {trained.curve}; kept step {trained.selected_step}")
    env = tr.driving_env([train], ego=egos, **task)
    bc = BehaviourCloning.for_env(env, BCConfig(seed=args.seed))
    bc.fit(*expert_pairs(env))
    score = ValidationScorer([held], tr.longest_present(held, 10**6, 20), task)
    policies = {
        "ppo (selected)": trained.policy,
        "ppo (last)": trained.last,
        "bc": bc,
        "idm": reference.IDMPolicy(env),
        "constant velocity": reference.ConstantVelocityPolicy(env),
    }
    ade = {name: score(policy)["ade"] for name, policy in policies.items()}
    table = "| policy | held-out ADE [m] |\n|---|---:|\n" + "\n".join(
        f"| {name} | {value:.2f} |" for name, value in ade.items()
    )
    print(table)
    out = run_folder(args.out)
    trained.save(out / "model.zip")
    atomic_write(out / "heldout.md", lambda tmp: tmp.write_text(table + "\n"))
    return ade


if __name__ == "__main__":
    main()
