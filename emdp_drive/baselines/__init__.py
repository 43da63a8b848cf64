"""Baselines and training for the eMDP: behaviour cloning, reference policies, γ-annealing,
closed-loop evaluation and Stable-Baselines3 glue.

The reference policies and evaluation need only numpy; behaviour cloning needs torch and the
training helpers and γ-annealing need stable-baselines3 (the ``train`` extra). Those are
imported on first use.
"""

from __future__ import annotations

from .. import registry
from .._lazy import lazy_getattr
from .evaluation import EpisodeResult, evaluation_pins, run_episodes, summarise
from .reference import (
    ConstantVelocityPolicy,
    ExpertReplayPolicy,
    RandomPolicy,
    idle_action,
    reference_policies,
)

__all__ = [
    "BCConfig",
    "BehaviourCloning",
    "ConstantVelocityPolicy",
    "EpisodeResult",
    "ExpertReplayPolicy",
    "GammaAnnealingCallback",
    "RandomPolicy",
    "driving_expert_pairs",
    "evaluation_pins",
    "expert_pairs",
    "game_expert_pairs",
    "idle_action",
    "reference_policies",
    "run_episodes",
    "set_gamma",
    "summarise",
]

# the loaders of the models the trainers save, in the one registry (emdp_drive.registry): the
# layout reads a model through them without importing the trainers; modules load on first use
registry.MODELS.register_lazy(".pt", "emdp_drive.baselines.bc:MODEL_FORMAT")
registry.POLICIES.register_lazy("residual", "emdp_drive.baselines.recipe:SavedRecipePolicy")
registry.POLICIES.register_lazy("plain", "emdp_drive.baselines.recipe:SavedRecipePolicy")

_LAZY = {
    "BCConfig": "bc",
    "BehaviourCloning": "bc",
    "driving_expert_pairs": "bc",
    "expert_pairs": "bc",
    "game_expert_pairs": "bc",
    "GammaAnnealingCallback": "gamma",
    "set_gamma": "gamma",
}


__getattr__ = lazy_getattr(__name__, _LAZY)
