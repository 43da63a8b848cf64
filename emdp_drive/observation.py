"""The driving observation: its feature groups, their layout, and the batched NumPy reference.

One description serves every path: :class:`ObservationConfig` says which groups are on and
:meth:`ObservationConfig.layout` where each group starts in the ``[F]`` float32 vector; the
NumPy :func:`observe` below and the compiled step (``_fused``, which reads the starts from its
term vector) write the same columns, and policies that read features by name (the IDM
reference) use the same layout. The groups, in order:

``ego`` (5)
    speed, cos heading, sin heading, length, width.
``neighbors`` (8 K)
    the K nearest valid replayed vehicles within ``max_range``, nearest first, each as
    (x, y, vx, vy, heading, length, width, present) in the ego frame (+x ahead, +y left;
    velocities relative to the ego's, heading relative to the ego's, wrapped); empty rows zero.
``leaders`` (10, ``leader_features``)
    for the ego's lane band and the bands left and right of it: (gap, closing speed, present)
    of the nearest vehicle whose centre is ahead (gap = bumper-to-bumper distance, capped at
    ``max_range``, and ``max_range`` when there is none; closing speed = ego speed minus the
    leader's speed along the ego's heading), then the inverse time to collision [1/s] with the
    ego lane's leader, in [0, 5]. Bands are ``lane_width`` wide (the nearest lane's width
    when the road is known) and centred on the ego's lane centre line when the road is known,
    else on the ego.
``lane`` (4, ``lane_features``)
    the ego's signed offset from the nearest lane centre line (+ left of the lane's
    direction), the lane direction relative to the ego's heading [rad], the lane's half width,
    its speed limit (0 = unknown); see :func:`~emdp_drive.road.lane_features`.

Positions are divided by ``position_scale``, speeds by ``speed_scale``, sizes and lane
offsets by ``size_scale``, so every feature is O(1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .errors import ConfigError
from .geometry import to_frame, wrap_angle
from .road import LaneSegments, lane_features

__all__ = [
    "EGO_FEATURES",
    "LANE_FEATURES",
    "LEADER_FEATURES",
    "NEIGHBOR_FEATURES",
    "ObservationConfig",
    "leader_features",
    "observe",
]

EGO_FEATURES = ("speed", "cos_heading", "sin_heading", "length", "width")
NEIGHBOR_FEATURES = ("x", "y", "vx", "vy", "heading", "length", "width", "present")
LEADER_FEATURES = tuple(
    f"{band}_{name}"
    for band in ("lead", "left_lead", "right_lead")
    for name in ("gap", "closing", "present")
) + ("inverse_ttc",)
LANE_FEATURES = ("lane_offset", "lane_heading", "lane_half_width", "lane_speed_limit")
MAX_INVERSE_TTC = 5.0
"""Cap of the ``inverse_ttc`` feature [1/s] (a time to collision of 0.2 s)."""
MIN_TTC_GAP = 0.5
"""Gaps below this [m] count as this much in the inverse time to collision."""


@dataclass(frozen=True, slots=True)
class ObservationConfig:
    """What the policy sees (the groups of the module docstring); all features are divided by
    the scales below (set 1 for SI units).

    Attributes:
        num_neighbors: K.
        max_range: neighbours and leaders farther than this [m] are not observed.
        position_scale: divisor of positions and gaps [m].
        speed_scale: divisor of speeds, velocities and speed limits [m/s].
        size_scale: divisor of lengths, widths, lane offsets and lane half widths [m].
        leader_features: append the ``leaders`` group (10 features).
        lane_features: append the ``lane`` group (4 features); needs every log to carry a
            road. None (default) = on when every log of the task has one.
        lane_width: width [m] of the leader bands when the lane group is off.
    """

    num_neighbors: int = 8
    max_range: float = 100.0
    position_scale: float = 50.0
    speed_scale: float = 30.0
    size_scale: float = 5.0
    leader_features: bool = True
    lane_features: bool | None = None
    lane_width: float = 3.2

    def __post_init__(self) -> None:
        k = self.num_neighbors
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0:
            raise ConfigError(
                f"ObservationConfig: field 'num_neighbors' must be an integer >= 0, got {k!r}"
            )
        for name in ("max_range", "position_scale", "speed_scale", "size_scale", "lane_width"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.number):
                raise ConfigError(
                    f"ObservationConfig: field {name!r} must be a number > 0, got {value!r}"
                )
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"ObservationConfig: field {name!r} must be > 0, got {value}")
        for name in ("leader_features", "lane_features"):
            value = getattr(self, name)
            if not (isinstance(value, bool) or (name == "lane_features" and value is None)):
                raise ConfigError(
                    f"ObservationConfig: field {name!r} must be True or False, got {value!r}"
                )

    def resolved(self, has_road: bool) -> ObservationConfig:
        """This config with ``lane_features`` decided (None -> ``has_road``)."""
        if self.lane_features is None:
            return replace(self, lane_features=bool(has_road))
        return self

    def layout(self) -> dict[str, slice]:
        """Where each enabled group lies in the vector: ``{"ego", "neighbors", "leaders",
        "lane"} -> slice`` (groups that are off are absent)."""
        groups = [
            ("ego", len(EGO_FEATURES)),
            ("neighbors", len(NEIGHBOR_FEATURES) * int(self.num_neighbors)),
        ]
        if self.leader_features:
            groups.append(("leaders", len(LEADER_FEATURES)))
        if self.lane_features:
            groups.append(("lane", len(LANE_FEATURES)))
        out, start = {}, 0
        for name, size in groups:
            out[name] = slice(start, start + size)
            start += size
        return out

    def feature_names(self) -> list[str]:
        """The name of every column, in order (``neighbor3_vx`` for neighbour 3's vx)."""
        names = list(EGO_FEATURES)
        for j in range(int(self.num_neighbors)):
            names += [f"neighbor{j}_{name}" for name in NEIGHBOR_FEATURES]
        if self.leader_features:
            names += LEADER_FEATURES
        if self.lane_features:
            names += LANE_FEATURES
        return names

    def column(self, name: str) -> int:
        """The column of feature ``name`` (see :meth:`feature_names`)."""
        names = self.feature_names()
        if name not in names:
            raise ConfigError(
                f"ObservationConfig: no feature {name!r} in this layout (groups: "
                f"{', '.join(self.layout())}); turn its group on"
            )
        return names.index(name)

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return max((part.stop for part in self.layout().values()), default=0)


def leader_features(
    ego: np.ndarray,
    ego_length: np.ndarray,
    others: dict[str, np.ndarray],
    config: ObservationConfig,
    lane_offset: np.ndarray,
    band_width: np.ndarray,
) -> np.ndarray:
    """``[B, 10]`` float64 ``leaders`` group (module docstring) of egos ``[B, 4]`` (length
    ``[B]`` [m]) among ``others`` ``[B, N]``; bands ``band_width`` ``[B]`` [m] wide, the ego
    ``lane_offset`` ``[B]`` [m] left of its band's centre."""
    inv_pos, inv_speed = 1.0 / config.position_scale, 1.0 / config.speed_scale
    heading = ego[:, 2]
    cos_h, sin_h = np.cos(heading)[:, None], np.sin(heading)[:, None]
    dx = others["x"] - ego[:, 0:1]
    dy = others["y"] - ego[:, 1:2]
    along = dx * cos_h + dy * sin_h
    lateral = -dx * sin_h + dy * cos_h
    visible = others["valid"] & (dx * dx + dy * dy <= config.max_range**2) & (along > 0)
    band = np.floor((lateral + lane_offset[:, None]) / band_width[:, None] + 0.5)
    speed = ego[:, 3]
    capped = config.max_range * inv_pos
    out = np.zeros((ego.shape[0], len(LEADER_FEATURES)))
    rows = np.arange(ego.shape[0])
    for j, lane in enumerate((0.0, 1.0, -1.0)):  # three bands, not a loop over vehicles
        key = np.where(visible & (band == lane), along, np.inf)
        nearest = np.argmin(key, axis=1)  # the first minimum: ties by column
        present = np.isfinite(key[rows, nearest])
        length = np.asarray(others["length"], np.float64)[rows, nearest]
        gap = key[rows, nearest] - 0.5 * (np.asarray(ego_length, np.float64) + length)
        rel = np.asarray(others["heading"], np.float64)[rows, nearest] - heading
        closing = speed - np.asarray(others["speed"], np.float64)[rows, nearest] * np.cos(rel)
        out[:, 3 * j] = np.minimum(gap * inv_pos, capped)  # no leader: gap = inf -> capped
        out[:, 3 * j + 1] = np.where(present, closing * inv_speed, 0.0)
        out[:, 3 * j + 2] = present
        if j == 0:
            safe_gap = np.maximum(np.where(present, gap, 1.0), MIN_TTC_GAP)
            inverse_ttc = np.clip(closing / safe_gap, 0.0, MAX_INVERSE_TTC)
            out[:, 9] = np.where(present, inverse_ttc, 0.0)
    return out


def observe(
    ego: np.ndarray,
    ego_length: np.ndarray,
    ego_width: np.ndarray,
    others: dict[str, np.ndarray],
    config: ObservationConfig,
    out: np.ndarray | None = None,
    lanes: tuple[LaneSegments, np.ndarray] | None = None,
) -> np.ndarray:
    """Batched observation ``[B, config.size]`` float32 of ego ``[B, 4]`` among ``others``
    ``[B, N]``; ``lanes`` = (the roads' segments, each slot's road index ``[B]``) is needed
    for the lane group. ``config.lane_features`` must be decided (not None)."""
    if config.lane_features is None:
        config = config.resolved(lanes is not None)
    layout = config.layout()
    batch = ego.shape[0]
    k = config.num_neighbors
    if out is None:
        out = np.zeros((batch, config.size), np.float32)
    heading = ego[:, 2]
    # multiplied by reciprocals, as the compiled path does (the same float64 numbers)
    inv_pos, inv_speed = 1.0 / config.position_scale, 1.0 / config.speed_scale
    inv_size = 1.0 / config.size_scale
    out[:, 0] = ego[:, 3] * inv_speed
    out[:, 1] = np.cos(heading)
    out[:, 2] = np.sin(heading)
    out[:, 3] = np.asarray(ego_length) * inv_size
    out[:, 4] = np.asarray(ego_width) * inv_size
    lane_offset = np.zeros(batch)
    band_width = np.full(batch, float(config.lane_width))
    if config.lane_features:
        if lanes is None:
            raise ConfigError("observe: ObservationConfig(lane_features=True) needs 'lanes'")
        lane = lane_features(ego, lanes[0], np.asarray(lanes[1]))
        lane_offset, band_width = lane[:, 0].copy(), 2.0 * lane[:, 2]
        lane[:, 0] *= inv_size
        lane[:, 2] *= inv_size
        lane[:, 3] *= inv_speed
        out[:, layout["lane"]] = lane
    if config.leader_features:
        out[:, layout["leaders"]] = leader_features(
            ego, np.asarray(ego_length), others, config, lane_offset, band_width
        )
    if k == 0:
        return out
    rel_x, rel_y = to_frame(ego[:, 0:1], ego[:, 1:2], heading[:, None], others["x"], others["y"])
    # squared world-frame distance: the same ordering and rounding as the compiled path
    dist_sq = (others["x"] - ego[:, 0:1]) ** 2 + (others["y"] - ego[:, 1:2]) ** 2
    visible = others["valid"] & (dist_sq <= config.max_range**2)
    key = np.where(visible, dist_sq, np.inf)
    # nearest first, ties by vehicle column (a stable sort)
    nearest = np.argsort(key, axis=1, kind="stable")[:, :k]  # [B, min(K, N)]

    def pick(array: np.ndarray) -> np.ndarray:
        return np.take_along_axis(array, nearest, axis=1)

    present = pick(visible)
    rel_heading = wrap_angle(pick(np.asarray(others["heading"], np.float64)) - heading[:, None])
    speed = pick(np.asarray(others["speed"], np.float64))
    # other velocity in the ego frame minus the ego's own velocity (v_ego, 0)
    vx = speed * np.cos(rel_heading) - ego[:, 3:4]
    vy = speed * np.sin(rel_heading)
    features = np.stack(
        [
            pick(rel_x) * inv_pos,
            pick(rel_y) * inv_pos,
            vx * inv_speed,
            vy * inv_speed,
            rel_heading,
            pick(np.asarray(others["length"], np.float64)) * inv_size,
            pick(np.asarray(others["width"], np.float64)) * inv_size,
            np.ones_like(rel_heading),
        ],
        axis=-1,
    )
    features *= present[..., None]
    block = np.zeros((batch, k, len(NEIGHBOR_FEATURES)), np.float32)
    block[:, : features.shape[1]] = features
    out[:, layout["neighbors"]] = block.reshape(batch, -1)
    return out
