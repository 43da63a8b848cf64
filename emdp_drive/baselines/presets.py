"""The training settings measured for each kind of data, in one place: what ``emdp-drive
train`` and the comparison benchmarks use.

:func:`recipe_for` looks at where the logs come from (``metadata["source"]``): recorded human
driving (:data:`REAL_SOURCES`) gets :func:`real_recipe`, simulated traffic (SUMO, highway-env,
synthetic) the :class:`~emdp_drive.baselines.recipe.DrivingRecipe` defaults measured on the
SUMO families (``docs/training.md``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from .recipe import DrivingRecipe

__all__ = ["REAL_SOURCES", "is_real", "real_recipe", "recipe_for", "train_on_logs"]

REAL_SOURCES = frozenset(
    {
        "waymo-json",
        "waymo-tfrecord",
        "argoverse2",
        "ngsim",
        "highd",
        "levelx",
        "interaction",
        "commonroad",
    }
)
"""``metadata["source"]`` of the readers of recorded human driving."""


def is_real(logs: Sequence[Any]) -> bool:
    """Whether most of ``logs`` are recorded human driving."""
    real = sum(str(log.metadata.get("source", "")) in REAL_SOURCES for log in logs)
    return 2 * real > len(logs)


def real_recipe(logs: Sequence[Any]) -> tuple[DrivingRecipe, dict[str, Any]]:
    """(recipe, task keywords) for recorded human driving: :meth:`DrivingRecipe.real` (whole
    presences as windows, an MLP residual on acceleration and steering), a bicycle with lf = lr
    = half the median vehicle length of ``logs`` and 0.6 rad of steering (urban turns), and
    validation scored over whole presences (``eval_window=91``: WOMD's 9.1 s). The residual's
    reference is the IDM variant the validation logs prefer (:func:`train_on_logs`)."""
    import numpy as np

    from ..ego_kernel import BicycleParams, KinematicBicycle

    lengths = np.concatenate([log.length[log.valid] for log in logs])
    half = float(np.median(lengths)) / 2 if lengths.size else 2.25
    kernel = KinematicBicycle(BicycleParams(lf=half, lr=half, dt=logs[0].dt, max_steer=0.6))
    return replace(DrivingRecipe.real(), eval_window=91), {"kernel": kernel}


def recipe_for(
    logs: Sequence[Any], *, steps: int | None = None
) -> tuple[DrivingRecipe, dict[str, Any]]:
    """(recipe, DrivingTask keywords) measured for the kind of ``logs``; ``steps`` overrides the
    recipe's PPO timesteps."""
    recipe, task_kwargs = real_recipe(logs) if is_real(logs) else (DrivingRecipe(), {})
    if steps is not None:
        recipe = replace(recipe, steps=int(steps))
    return recipe, task_kwargs


def train_on_logs(
    train: Sequence[Any],
    validation: Sequence[Any],
    out: str | os.PathLike[str],
    *,
    method: str = "ppo",
    seed: int = 0,
    steps: int | None = None,
    egos: Any = "moving",
    progress: bool = False,
) -> tuple[Path, dict[str, Any]]:
    """Train on the logs ``train`` with the settings :func:`recipe_for` picks and save the model
    with its task layout to ``out``: ``method="ppo"`` runs
    :func:`~emdp_drive.baselines.recipe.train_driving_ppo` (checkpoints scored on
    ``validation``, the best one saved, ``.zip``); ``"bc"`` fits
    :class:`~emdp_drive.baselines.bc.BehaviourCloning` on the inverse-kernel labels of the
    same demonstrations (``.pt``). ``egos`` chooses the egos per log (:mod:`emdp_drive.egos`).
    Returns (the path written, facts: the validation curve and selected step, or the BC pairs
    and final loss). What ``emdp-drive train`` runs."""
    from ..errors import ConfigError

    if method not in ("ppo", "bc"):
        raise ConfigError(f"train_on_logs: 'method' must be 'ppo' or 'bc', got {method!r}")
    recipe, task_kwargs = recipe_for(train, steps=steps)
    if method == "bc":
        from ..envs.gym_env import EgoReplayEnv
        from .bc import BCConfig, BehaviourCloning, driving_expert_pairs

        env = EgoReplayEnv(list(train), ego=egos, seed=seed, **task_kwargs)
        observations, actions = driving_expert_pairs(env)
        bc = BehaviourCloning.for_env(env, BCConfig(seed=seed))
        bc.fit(observations, actions, progress=progress)
        path = bc.save(out, layout=env)
        return Path(path), {"method": "bc", "pairs": len(actions), "loss": bc.history[-1:]}
    from .recipe import ValidationScorer, choose_reference, idm_references, train_driving_ppo

    scorer = ValidationScorer(list(validation), egos, task_kwargs, window=recipe.eval_window)
    facts: dict[str, Any] = {"method": "ppo"}
    reference = None
    if is_real(train):  # the IDM variant the validation logs prefer (docs/training.md)
        name, reference, scores = choose_reference(scorer, idm_references())
        facts.update(reference=name, reference_validation_ade=scores)
    trained = train_driving_ppo(
        list(train),
        scorer,
        ego=egos,
        task_kwargs=task_kwargs,
        recipe=recipe,
        seed=seed,
        reference=reference,
        progress="train ppo" if progress else False,
    )
    path = trained.save(out)
    facts.update(
        validation_curve=trained.curve,
        selected_step=trained.selected_step,
        steps_trained=int(trained.model.num_timesteps),  # whole rollouts: may exceed --steps
        train_seconds=round(trained.seconds, 1),
    )
    return Path(path), facts
