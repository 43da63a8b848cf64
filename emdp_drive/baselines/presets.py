"""The training settings measured for each kind of data, in one place: what ``emdp-drive
train`` and the comparison benchmarks use.

:func:`recipe_for` looks at where the logs come from (``metadata["source"]``): recorded human
driving (:data:`REAL_SOURCES`) gets :func:`real_recipe`, simulated traffic (SUMO, highway-env,
synthetic) the :class:`~emdp_drive.baselines.recipe.DrivingRecipe` defaults measured on the
SUMO families (``docs/training.md``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from .recipe import DrivingRecipe

__all__ = ["REAL_SOURCES", "is_real", "real_recipe", "recipe_for"]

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


def real_recipe() -> tuple[DrivingRecipe, dict[str, Any]]:
    """(recipe, task keywords) for recorded human driving (``docs/training.md``)."""
    return DrivingRecipe(eval_window=91), {}


def recipe_for(
    logs: Sequence[Any], *, steps: int | None = None
) -> tuple[DrivingRecipe, dict[str, Any]]:
    """(recipe, DrivingTask keywords) measured for the kind of ``logs``; ``steps`` overrides the
    recipe's PPO timesteps."""
    recipe, task_kwargs = real_recipe() if is_real(logs) else (DrivingRecipe(), {})
    if steps is not None:
        recipe = replace(recipe, steps=int(steps))
    return recipe, task_kwargs
