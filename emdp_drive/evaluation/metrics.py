"""Scenario regression metrics: batched over B rollouts of T steps, computed from a :class:`Rollout`.

Every metric is a pure function of arrays, vectorised over rollouts, steps and other vehicles.
The definitions follow two public conventions (see ``docs/evaluation.md``):

* **Waymax** (``waymax/metrics``): the *log divergence* is the plain L2 distance between the
  simulated and the logged ego position at the same step; *overlap* is a separating-axis test on
  oriented boxes that counts only strict penetration (touching is not a collision); *off-road*
  looks at the box corners, not just the centre; *progression* is arc length along the logged
  path relative to the logged run.
* **nuPlan** (``nuplan/planning/simulation/metrics``, thresholds in its
  ``simulation_metric`` configs): time-to-collision projects the ego and the agents forward at
  constant velocity (horizon 3 s, fail below 0.95 s); drivable-area compliance tolerates 0.3 m;
  progress is a ratio to the expert's progress (fail below 0.2) and is not scored when the
  expert itself moves less than 2 m; comfort bounds are lon. accel in [-4.05, 2.40] m/s^2,
  |lat. accel| <= 4.89 m/s^2, |lon. jerk| <= 4.13 m/s^3, |yaw rate| <= 0.95 rad/s,
  |yaw accel| <= 1.93 rad/s^2.

Where we differ we say so in the function's docstring (e.g. our TTC is the exact first contact
time of the two constant-velocity boxes rather than a sampled one; derivatives are plain finite
differences without nuPlan's Savitzky-Golay smoothing).

Shapes: B rollouts, T steps, N other vehicles. Units: metres, seconds, radians.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..geometry import box_corners, boxes_overlap, to_frame, wrap_angle
from ..road import RoadGeometry

__all__ = [
    "Check",
    "ComfortLimits",
    "Metrics",
    "Rollout",
    "Thresholds",
    "box_distance",
    "compute_metrics",
    "time_to_collision",
]

OTHER_FIELDS = ("x", "y", "heading", "speed", "length", "width", "valid")
"""Arrays of :attr:`Rollout.others`, each ``[B, T, N]``."""


# --------------------------------------------------------------------------------------------
# Rollout
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Rollout:
    """B closed-loop rollouts of up to T steps, as a struct of arrays.

    Step 0 is the scenario's start state (the ego starts on the logged expert). A rollout may end
    before the scenario does (a collision terminated it): ``valid`` marks the steps the ego was
    simulated, ``expert_valid`` the steps the scenario lasts; ``valid`` implies ``expert_valid``.
    The expert and the other vehicles are stored for every scenario step, so progress can be
    compared with the expert's whole run.

    Attributes:
        ego: ``[B, T, 4]`` float64 simulated ego (x [m], y [m], heading [rad], speed [m/s]).
        expert: ``[B, T, 4]`` float64 logged expert ego, same layout.
        others: name -> ``[B, T, N]`` replayed vehicles (:data:`OTHER_FIELDS`: x, y [m],
            heading [rad], speed [m/s], length, width [m], valid bool; the ego's own logged
            column is not among them).
        valid: ``[B, T]`` bool, the ego was simulated at that step.
        expert_valid: ``[B, T]`` bool, the step belongs to the scenario.
        dt: step [s].
        ego_length: ``[B]`` ego box length [m].
        ego_width: ``[B]`` ego box width [m].
    """

    ego: np.ndarray
    expert: np.ndarray
    others: Mapping[str, np.ndarray]
    valid: np.ndarray
    expert_valid: np.ndarray
    dt: float
    ego_length: np.ndarray
    ego_width: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "ego", np.asarray(self.ego, np.float64))
        object.__setattr__(self, "expert", np.asarray(self.expert, np.float64))
        object.__setattr__(self, "others", {k: np.asarray(v) for k, v in self.others.items()})
        object.__setattr__(self, "valid", np.asarray(self.valid, bool))
        object.__setattr__(self, "expert_valid", np.asarray(self.expert_valid, bool))
        object.__setattr__(self, "ego_length", np.asarray(self.ego_length, np.float64))
        object.__setattr__(self, "ego_width", np.asarray(self.ego_width, np.float64))
        self.validate()

    @property
    def batch_size(self) -> int:
        """B."""
        return int(self.ego.shape[0])

    @property
    def num_steps(self) -> int:
        """T."""
        return int(self.ego.shape[1])

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the field when shapes or values break the contract."""
        if self.ego.ndim != 3 or self.ego.shape[2] != 4:
            raise ConfigError(
                f"Rollout: field 'ego' must have shape [B, T, 4], got {self.ego.shape}"
            )
        batch, steps = self.ego.shape[:2]
        if self.expert.shape != self.ego.shape:
            raise ConfigError(
                f"Rollout: field 'expert' must have shape {self.ego.shape} like 'ego', got "
                f"{self.expert.shape}"
            )
        for name in ("valid", "expert_valid"):
            if getattr(self, name).shape != (batch, steps):
                raise ConfigError(
                    f"Rollout: field {name!r} must have shape [B, T] = {(batch, steps)}"
                )
        for name in ("ego_length", "ego_width"):
            value = getattr(self, name)
            if value.shape != (batch,) or not np.all(value > 0):
                raise ConfigError(f"Rollout: field {name!r} must be [B] positive sizes [m]")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ConfigError(
                f"Rollout: field 'dt' must be a positive number of seconds, got {self.dt}"
            )
        missing = [k for k in OTHER_FIELDS if k not in self.others]
        if missing:
            raise ConfigError(
                f"Rollout: field 'others' lacks {missing}; give all of {OTHER_FIELDS}"
            )
        shape = self.others["valid"].shape
        if len(shape) != 3 or shape[:2] != (batch, steps):
            raise ConfigError(f"Rollout: others['valid'] must have shape [B, T, N], got {shape}")
        for key in OTHER_FIELDS:
            if self.others[key].shape != shape:
                raise ConfigError(f"Rollout: others[{key!r}] must have shape {shape}")
        if self.others["valid"].dtype != bool:
            raise ConfigError("Rollout: others['valid'] must be boolean")
        if np.any(self.valid & ~self.expert_valid):
            raise ConfigError("Rollout: 'valid' marks steps outside the scenario ('expert_valid')")
        if not (np.all(np.isfinite(self.ego)) and np.all(np.isfinite(self.expert))):
            raise ConfigError("Rollout: 'ego' and 'expert' must be finite (pad with finite values)")

    def select(self, rows: Sequence[int] | np.ndarray | slice) -> Rollout:
        """The sub-batch of rollouts ``rows`` (indices or a slice), trimmed to its longest run."""
        index = np.arange(self.batch_size)[rows] if isinstance(rows, slice) else np.asarray(rows)
        index = np.atleast_1d(index)
        last = int(np.max(np.flatnonzero(self.expert_valid[index].any(axis=0)), initial=0)) + 1
        return Rollout(
            ego=self.ego[index, :last],
            expert=self.expert[index, :last],
            others={k: v[index, :last] for k, v in self.others.items()},
            valid=self.valid[index, :last],
            expert_valid=self.expert_valid[index, :last],
            dt=self.dt,
            ego_length=self.ego_length[index],
            ego_width=self.ego_width[index],
        )


# --------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------


def _point_segment_distance(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Distance [m] from points ``[..., 2]`` to segments ``[..., 2]`` (broadcast)."""
    seg = end - start
    length2 = np.maximum(np.sum(seg * seg, axis=-1), 1e-12)
    u = np.clip(np.sum((points - start) * seg, axis=-1) / length2, 0.0, 1.0)
    closest = start + u[..., None] * seg
    return np.linalg.norm(points - closest, axis=-1)


def box_distance(
    x1: np.ndarray,
    y1: np.ndarray,
    heading1: np.ndarray,
    length1: np.ndarray,
    width1: np.ndarray,
    x2: np.ndarray,
    y2: np.ndarray,
    heading2: np.ndarray,
    length2: np.ndarray,
    width2: np.ndarray,
) -> np.ndarray:
    """Euclidean clearance [m] between two oriented boxes (0 where they overlap); broadcasts.

    For two disjoint convex polygons the closest pair of points has a vertex of one polygon on
    it, so the clearance is the smallest of the 32 corner-to-edge distances (4 corners of each
    box against the 4 edges of the other).
    """
    corners1 = box_corners(x1, y1, heading1, length1, width1)  # [..., 4, 2]
    corners2 = box_corners(x2, y2, heading2, length2, width2)
    corners1, corners2 = np.broadcast_arrays(corners1, corners2)

    def corner_to_edges(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
        start = polygon[..., None, :, :]  # [..., 1, 4, 2] edge k: corner k -> corner k+1
        end = np.roll(polygon, -1, axis=-2)[..., None, :, :]
        return _point_segment_distance(points[..., :, None, :], start, end).min(axis=(-1, -2))

    clearance = np.minimum(corner_to_edges(corners1, corners2), corner_to_edges(corners2, corners1))
    overlap = boxes_overlap(x1, y1, heading1, length1, width1, x2, y2, heading2, length2, width2)
    return np.where(overlap, 0.0, clearance)


def _nearest_clearance(
    ex: np.ndarray,
    ey: np.ndarray,
    eh: np.ndarray,
    el: np.ndarray,
    ew: np.ndarray,
    ox: np.ndarray,
    oy: np.ndarray,
    oh: np.ndarray,
    ol: np.ndarray,
    ow: np.ndarray,
    present: np.ndarray,
) -> np.ndarray:
    """``[B, T]`` smallest :func:`box_distance` [m] from the ego (``[B, T, 1]`` poses, ``[B, 1,
    1]`` sizes) to the present others (``[B, T, N]``); inf with none. Exact, measuring only the
    pairs that can be nearest: a clearance lies between the centre distance minus both
    half-diagonals and the centre distance itself."""
    centre = np.hypot(ox - ex, oy - ey)
    reach = 0.5 * np.hypot(el, ew) + 0.5 * np.hypot(ol, ow)
    upper = np.where(present, centre, np.inf).min(axis=2, keepdims=True, initial=np.inf)
    b, t, n = np.nonzero(present & (centre - reach <= upper))
    gap = np.full(present.shape[:2], np.inf)
    if b.size:
        size = (b, np.zeros_like(t), np.zeros_like(n))
        values = box_distance(
            ex[b, t, 0], ey[b, t, 0], eh[b, t, 0], el[size], ew[size],
            ox[b, t, n], oy[b, t, n], oh[b, t, n], ol[b, t, n], ow[b, t, n],
        )  # fmt: skip
        np.minimum.at(gap, (b, t), values)
    return gap


def time_to_collision(
    x1: np.ndarray,
    y1: np.ndarray,
    heading1: np.ndarray,
    speed1: np.ndarray,
    length1: np.ndarray,
    width1: np.ndarray,
    x2: np.ndarray,
    y2: np.ndarray,
    heading2: np.ndarray,
    speed2: np.ndarray,
    length2: np.ndarray,
    width2: np.ndarray,
    horizon: float = 3.0,
) -> np.ndarray:
    """First time [s] at which two boxes moving at constant velocity overlap; ``inf`` if never
    within ``horizon`` [s]; 0 when they overlap now. Broadcasts.

    Each box keeps its heading and moves at ``speed`` along it (nuPlan's constant-velocity
    projection). With the relative position ``d(t) = d0 + w t``, the boxes overlap at ``t`` iff
    on each of the four separating axes ``u`` (two edge normals per box)
    ``|d0.u + t w.u| < R_u``, with ``R_u`` the sum of the boxes' half extents along ``u``. Each
    axis gives an open interval of ``t``; their intersection is the overlap interval and its
    start (clipped at 0) is the TTC. nuPlan samples the projection every 0.1 s; this is the
    exact contact time of the same model.
    """
    c1, s1 = np.cos(heading1), np.sin(heading1)
    c2, s2 = np.cos(heading2), np.sin(heading2)
    dx = np.asarray(x2, np.float64) - x1
    dy = np.asarray(y2, np.float64) - y1
    wx = speed2 * c2 - speed1 * c1
    wy = speed2 * s2 - speed1 * s1
    hl1, hw1 = np.asarray(length1) / 2, np.asarray(width1) / 2
    hl2, hw2 = np.asarray(length2) / 2, np.asarray(width2) / 2
    cos_rel = np.abs(c1 * c2 + s1 * s2)
    sin_rel = np.abs(s1 * c2 - c1 * s2)
    axes = (
        (c1, s1, hl1 + hl2 * cos_rel + hw2 * sin_rel),
        (-s1, c1, hw1 + hl2 * sin_rel + hw2 * cos_rel),
        (c2, s2, hl2 + hl1 * cos_rel + hw1 * sin_rel),
        (-s2, c2, hw2 + hl1 * sin_rel + hw1 * cos_rel),
    )
    shape = np.broadcast_shapes(np.shape(dx), np.shape(wx), np.shape(hl1), np.shape(hl2))
    lower = np.full(shape, -np.inf)
    upper = np.full(shape, np.inf)
    for ux, uy, reach in axes:  # four axes, not vehicles
        position = dx * ux + dy * uy
        rate = wx * ux + wy * uy
        still = np.abs(rate) < 1e-12
        safe_rate = np.where(still, 1.0, rate)
        enter = (-reach - position) / safe_rate
        leave = (reach - position) / safe_rate
        low = np.where(
            still, np.where(np.abs(position) < reach, -np.inf, np.inf), np.minimum(enter, leave)
        )
        high = np.where(
            still, np.where(np.abs(position) < reach, np.inf, -np.inf), np.maximum(enter, leave)
        )
        lower = np.maximum(lower, low)
        upper = np.minimum(upper, high)
    first = np.maximum(lower, 0.0)
    hit = (lower < upper) & (upper > 0.0) & (first <= horizon)
    return np.where(hit, first, np.inf)


# --------------------------------------------------------------------------------------------
# Limits and thresholds
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ComfortLimits:
    """Comfort bounds (defaults: nuPlan's ``ego_is_comfortable`` configuration).

    Attributes:
        min_lon_accel: strongest allowed braking [m/s^2] (negative).
        max_lon_accel: strongest allowed acceleration [m/s^2].
        max_abs_lat_accel: lateral acceleration magnitude [m/s^2].
        max_abs_lon_jerk: longitudinal jerk magnitude [m/s^3].
        max_abs_yaw_rate: yaw rate magnitude [rad/s].
        max_abs_yaw_accel: yaw acceleration magnitude [rad/s^2].
    """

    min_lon_accel: float = -4.05
    max_lon_accel: float = 2.40
    max_abs_lat_accel: float = 4.89
    max_abs_lon_jerk: float = 4.13
    max_abs_yaw_rate: float = 0.95
    max_abs_yaw_accel: float = 1.93


@dataclass(frozen=True, slots=True)
class Check:
    """One threshold check of one scenario.

    Attributes:
        name: the threshold's name (a :class:`Thresholds` field).
        metric: the metric it reads (a :class:`Metrics` field).
        value: the metric's value.
        limit: the threshold.
        passed: whether the value is within the threshold.
    """

    name: str
    metric: str
    value: float
    limit: float
    passed: bool


# (threshold field, metric field, bound): "upper" passes when value <= limit, "lower" when >=
_CHECKS: tuple[tuple[str, str, str], ...] = (
    ("max_ade", "ade", "upper"),
    ("max_fde", "fde", "upper"),
    ("max_lateral_deviation", "max_lateral_deviation", "upper"),
    ("min_ttc", "min_ttc", "lower"),
    ("min_gap", "min_gap", "lower"),
    ("min_progress", "progress", "lower"),
    ("max_off_road", "max_off_road", "upper"),
    ("max_lon_accel", "max_lon_accel", "upper"),
    ("min_lon_accel", "min_lon_accel", "lower"),
    ("max_abs_lat_accel", "max_abs_lat_accel", "upper"),
    ("max_abs_lon_jerk", "max_abs_lon_jerk", "upper"),
    ("max_abs_yaw_rate", "max_abs_yaw_rate", "upper"),
    ("max_abs_yaw_accel", "max_abs_yaw_accel", "upper"),
)


@dataclass(frozen=True, slots=True)
class Thresholds:
    """Pass/fail limits of a scenario; a field left None is reported but not checked.

    Attributes:
        allow_collision: when False (default) any collision fails the scenario.
        max_ade: average displacement error [m].
        max_fde: final displacement error [m].
        max_lateral_deviation: largest |lateral offset| from the expert, in its frame [m].
        min_ttc: smallest time-to-collision [s] (nuPlan: 0.95).
        min_gap: smallest box clearance to another vehicle [m].
        min_progress: progress along the expert path / the expert's (nuPlan: 0.2).
        max_off_road: largest distance of a box corner outside every lane [m] (nuPlan: 0.3).
        max_lon_accel, min_lon_accel: longitudinal acceleration bounds [m/s^2].
        max_abs_lat_accel: lateral acceleration [m/s^2].
        max_abs_lon_jerk: longitudinal jerk [m/s^3].
        max_abs_yaw_rate: yaw rate [rad/s].
        max_abs_yaw_accel: yaw acceleration [rad/s^2].
    """

    allow_collision: bool = False
    max_ade: float | None = None
    max_fde: float | None = None
    max_lateral_deviation: float | None = None
    min_ttc: float | None = None
    min_gap: float | None = None
    min_progress: float | None = None
    max_off_road: float | None = None
    max_lon_accel: float | None = None
    min_lon_accel: float | None = None
    max_abs_lat_accel: float | None = None
    max_abs_lon_jerk: float | None = None
    max_abs_yaw_rate: float | None = None
    max_abs_yaw_accel: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.allow_collision, (bool, np.bool_)):
            raise ConfigError(
                f"Thresholds: field 'allow_collision' must be true or false, got {self.allow_collision!r}"
            )
        for name, _, _ in _CHECKS:
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(
                value, (int, float, np.floating, np.integer)
            ):
                raise ConfigError(f"Thresholds: field {name!r} must be a number, got {value!r}")
            if not np.isfinite(value):
                raise ConfigError(f"Thresholds: field {name!r} must be finite, got {value}")
            object.__setattr__(self, name, float(value))

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Every threshold name (the keys a suite file may use)."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], source: str = "thresholds") -> Thresholds:
        """Build from a mapping (a TOML table); unknown keys raise :class:`ConfigError` naming
        ``source`` and listing the valid names."""
        known = set(cls.field_names())
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(
                f"{source}: unknown threshold {unknown[0]!r}; valid names are "
                f"{', '.join(cls.field_names())}"
            )
        try:
            return cls(**dict(values))
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}") from None

    @classmethod
    def nuplan(cls) -> Thresholds:
        """nuPlan's closed-loop limits: TTC 0.95 s, off-road 0.3 m, progress 0.2, comfort (every
        :class:`ComfortLimits` bound, under the same name)."""
        return cls(min_ttc=0.95, max_off_road=0.3, min_progress=0.2, **asdict(ComfortLimits()))

    def merged(self, overrides: Mapping[str, Any], source: str = "thresholds") -> Thresholds:
        """A copy with ``overrides`` (a mapping of field -> value) applied."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        unknown = sorted(set(overrides) - set(values))
        if unknown:
            return Thresholds.from_mapping(overrides, source)  # raises with the valid names
        values.update(overrides)
        return Thresholds.from_mapping(values, source)

    def check(self, metrics: Mapping[str, float]) -> list[Check]:
        """The checks of one scenario's metric row (``Metrics.row``)."""
        out = []
        if not self.allow_collision:
            collided = float(metrics["collided"])
            out.append(Check("allow_collision", "collided", collided, 0.0, collided == 0.0))
        for name, metric, bound in _CHECKS:
            limit = getattr(self, name)
            if limit is None:
                continue
            value = float(metrics[metric])
            passed = value <= limit if bound == "upper" else value >= limit
            out.append(Check(name, metric, value, float(limit), bool(passed)))
        return out


# --------------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Metrics:
    """Metrics of B rollouts: ``[B]`` summaries and ``[B, T]`` per-step series.

    Summaries (one value per rollout; "over the run" = over the steps in ``Rollout.valid``):
        ade: mean displacement error [m] over the simulated steps after the start.
        fde: displacement error [m] at the last simulated step.
        max_lateral_deviation: largest |lateral offset| [m] of the ego in the expert's frame.
        collided: 1.0 if the ego box overlapped another vehicle's box at some step, else 0.0.
        collision_time: time [s] after the start of the first overlap; inf if none.
        min_ttc: smallest time-to-collision [s] over the run; inf if none within the horizon.
        min_gap: smallest box clearance [m] to another vehicle; inf if there is none.
        progress: ego arc length along the expert path at its last step / the expert's arc length
            at the scenario's end; 1.0 when the expert moves less than ``min_expert_progress``.
        max_off_road: largest distance [m] of an ego box corner outside every lane (0 without
            road geometry).
        max_lon_accel, min_lon_accel: extreme longitudinal accelerations [m/s^2].
        max_abs_lat_accel: [m/s^2]; max_abs_lon_jerk: [m/s^3]; max_abs_yaw_rate: [rad/s];
        max_abs_yaw_accel: [rad/s^2].
        comfortable: 1.0 when every comfort quantity is within :class:`ComfortLimits`.
        duration: simulated time [s] (last simulated step * dt).

    Series (``[B, T]``, 0 or inf where not defined): displacement [m], lateral [m], gap [m],
    ttc [s], collision (bool), lon_accel [m/s^2], lat_accel [m/s^2], off_road [m].
    """

    ade: np.ndarray
    fde: np.ndarray
    max_lateral_deviation: np.ndarray
    collided: np.ndarray
    collision_time: np.ndarray
    min_ttc: np.ndarray
    min_gap: np.ndarray
    progress: np.ndarray
    max_off_road: np.ndarray
    max_lon_accel: np.ndarray
    min_lon_accel: np.ndarray
    max_abs_lat_accel: np.ndarray
    max_abs_lon_jerk: np.ndarray
    max_abs_yaw_rate: np.ndarray
    max_abs_yaw_accel: np.ndarray
    comfortable: np.ndarray
    duration: np.ndarray
    series: Mapping[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def summary_names(cls) -> tuple[str, ...]:
        """The names of the ``[B]`` summaries, in table order."""
        return tuple(f.name for f in fields(cls) if f.name != "series")

    def row(self, index: int) -> dict[str, float]:
        """The summaries of rollout ``index`` as plain floats."""
        return {name: float(getattr(self, name)[index]) for name in self.summary_names()}


def _masked_max(values: np.ndarray, mask: np.ndarray, empty: float = 0.0) -> np.ndarray:
    """Max over the last axis where ``mask``; ``empty`` for rows with no True."""
    return np.where(mask.any(axis=-1), np.where(mask, values, -np.inf).max(axis=-1), empty)


def _masked_min(values: np.ndarray, mask: np.ndarray, empty: float = 0.0) -> np.ndarray:
    """Min over the last axis where ``mask``; ``empty`` for rows with no True."""
    return np.where(mask.any(axis=-1), np.where(mask, values, np.inf).min(axis=-1), empty)


def _difference(series: np.ndarray, mask: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Backward difference ``(s[t] - s[t-1]) / dt`` [B, T] (0 at t = 0) and where it is defined."""
    out = np.zeros_like(series)
    out[:, 1:] = (series[:, 1:] - series[:, :-1]) / dt
    defined = np.zeros_like(mask)
    defined[:, 1:] = mask[:, 1:] & mask[:, :-1]
    return np.where(defined, out, 0.0), defined


def _progress(rollout: Rollout, min_expert_progress: float) -> np.ndarray:
    """Arc length of the ego's last simulated position along the expert path, as a ratio."""
    expert_xy = rollout.expert[..., :2]
    seg_valid = rollout.expert_valid[:, 1:] & rollout.expert_valid[:, :-1]  # [B, T-1]
    seg = np.where(seg_valid[..., None], expert_xy[:, 1:] - expert_xy[:, :-1], 0.0)
    seg_len = np.linalg.norm(seg, axis=-1)
    arc = np.concatenate([np.zeros((rollout.batch_size, 1)), np.cumsum(seg_len, axis=1)], axis=1)
    total = arc[np.arange(rollout.batch_size), _last_index(rollout.expert_valid)]
    last = _last_index(rollout.valid)
    point = rollout.ego[np.arange(rollout.batch_size), last, :2][:, None, :]  # [B, 1, 2]
    if seg.shape[1] == 0:
        return np.ones(rollout.batch_size)
    # the last segment extends past the expert's end so an ego ahead of it scores > 1
    last_seg = np.maximum(_last_index(rollout.expert_valid) - 1, 0)
    is_last = np.arange(seg.shape[1])[None, :] == last_seg[:, None]
    u = np.sum((point - expert_xy[:, :-1]) * seg, axis=-1) / np.maximum(seg_len**2, 1e-12)
    u = np.where(is_last, np.maximum(u, 0.0), np.clip(u, 0.0, 1.0))
    closest = expert_xy[:, :-1] + u[..., None] * seg
    distance = np.where(seg_valid, np.linalg.norm(point - closest, axis=-1), np.inf)
    # a stopped expert leaves zero-length segments; they tie with their neighbours, keep the first
    best = np.argmin(distance, axis=1)
    rows = np.arange(rollout.batch_size)
    along = arc[rows, best] + u[rows, best] * seg_len[rows, best]
    if not seg_valid.any():
        along = np.zeros(rollout.batch_size)
    scored = total >= min_expert_progress
    return np.where(scored, along / np.maximum(total, 1e-12), 1.0)


def _last_index(mask: np.ndarray) -> np.ndarray:
    """``[B]`` index of the last True step of each row of ``mask`` [B, T] (0 when none)."""
    steps = mask.shape[1]
    return np.where(mask.any(axis=1), steps - 1 - np.argmax(mask[:, ::-1], axis=1), 0)


def compute_metrics(
    rollout: Rollout,
    *,
    roads: Sequence[RoadGeometry | None] | None = None,
    ttc_horizon: float = 3.0,
    min_expert_progress: float = 2.0,
    comfort: ComfortLimits | None = None,
) -> Metrics:
    """Every metric of ``rollout`` (see :class:`Metrics` for the definitions).

    Args:
        rollout: B rollouts.
        roads: one :class:`RoadGeometry` or None per rollout (None: off-road is 0).
        ttc_horizon: constant-velocity look-ahead of the TTC [s] (nuPlan: 3 s).
        min_expert_progress: below this expert arc length [m] progress is not scored (nuPlan: 2 m).
        comfort: the bounds of ``comfortable``; default :class:`ComfortLimits` (nuPlan).
    """
    if roads is not None and len(roads) != rollout.batch_size:
        raise ConfigError(
            f"compute_metrics: 'roads' has {len(roads)} entries for {rollout.batch_size} rollouts"
        )
    comfort = comfort or ComfortLimits()
    batch, steps = rollout.batch_size, rollout.num_steps
    dt = float(rollout.dt)
    valid = rollout.valid
    ego, expert, others = rollout.ego, rollout.expert, rollout.others
    after_start = valid.copy()
    after_start[:, 0] = False

    # -- imitation: displacement (Waymax log divergence) and its lateral part -----------------
    offset = ego[..., :2] - expert[..., :2]
    displacement = np.where(valid, np.linalg.norm(offset, axis=-1), 0.0)
    counts = after_start.sum(axis=1)
    ade = np.where(
        counts > 0,
        np.where(after_start, displacement, 0.0).sum(axis=1) / np.maximum(counts, 1),
        0.0,
    )
    last = _last_index(valid)
    fde = displacement[np.arange(batch), last]
    _, lateral = to_frame(expert[..., 0], expert[..., 1], expert[..., 2], ego[..., 0], ego[..., 1])
    lateral = np.where(valid, lateral, 0.0)
    max_lateral = np.abs(lateral).max(axis=1)

    # -- interaction with the replayed vehicles: [B, T, N] ------------------------------------
    ex, ey, eh, ev = (ego[..., k : k + 1] for k in range(4))
    el = rollout.ego_length[:, None, None]
    ew = rollout.ego_width[:, None, None]
    present = others["valid"] & valid[..., None]
    ox, oy, oh = (np.asarray(others[k], np.float64) for k in ("x", "y", "heading"))
    ov, ol, ow = (np.asarray(others[k], np.float64) for k in ("speed", "length", "width"))
    overlap = boxes_overlap(ex, ey, eh, el, ew, ox, oy, oh, ol, ow) & present
    collision = overlap.any(axis=2)
    collided = collision.any(axis=1)
    first = np.argmax(collision, axis=1)
    collision_time = np.where(collided, first * dt, np.inf)
    gap = _nearest_clearance(ex, ey, eh, el, ew, ox, oy, oh, ol, ow, present)
    ttc = np.where(
        present,
        time_to_collision(ex, ey, eh, ev, el, ew, ox, oy, oh, ov, ol, ow, horizon=ttc_horizon),
        np.inf,
    ).min(axis=2, initial=np.inf)
    min_gap = np.where(valid, gap, np.inf).min(axis=1)
    min_ttc = np.where(valid, ttc, np.inf).min(axis=1)

    # -- comfort: finite differences on the simulated steps ------------------------------------
    speed = ego[..., 3]
    lon_accel, accel_ok = _difference(speed, valid, dt)
    yaw_rate = np.zeros_like(speed)
    yaw_rate[:, 1:] = wrap_angle(ego[:, 1:, 2] - ego[:, :-1, 2]) / dt
    yaw_rate = np.where(accel_ok, yaw_rate, 0.0)
    mid_speed = np.zeros_like(speed)
    mid_speed[:, 1:] = (speed[:, 1:] + speed[:, :-1]) / 2
    lat_accel = mid_speed * yaw_rate
    lon_jerk, jerk_ok = _difference(lon_accel, accel_ok, dt)
    yaw_accel, _ = _difference(yaw_rate, accel_ok, dt)
    max_lon_accel = _masked_max(lon_accel, accel_ok)
    min_lon_accel = _masked_min(lon_accel, accel_ok)
    max_abs_lat = _masked_max(np.abs(lat_accel), accel_ok)
    max_abs_jerk = _masked_max(np.abs(lon_jerk), jerk_ok)
    max_abs_yaw_rate = _masked_max(np.abs(yaw_rate), accel_ok)
    max_abs_yaw_accel = _masked_max(np.abs(yaw_accel), jerk_ok)
    comfortable = (
        (max_lon_accel <= comfort.max_lon_accel)
        & (min_lon_accel >= comfort.min_lon_accel)
        & (max_abs_lat <= comfort.max_abs_lat_accel)
        & (max_abs_jerk <= comfort.max_abs_lon_jerk)
        & (max_abs_yaw_rate <= comfort.max_abs_yaw_rate)
        & (max_abs_yaw_accel <= comfort.max_abs_yaw_accel)
    )

    # -- off-road: each rollout's corners at its valid steps against its own lanes ------------
    off_road = np.zeros((batch, steps))
    if roads is not None:
        corners = box_corners(ex, ey, eh, el, ew)[..., 0, :, :]  # [B, T, 4, 2]
        for b, road in enumerate(roads):  # after the rollouts, not in a step
            if road is not None and valid[b].any():
                off_road[b, valid[b]] = road.distance_outside(corners[b, valid[b]]).max(axis=-1)
        off_road = np.where(valid, off_road, 0.0)

    return Metrics(
        ade=ade,
        fde=fde,
        max_lateral_deviation=max_lateral,
        collided=collided.astype(np.float64),
        collision_time=collision_time,
        min_ttc=min_ttc,
        min_gap=min_gap,
        progress=_progress(rollout, min_expert_progress),
        max_off_road=off_road.max(axis=1),
        max_lon_accel=max_lon_accel,
        min_lon_accel=min_lon_accel,
        max_abs_lat_accel=max_abs_lat,
        max_abs_lon_jerk=max_abs_jerk,
        max_abs_yaw_rate=max_abs_yaw_rate,
        max_abs_yaw_accel=max_abs_yaw_accel,
        comfortable=comfortable.astype(np.float64),
        duration=last * dt,
        series={
            "displacement": displacement,
            "lateral": lateral,
            "gap": np.where(valid, gap, np.inf),
            "ttc": np.where(valid, ttc, np.inf),
            "collision": collision & valid,
            "lon_accel": lon_accel,
            "lat_accel": lat_accel,
            "off_road": off_road,
        },
    )
