"""Small logs the tests build themselves (no simulator): straight roads, kernel-made paths."""

from __future__ import annotations

import numpy as np

from emdp_drive.ego_kernel import BicycleParams, KinematicBicycle
from emdp_drive.log_replay import DrivingLog


def straight_log(
    num_steps: int = 50,
    num_vehicles: int = 3,
    dt: float = 0.1,
    speed: float = 10.0,
    lane_gap: float = 4.0,
) -> DrivingLog:
    """Vehicles 10 m apart at constant speed along +x, each ``lane_gap`` [m] left of the last."""
    t = np.arange(num_steps)[:, None] * dt
    x = speed * t + 10.0 * np.arange(num_vehicles)[None, :]
    y = np.broadcast_to(lane_gap * np.arange(num_vehicles), (num_steps, num_vehicles))
    zeros = np.zeros((num_steps, num_vehicles))
    return DrivingLog.create(
        x=x,
        y=y,
        heading=zeros,
        speed=zeros + speed,
        length=np.full(num_vehicles, 4.5),
        width=np.full(num_vehicles, 1.8),
        valid=np.ones((num_steps, num_vehicles), bool),
        ids=[f"car{i}" for i in range(num_vehicles)],
        dt=dt,
    )


def kernel_log(actions: np.ndarray, start: np.ndarray, params: BicycleParams) -> np.ndarray:
    """States ``[T + 1, 4]`` produced by the kernel from ``start`` [4] under ``actions`` [T, 2]."""
    kernel = KinematicBicycle(params)
    states = [np.asarray(start, np.float64)]
    for action in actions:
        states.append(kernel.forward(states[-1][None], action[None])[0])
    return np.stack(states)
