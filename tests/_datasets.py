"""Ground-truth traffic the dataset-reader tests write into each format's files.

Every test builds the same small scene in project coordinates (box centre, radians CCW from +x,
metres, seconds), writes it in a dataset's own layout and conventions, reads it back and
compares. The ego is made by the kinematic bicycle itself (lf = lr = half its length, the env's
default kernel), so its expert replay must be exact up to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from _logs import kernel_log

from emdp_drive.ego_kernel import BicycleParams


@dataclass(frozen=True)
class Scene:
    """``[T, N]`` arrays of N road users over T steps of ``dt`` [s] (box centre, radians)."""

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    length: np.ndarray  # [N]
    width: np.ndarray  # [N]
    valid: np.ndarray
    ids: tuple[int, ...]
    kinds: tuple[str, ...]  # vehicle / pedestrian / cyclist
    dt: float

    @property
    def num_steps(self) -> int:
        return int(self.valid.shape[0])


def scene(num_steps: int = 60, dt: float = 0.1, *, heading0: float = 0.3) -> Scene:
    """An ego changing lanes (kernel-made, starting at ``heading0`` [rad]), a car ahead, a
    pedestrian that leaves and comes back (a validity gap), a cyclist."""
    length = np.array([4.6, 4.2, 0.8, 1.8])
    width = np.array([1.9, 1.8, 0.8, 0.7])
    params = BicycleParams(lf=length[0] / 2, lr=length[0] / 2, dt=dt)
    steps = num_steps - 1
    t = np.arange(steps) * dt
    steer = 0.03 * np.sin(2 * np.pi * t / (steps * dt))
    accel = 0.5 * np.cos(np.pi * t / (steps * dt))
    ego = kernel_log(np.stack([accel, steer], -1), np.array([10.0, -5.0, heading0, 12.0]), params)
    beta = np.arctan(0.5 * np.tan(np.concatenate([steer, steer[-1:]])))
    time = np.arange(num_steps) * dt
    x = np.zeros((num_steps, 4))
    y = np.zeros((num_steps, 4))
    heading = np.zeros((num_steps, 4))
    speed = np.zeros((num_steps, 4))
    motion = np.zeros((num_steps, 4))
    x[:, 0], y[:, 0], heading[:, 0], speed[:, 0] = ego.T
    motion[:, 0] = ego[:, 2] + beta
    # a car 30 m ahead of the ego's start along heading0, at 14 m/s
    c, s = np.cos(heading0), np.sin(heading0)
    x[:, 1] = 10.0 + (30.0 + 14.0 * time) * c
    y[:, 1] = -5.0 + (30.0 + 14.0 * time) * s
    heading[:, 1] = motion[:, 1] = heading0
    speed[:, 1] = 14.0
    # a pedestrian walking along +y at 1.2 m/s, far from the road
    x[:, 2] = -40.0
    y[:, 2] = -20.0 + 1.2 * time
    heading[:, 2] = motion[:, 2] = np.pi / 2
    speed[:, 2] = 1.2
    # a cyclist heading west (heading near pi) at 5 m/s
    x[:, 3] = 80.0 - 5.0 * time
    y[:, 3] = 60.0
    heading[:, 3] = motion[:, 3] = np.pi - 0.01
    speed[:, 3] = 5.0
    valid = np.ones((num_steps, 4), bool)
    valid[num_steps // 3 : num_steps // 2, 2] = False
    return Scene(
        x=x,
        y=y,
        heading=heading,
        speed=speed,
        vx=speed * np.cos(motion),
        vy=speed * np.sin(motion),
        length=length,
        width=width,
        valid=valid,
        ids=(101, 7, 55, 9),
        kinds=("vehicle", "vehicle", "pedestrian", "cyclist"),
        dt=dt,
    )


def wrap(angle: np.ndarray) -> np.ndarray:
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def expert_replay_errors(log, ego=None) -> np.ndarray:
    """Per-step distance [m] between the simulated ego under ``env.expert_action()`` and the log."""
    from emdp_drive import EgoReplayEnv

    env = EgoReplayEnv(log, ego=ego, terminations=(), seed=0)
    env.reset(options={"episode": 0, "start": 0})
    errors = []
    while True:
        _, _, terminated, truncated, info = env.step(env.expert_action())
        errors.append(float(np.hypot(*(info["ego"][:2] - info["expert"][:2]))))
        if terminated or truncated:
            return np.array(errors)


def check_envs(log) -> None:
    """gymnasium's and SB3's env checkers on an env over ``log``."""
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    from emdp_drive import EgoReplayEnv

    check_env(EgoReplayEnv(log, seed=0), skip_render_check=True)
    sb3_check_env(EgoReplayEnv(log, seed=0), warn=True)


WAYMO_INVALID = -10000.0
"""What the WOMD-to-JSON converters write at unobserved steps."""


def waymo_objects(truth: Scene, id_offset: int = 0) -> list[dict]:
    """The scene's road users as the ``objects`` of a WOMD JSON scenario (Nocturne / GPUDrive
    layout): one object per track, per-step lists, placeholders at unobserved steps."""
    objects = []
    for n in range(truth.valid.shape[1]):
        valid = truth.valid[:, n]

        def pick(values, valid=valid):
            return np.where(valid, values, WAYMO_INVALID).tolist()

        objects.append(
            {
                "id": id_offset + int(truth.ids[n]),
                "type": truth.kinds[n],
                "length": float(truth.length[n]),
                "width": float(truth.width[n]),
                "height": 1.5,
                "position": [
                    {"x": x, "y": y, "z": 0.0}
                    for x, y in zip(pick(truth.x[:, n]), pick(truth.y[:, n]), strict=True)
                ],
                "heading": pick(truth.heading[:, n]),
                "velocity": [
                    {"x": x, "y": y}
                    for x, y in zip(pick(truth.vx[:, n]), pick(truth.vy[:, n]), strict=True)
                ],
                "valid": valid.tolist(),
                "goalPosition": {"x": 0.0, "y": 0.0, "z": 0.0},
                "mark_as_expert": False,
            }
        )
    return objects
