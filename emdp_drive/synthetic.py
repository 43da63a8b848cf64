"""Analytic driving logs: smooth multi-lane traffic with lane changes, exact derivatives.

These logs come from closed-form trajectories (not from a simulator): every vehicle follows
``x(t) = x_0 + S(t) + a_i sin(w t + phi_i) / w`` along a straight road with lanes at
``y = lane * lane_width``; lane changers move sideways on a smoothstep profile. Heading and speed
are the exact direction and magnitude of the velocity, so a kinematic bicycle can follow them.
They are what tests and the demo use when no simulator log is at hand.
"""

from __future__ import annotations

import numpy as np

from .driving_log import DrivingLog
from .errors import ConfigError
from .road import RoadGeometry

__all__ = ["lane_change_log"]


def _smoothstep(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``s(u) = 3u^2 - 2u^3`` on [0, 1] (clipped) and its derivative ``s'(u)``."""
    u = np.clip(u, 0.0, 1.0)
    return 3 * u**2 - 2 * u**3, 6 * u - 6 * u**2


def lane_change_log(
    *,
    num_lanes: int = 3,
    vehicles_per_lane: int = 4,
    duration: float = 30.0,
    dt: float = 0.1,
    lane_width: float = 3.5,
    base_speed: float = 25.0,
    lane_change_time: float = 4.0,
    seed: int = 0,
) -> DrivingLog:
    """A straight ``num_lanes`` road (its lanes in ``road``) with staggered traffic; ``"ego"``
    changes lanes twice.

    Vehicles in one lane are 45 m apart and lanes are staggered by 15 m, every vehicle's speed
    oscillates by at most 0.25 m/s around a shared profile, and lane changers move into the
    15 m gaps, so boxes (5 m x 1.8 m) never overlap. About a quarter of the other vehicles
    enter late or leave early (validity masks). Column 0 is the ego.

    Returns a :class:`DrivingLog` with ``T = round(duration / dt) + 1`` steps.
    """
    if num_lanes < 2:
        raise ConfigError(
            f"lane_change_log: 'num_lanes' must be >= 2 for lane changes, got {num_lanes}"
        )
    if vehicles_per_lane < 1 or duration <= 0 or dt <= 0 or base_speed <= 0:
        raise ConfigError(
            "lane_change_log: vehicles_per_lane, duration, dt and base_speed must be > 0"
        )
    rng = np.random.default_rng(seed)
    t = np.arange(round(duration / dt) + 1) * dt  # [T]
    # shared longitudinal profile S(t) with a gentle speed wave
    wave = 0.15
    shared_speed = base_speed + 1.5 * np.sin(wave * t)
    shared_pos = base_speed * t + 1.5 * (1 - np.cos(wave * t)) / wave

    lanes, offsets = [], []
    for lane in range(num_lanes):
        for i in range(vehicles_per_lane):
            lanes.append(lane)
            offsets.append(45.0 * i + 15.0 * lane)
    lanes_arr = np.array(lanes)
    offsets_arr = np.array(offsets, np.float64)
    num = len(lanes)
    # the ego starts in lane 0 at an offset of its own (15 m behind lane 1's first car)
    ego_lane, ego_offset = 0, 45.0 * vehicles_per_lane * 0.5 + 0.0
    lanes_arr = np.concatenate([[ego_lane], lanes_arr])
    offsets_arr = np.concatenate([[ego_offset], offsets_arr])
    keep = np.ones(num + 1, bool)
    # drop the lane-0 car that would share the ego's offset
    keep[1:] &= ~((lanes_arr[1:] == ego_lane) & (np.abs(offsets_arr[1:] - ego_offset) < 1e-6))
    lanes_arr, offsets_arr = lanes_arr[keep], offsets_arr[keep]
    num = lanes_arr.size

    amp = rng.uniform(0.0, 0.25, num)
    omega = rng.uniform(0.2, 0.4, num)
    phase = rng.uniform(0, 2 * np.pi, num)
    amp[0] = 0.2
    x = (
        offsets_arr
        + shared_pos[:, None]
        + amp * (np.sin(omega * t[:, None] + phase) - np.sin(phase)) / omega
    )
    vx = shared_speed[:, None] + amp * np.cos(omega * t[:, None] + phase)

    # lateral: lane centre plus lane changes (ego: left at 20 % of the log, back right at 60 %)
    y = np.broadcast_to(lanes_arr * lane_width, (t.size, num)).astype(np.float64).copy()
    vy = np.zeros_like(y)
    changes = [(0, 0.2 * duration, +1), (0, 0.6 * duration, -1)]
    others = rng.permutation(np.arange(1, num))
    for col in others[: max(1, num // 6)]:
        direction = 1 if lanes_arr[col] < num_lanes - 1 else -1
        changes.append((int(col), (0.25 + 0.5 * rng.random()) * duration, direction))
    for col, start, direction in changes:
        s, ds = _smoothstep((t - start) / lane_change_time)
        y[:, col] += direction * lane_width * s
        vy[:, col] += direction * lane_width * ds / lane_change_time

    heading = np.arctan2(vy, vx)
    speed = np.hypot(vx, vy)
    valid = np.ones_like(x, bool)
    for col in rng.permutation(np.arange(1, num))[: num // 4]:
        cut = int(rng.integers(t.size // 5, 4 * t.size // 5))
        if rng.random() < 0.5:
            valid[:cut, col] = False  # enters late
        else:
            valid[cut:, col] = False  # leaves early
    ids = ["ego"] + [f"veh{i}" for i in range(1, num)]
    # straight lanes along +x covering every position of the log, 50 m to spare
    ends = np.array([x.min() - 50.0, x.max() + 50.0])
    road = RoadGeometry(
        centerline=np.stack(
            [np.stack([ends, np.full(2, lane * lane_width)], -1) for lane in range(num_lanes)]
        ),
        point_valid=np.ones((num_lanes, 2), bool),
        width=np.full(num_lanes, lane_width),
        lane_ids=[f"lane_{lane}" for lane in range(num_lanes)],
    )
    return DrivingLog.create(
        x=x,
        y=y,
        heading=heading,
        speed=speed,
        length=np.full(num, 5.0),
        width=np.full(num, 1.8),
        valid=valid,
        ids=ids,
        dt=dt,
        ego="ego",
        metadata={"source": "synthetic.lane_change_log", "seed": seed, "units": "SI"},
        road=road,
    )
