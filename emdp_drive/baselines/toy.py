"""A driving log produced by the kernel itself from a known expert controller.

Every vehicle is driven by :class:`~emdp_drive.ego_kernel.KinematicBicycle` with a controller
the observation can express: it relaxes its speed towards ``target_speed`` and its heading
towards the road direction (+x),

    a     = gain_speed * (target_speed - v)          [m/s^2]
    delta = -gain_heading * psi                      [rad]

so the expert's actions are known exactly (the inverse kernel recovers them), a policy of the
ego's observed speed and heading can reproduce them, and a constant-velocity policy cannot.
Tests and tiny learnability checks use it.
"""

from __future__ import annotations

import numpy as np

from ..driving_log import DrivingLog
from ..ego_kernel import BicycleParams, KinematicBicycle
from ..errors import ConfigError

__all__ = ["controller_actions", "kernel_log"]


def controller_actions(
    state: np.ndarray, target_speed: float, gain_speed: float, gain_heading: float
) -> np.ndarray:
    """``[B, 2]`` physical (acceleration, steering) of the expert controller at ``state`` [B, 4]."""
    state = np.asarray(state, np.float64)
    return np.stack(
        [gain_speed * (target_speed - state[:, 3]), -gain_heading * state[:, 2]], axis=-1
    )


def kernel_log(
    *,
    num_vehicles: int = 8,
    num_steps: int = 120,
    dt: float = 0.1,
    target_speed: float = 22.0,
    speed_range: tuple[float, float] = (14.0, 30.0),
    heading_range: float = 0.12,
    gain_speed: float = 0.6,
    gain_heading: float = 1.5,
    lane_spacing: float = 8.0,
    params: BicycleParams | None = None,
    seed: int = 0,
) -> tuple[DrivingLog, np.ndarray]:
    """Vehicles in their own lanes (``lane_spacing`` m apart), starting at uniform speeds in
    ``speed_range`` and headings in ``±heading_range``, each driven by the controller above
    through ``KinematicBicycle(params)`` (default lf = lr = 2.5 m, the given ``dt``).

    Returns the log (column 0 is the default ego) and the actions ``[T-1, N, 2]`` (physical)
    that produced it. The actions stay inside the kernel's limits, so none is clipped.
    """
    if num_vehicles < 1 or num_steps < 2:
        raise ConfigError("kernel_log: need num_vehicles >= 1 and num_steps >= 2")
    params = params or BicycleParams(dt=dt)
    if abs(params.dt - dt) > 1e-12:
        raise ConfigError(f"kernel_log: params.dt {params.dt} differs from dt {dt}")
    kernel = KinematicBicycle(params)
    rng = np.random.default_rng(seed)
    state = np.zeros((num_vehicles, 4))
    state[:, 1] = np.arange(num_vehicles) * lane_spacing
    state[:, 2] = rng.uniform(-heading_range, heading_range, num_vehicles)
    state[:, 3] = rng.uniform(*speed_range, num_vehicles)
    states = [state]
    actions = []
    for _ in range(num_steps - 1):
        action = controller_actions(state, target_speed, gain_speed, gain_heading)
        if (
            np.any(np.abs(action[:, 1]) > params.max_steer)
            or np.any(action[:, 0] > params.max_accel)
            or np.any(-action[:, 0] > params.max_brake)
        ):
            raise ConfigError(
                "kernel_log: the controller left the kernel's limits; lower the gains"
            )
        state = kernel.forward(state, action)
        states.append(state)
        actions.append(action)
    stacked = np.stack(states)  # [T, N, 4]
    log = DrivingLog.create(
        x=stacked[..., 0],
        y=stacked[..., 1],
        heading=stacked[..., 2],
        speed=stacked[..., 3],
        length=np.full(num_vehicles, params.lf + params.lr),
        width=np.full(num_vehicles, 1.8),
        valid=np.ones(stacked.shape[:2], bool),
        ids=[f"veh{i}" for i in range(num_vehicles)],
        dt=dt,
        ego="veh0",
        metadata={"source": "baselines.toy.kernel_log", "seed": seed, "units": "SI"},
    )
    return log, np.stack(actions)
