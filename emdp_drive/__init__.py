"""emdp_drive: partial-simulation imitation learning (the expert-induced MDP) for driving and games.

Importing the package registers the gymnasium ids (``emdp_drive/EgoReplay-v0`` and one per
game, installed packages' games included) and nothing heavier: the names below are imported on
first use, so a games user never loads the driving env and ``import emdp_drive`` stays cheap.

Extension points (``docs/extending.md``): the contracts (``EgoKernel``, ``RewardTerm``,
``TerminationTerm``, ``ObservationFeature``, ``GamePort``) and one registry for all of them
(:mod:`emdp_drive.registry`: ``register_format``, ``register_kernel``, ``register_term``,
``register_feature``, ``register_game``, ``register_policy``, ``register_model_format``, or an
installed package's entry points).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import games as _games
from ._lazy import lazy_getattr
from .envs import register

if TYPE_CHECKING:
    from .core import (
        Demonstrations,
        LogDistance,
        RewardTerm,
        StitchedSim,
        TerminationTerm,
        Transition,
    )
    from .driving_log import DrivingLog
    from .ego_kernel import BicycleParams, EgoKernel, KinematicBicycle, Unicycle, UnicycleParams
    from .envs.config import TaskConfig
    from .envs.gym_env import EgoReplayEnv
    from .envs.task import DrivingTask
    from .errors import ActionError, ConfigError, EmdpError, LogFormatError
    from .features import FeatureInputs, ObservationFeature
    from .games.base import GamePort
    from .games.env import GameEnv
    from .log_replay import to_demonstrations
    from .observation import ObservationConfig
    from .registry import (
        register_feature,
        register_format,
        register_game,
        register_kernel,
        register_model_format,
        register_policy,
        register_term,
    )
    from .road import RoadGeometry
    from .sources.detect import load_log

__version__ = "0.1.0"

__all__ = [
    "ActionError",
    "BicycleParams",
    "ConfigError",
    "Demonstrations",
    "DrivingLog",
    "DrivingTask",
    "EgoKernel",
    "EgoReplayEnv",
    "EmdpError",
    "FeatureInputs",
    "GameEnv",
    "GamePort",
    "KinematicBicycle",
    "LogDistance",
    "LogFormatError",
    "ObservationConfig",
    "ObservationFeature",
    "RewardTerm",
    "RoadGeometry",
    "StitchedSim",
    "TaskConfig",
    "TerminationTerm",
    "Transition",
    "Unicycle",
    "UnicycleParams",
    "__version__",
    "load_log",
    "register",
    "register_feature",
    "register_format",
    "register_game",
    "register_kernel",
    "register_model_format",
    "register_policy",
    "register_term",
    "to_demonstrations",
]

_WHERE = {
    **dict.fromkeys(
        (
            "Demonstrations",
            "LogDistance",
            "RewardTerm",
            "StitchedSim",
            "TerminationTerm",
            "Transition",
        ),
        "core",
    ),
    **dict.fromkeys(
        ("BicycleParams", "EgoKernel", "KinematicBicycle", "Unicycle", "UnicycleParams"),
        "ego_kernel",
    ),
    "EgoReplayEnv": "envs.gym_env",
    "DrivingTask": "envs.task",
    "TaskConfig": "envs.config",
    **dict.fromkeys(("ActionError", "ConfigError", "EmdpError", "LogFormatError"), "errors"),
    **dict.fromkeys(("FeatureInputs", "ObservationFeature"), "features"),
    "GamePort": "games.base",
    "GameEnv": "games.env",
    "DrivingLog": "driving_log",
    "load_log": "sources.detect",
    "to_demonstrations": "log_replay",
    "ObservationConfig": "observation",
    **{name: "registry" for name in __all__ if name.startswith("register_")},
    "RoadGeometry": "road",
}


__getattr__ = lazy_getattr(__name__, _WHERE)


def __dir__() -> list[str]:
    """The public names (``__all__``) and the subpackages, not this module's helpers."""
    return sorted({*__all__, "games", "envs", "registry"})


register()
_games.register()
