"""emdp_drive: partial-simulation imitation learning (the expert-induced MDP) for driving and games."""

from __future__ import annotations

from . import games as _games
from .core import Demonstrations, LogDistance, StitchedSim, Transition
from .ego_kernel import BicycleParams, KinematicBicycle
from .envs.gym_env import EgoReplayEnv, register
from .envs.task import DrivingTask
from .errors import ActionError, ConfigError, EmdpError, LogFormatError
from .log_replay import DrivingLog, load_log, to_demonstrations
from .observation import ObservationConfig
from .road import RoadGeometry

__version__ = "0.1.0"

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

register()
_games.register()
