"""Driving reward and termination terms for the eMDP: Eq. 5, App. C shaping, App. D termination.

Every term is a small frozen object with a ``name`` and ``__call__(transition) -> [B]`` (float64
reward or bool flag), batched over slots and vectorised over replayed vehicles. They read the
driving layout of :func:`emdp_drive.log_replay.to_demonstrations`: responsive ``[B, 4]`` =
(x, y, heading, speed); unresponsive ``x, y, heading, speed, length, width, valid`` ``[B, N]``
(the ego's own column already masked out); episode info ``ego_length``, ``ego_width`` ``[B]``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .core import LogDistance, Transition
from .errors import ConfigError
from .geometry import boxes_overlap, to_frame
from .registry import TERMS
from .road import RoadGeometry

__all__ = [
    "CollisionTermination",
    "DivergenceTermination",
    "LogDistance",
    "OffRoadTermination",
    "ProximityCost",
    "ego_collides",
    "position_log_distance",
    "state_log_distance",
]

STATE_DISTANCE_WEIGHTS = (1.0, 1.0, 20.0, 1.0)
"""Default weights of :func:`state_log_distance` on (x [m], y [m], heading [rad], speed [m/s]):
a heading error of 0.05 rad (3 degrees) weighs as much as 1 m, a speed error of 1 m/s as 1 m."""


def position_log_distance(scale: float = 1.0, heading_weight: float = 0.0) -> LogDistance:
    """Eq. 5 on the driving state: ``-scale * ||(dx, dy, heading_weight * dpsi)||`` [m]."""
    return LogDistance(
        weights=(1.0, 1.0, float(heading_weight), 0.0),
        angular=(False, False, True, False),
        scale=scale,
        name="log_distance",
    )


def state_log_distance(
    scale: float = 1.0, weights: Sequence[float] = STATE_DISTANCE_WEIGHTS
) -> LogDistance:
    """Eq. 5 on the whole responsive state, the driving default:
    ``-scale * ||(dx, dy, w_psi dpsi, w_v dv)||`` with ``weights`` = (w_x, w_y, w_psi [m/rad],
    w_v [s]); the heading difference is wrapped.

    A position-only distance sees the policy's acceleration only through a double integral
    (speed, then position): a wrong acceleration costs nothing on the step it is taken. The
    speed term pays for it at once, the heading term for steering likewise, which gives PPO a
    much less delayed credit signal. ADE/FDE stay the reported metrics (position only).
    """
    if len(tuple(weights)) != 4:
        raise ConfigError(f"state_log_distance: 'weights' must have 4 entries, got {weights}")
    return LogDistance(
        weights=tuple(float(w) for w in weights),
        angular=(False, False, True, False),
        scale=scale,
        name="log_distance",
    )


def ego_collides(
    ego: np.ndarray, ego_length: np.ndarray, ego_width: np.ndarray, others: Mapping[str, np.ndarray]
) -> np.ndarray:
    """``[B]`` bool: the ego box (``ego`` [B, 4]) overlaps any valid replayed box ([B, N])."""
    overlap = boxes_overlap(
        ego[:, 0:1],
        ego[:, 1:2],
        ego[:, 2:3],
        np.asarray(ego_length)[:, None],
        np.asarray(ego_width)[:, None],
        others["x"],
        others["y"],
        others["heading"],
        others["length"],
        others["width"],
    )
    return np.any(overlap & others["valid"], axis=1)


@dataclass(frozen=True, slots=True)
class CollisionTermination:
    """App. D: end the episode when the ego's box overlaps a replayed vehicle's box (SAT)."""

    name: str = "collision"

    def __call__(self, transition: Transition) -> np.ndarray:
        info = transition.episode_info
        return ego_collides(
            transition.responsive, info["ego_length"], info["ego_width"], transition.unresponsive
        )


@dataclass(frozen=True, slots=True)
class DivergenceTermination:
    """End the episode when the ego is farther than ``max_distance`` [m] from the logged ego."""

    max_distance: float = 10.0
    name: str = "divergence"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.max_distance) and self.max_distance > 0):
            raise ConfigError(
                f"DivergenceTermination: field 'max_distance' must be > 0 m, got {self.max_distance}"
            )

    def __call__(self, transition: Transition) -> np.ndarray:
        diff = transition.responsive[:, :2] - transition.expert[:, :2]
        return np.hypot(diff[:, 0], diff[:, 1]) > self.max_distance


@dataclass(frozen=True, slots=True)
class ProximityCost:
    """App. C: a cost for being closer than a safe gap to replayed vehicles.

    Ahead in the ego's path (a replayed vehicle whose box overlaps the ego's lateral extent plus
    ``lateral_margin``, in the ego frame), the bumper-to-bumper gap ``g`` is compared with the
    safe gap ``g_safe = min_gap + time_headway * v_ego``; beside the ego (longitudinal extents
    overlap), the lateral clearance is compared with ``min_lateral_gap``. The term is
    ``-weight * max_over_vehicles(violation)`` with each violation in [0, 1]:
    ``(g_safe - g) / g_safe`` clipped, so 1 means touching.

    Attributes:
        min_gap: standstill gap [m].
        time_headway: time gap [s] added per m/s of ego speed.
        min_lateral_gap: side clearance [m].
        lateral_margin: extra half-width [m] of the corridor that counts as "in the path".
        weight: reward per unit violation (> 0).
        name: key in ``info``.
    """

    min_gap: float = 2.0
    time_headway: float = 1.0
    min_lateral_gap: float = 0.5
    lateral_margin: float = 0.2
    weight: float = 1.0
    name: str = "proximity"

    def __post_init__(self) -> None:
        for field_name in (
            "min_gap",
            "time_headway",
            "min_lateral_gap",
            "lateral_margin",
            "weight",
        ):
            value = getattr(self, field_name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError(f"ProximityCost: field {field_name!r} must be >= 0, got {value}")
        if self.min_gap == 0 and self.time_headway == 0:
            raise ConfigError("ProximityCost: min_gap and time_headway cannot both be 0")

    def violation(self, transition: Transition) -> np.ndarray:
        """``[B]`` the largest gap violation in [0, 1]."""
        ego = transition.responsive
        others = transition.unresponsive
        info = transition.episode_info
        rel_x, rel_y = to_frame(ego[:, 0:1], ego[:, 1:2], ego[:, 2:3], others["x"], others["y"])
        half_len = (np.asarray(info["ego_length"])[:, None] + others["length"]) / 2
        half_wid = (np.asarray(info["ego_width"])[:, None] + others["width"]) / 2
        valid = others["valid"]
        ahead = valid & (rel_x > 0) & (np.abs(rel_y) < half_wid + self.lateral_margin)
        gap = rel_x - half_len
        safe = self.min_gap + self.time_headway * np.maximum(ego[:, 3:4], 0.0)
        longitudinal = np.where(ahead, np.clip((safe - gap) / np.maximum(safe, 1e-6), 0, 1), 0)
        beside = valid & (np.abs(rel_x) < half_len)
        side_gap = np.abs(rel_y) - half_wid
        lateral: np.ndarray | float = 0.0
        if self.min_lateral_gap > 0:
            lateral = np.where(
                beside, np.clip((self.min_lateral_gap - side_gap) / self.min_lateral_gap, 0, 1), 0
            )
        worst = np.maximum(longitudinal, lateral)
        return worst.max(axis=1) if worst.shape[1] else np.zeros(ego.shape[0])

    def __call__(self, transition: Transition) -> np.ndarray:
        return -self.weight * self.violation(transition)


class OffRoadTermination:
    """End the episode when the ego's centre is more than ``tolerance`` [m] outside every lane.

    ``roads`` holds one :class:`RoadGeometry` (or None: never off-road) per log, in the order
    of the logs given to the env; slots find theirs through ``episode_info["log_index"]``.
    """

    def __init__(
        self, roads: Sequence[RoadGeometry | None], tolerance: float = 0.5, name: str = "off_road"
    ) -> None:
        if not (np.isfinite(tolerance) and tolerance >= 0):
            raise ConfigError(f"OffRoadTermination: 'tolerance' must be >= 0 m, got {tolerance}")
        self.roads = list(roads)
        self.tolerance = float(tolerance)
        self.name = name

    def __call__(self, transition: Transition) -> np.ndarray:
        log_index = np.asarray(transition.episode_info["log_index"])
        out = np.zeros(log_index.shape[0], bool)
        for index in np.unique(log_index):  # one pass per distinct log, not per slot
            road = self.roads[int(index)] if int(index) < len(self.roads) else None
            if road is None:
                continue
            rows = log_index == index
            outside = road.distance_outside(transition.responsive[rows, :2])
            out[rows] = outside > self.tolerance
        return out


# the built-in terms in the one registry: saved layouts name them, with their parameters (the
# compiled step's forms are keyed by these names: emdp_drive.envs.compiled_terms.COMPILED_TERMS)
for _term in (LogDistance, ProximityCost, CollisionTermination, DivergenceTermination):
    TERMS.register(_term.__name__, _term, builtin=True)
del _term
