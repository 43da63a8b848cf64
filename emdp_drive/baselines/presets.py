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

__all__ = [
    "REAL_SOURCES",
    "dataset_fits",
    "is_real",
    "real_recipe",
    "recipe_for",
    "require_whole",
    "sample_logs",
    "train_on_logs",
]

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


SAMPLE_LOGS = 8
"""Logs of a dataset :func:`train_on_logs` reads to choose the recipe (:func:`sample_logs`)."""


def sample_logs(dataset: Any, count: int = SAMPLE_LOGS, *, seed: int = 0) -> list[Any]:
    """A seeded sample of ``count`` (at most all) logs of a
    :class:`~emdp_drive.dataset.LogDataset`, read from disk in dataset order: what
    :func:`recipe_for` looks at instead of every log."""
    import numpy as np

    count = min(int(count), len(dataset))
    picked = np.random.default_rng(seed).choice(len(dataset), count, replace=False)
    return [dataset.load(int(i)) for i in np.sort(picked)]


def dataset_fits(dataset: Any, recipe: DrivingRecipe | None = None) -> tuple[bool, int]:
    """(whether ``dataset`` may be trained on whole, its estimated bytes [B] loaded whole):
    :func:`~emdp_drive.envs.sharded.dataset_memory` of its logs and one task over them with
    ``recipe``'s envs and windows (default :class:`DrivingRecipe`, the more episodes) fits in
    half of :func:`~emdp_drive.limits.available_memory` (the rest: validation, the networks,
    the readers' peaks)."""
    from ..envs.sharded import dataset_memory
    from ..limits import available_memory

    recipe = recipe or DrivingRecipe()
    need = sum(dataset_memory(dataset, num_envs=recipe.num_envs, window=recipe.window).values())
    return 2 * need <= available_memory(), int(need)


def require_whole(dataset: Any, what: str) -> None:
    """A one-line :class:`ConfigError` naming ``dataset``'s folder, the estimated GiB and the
    fix when its logs would not fit in memory whole (:func:`dataset_fits`): for BC, which fits
    on every pair at once."""
    from ..errors import ConfigError

    fits, need = dataset_fits(dataset)
    if not fits:
        raise ConfigError(
            f"{what}: the {len(dataset)} logs of {dataset.root} need about {need / 2**30:.3g} "
            "GiB loaded whole, more than half of this machine's memory, and BC fits on every "
            "pair at once; use --method ppo (it trains shard by shard) or a subset of the logs"
        )


def train_on_logs(
    train: Any,
    validation: Sequence[Any],
    out: str | os.PathLike[str],
    *,
    method: str = "ppo",
    seed: int = 0,
    steps: int | None = None,
    egos: Any = "moving",
    progress: bool = False,
    shard_logs: int | None = None,
    rotate_every: int | None = None,
) -> tuple[Path, dict[str, Any]]:
    """Train on the logs ``train`` with the settings :func:`recipe_for` picks and save the model
    with its task layout to ``out``: ``method="ppo"`` runs
    :func:`~emdp_drive.baselines.recipe.train_driving_ppo` (checkpoints scored on
    ``validation``, the best one saved, ``.zip``); ``"bc"`` fits
    :class:`~emdp_drive.baselines.bc.BehaviourCloning` on the inverse-kernel labels of the
    same demonstrations (``.pt``). ``egos`` chooses the egos per log (:mod:`emdp_drive.egos`).
    Returns (the path written, facts: the validation curve and selected step, or the BC pairs
    and final loss). What ``emdp-drive train`` runs.

    ``train`` may be a :class:`~emdp_drive.dataset.LogDataset` larger than memory: the recipe is
    chosen from :func:`sample_logs` of it, PPO trains on it shard by shard (``shard_logs``,
    ``rotate_every``: :func:`~emdp_drive.baselines.recipe.train_driving_ppo`), and BC reads it
    whole when :func:`dataset_fits` says it may (else a :class:`ConfigError` with the fix)."""
    from ..dataset import LogDataset
    from ..errors import ConfigError

    if method not in ("ppo", "bc"):
        raise ConfigError(f"train_on_logs: 'method' must be 'ppo' or 'bc', got {method!r}")
    sharded = isinstance(train, LogDataset)
    sample = sample_logs(train, seed=seed) if sharded else list(train)
    recipe, task_kwargs = recipe_for(sample, steps=steps)
    if method == "bc" and sharded:
        require_whole(train, "train_on_logs(method='bc')")
        train = [train.load(i) for i in range(len(train))]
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
    if is_real(sample):  # the IDM variant the validation logs prefer (docs/training.md)
        name, reference, scores = choose_reference(scorer, idm_references())
        facts.update(reference=name, reference_validation_ade=scores)
    if sharded:
        facts.update(shard_logs=min(shard_logs or 64, len(train)))
    trained = train_driving_ppo(
        train if sharded else list(train),
        scorer,
        ego=egos,
        task_kwargs=task_kwargs,
        recipe=recipe,
        seed=seed,
        reference=reference,
        progress="train ppo" if progress else False,
        shard_logs=shard_logs,
        rotate_every=rotate_every,
    )
    path = trained.save(out)
    facts.update(
        validation_curve=trained.curve,
        selected_step=trained.selected_step,
        steps_trained=int(trained.model.num_timesteps),  # whole rollouts: may exceed --steps
        train_seconds=round(trained.seconds, 1),
    )
    return Path(path), facts
