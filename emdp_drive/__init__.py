"""emdp_drive: partial-simulation imitation learning (the expert-induced MDP) for driving and games.

Importing the package registers the gymnasium ids (``emdp_drive/EgoReplay-v0`` and one per
game) and nothing heavier: the names below are imported on first use, so a games user never
loads the driving env and ``import emdp_drive`` stays cheap.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from . import games as _games
from .envs import register

if TYPE_CHECKING:
    from .core import Demonstrations, LogDistance, StitchedSim, Transition
    from .ego_kernel import BicycleParams, KinematicBicycle
    from .envs.gym_env import EgoReplayEnv
    from .envs.task import DrivingTask
    from .errors import ActionError, ConfigError, EmdpError, LogFormatError
    from .log_replay import DrivingLog, load_log, to_demonstrations
    from .observation import ObservationConfig
    from .road import RoadGeometry

__version__ = "0.1.0"

_WHERE = {
    **dict.fromkeys(("Demonstrations", "LogDistance", "StitchedSim", "Transition"), "core"),
    **dict.fromkeys(("BicycleParams", "KinematicBicycle"), "ego_kernel"),
    "EgoReplayEnv": "envs.gym_env",
    "DrivingTask": "envs.task",
    **dict.fromkeys(("ActionError", "ConfigError", "EmdpError", "LogFormatError"), "errors"),
    **dict.fromkeys(("DrivingLog", "load_log", "to_demonstrations"), "log_replay"),
    "ObservationConfig": "observation",
    "RoadGeometry": "road",
}

__all__ = [
    "ActionError",
    "BicycleParams",
    "ConfigError",
    "Demonstrations",
    "DrivingLog",
    "DrivingTask",
    "EgoReplayEnv",
    "EmdpError",
    "KinematicBicycle",
    "LogDistance",
    "LogFormatError",
    "ObservationConfig",
    "RoadGeometry",
    "StitchedSim",
    "Transition",
    "__version__",
    "load_log",
    "register",
    "to_demonstrations",
]


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'emdp_drive' has no attribute {name!r}")
    return getattr(import_module(f".{module}", __name__), name)


register()
_games.register()
