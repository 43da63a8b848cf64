"""Observation features beyond the built-in groups: the contract a user feature keeps.

The built-in observation (:class:`~emdp_drive.observation.ObservationConfig`: ego, neighbours,
leaders, lane) is computed by the NumPy path and the compiled step alike. A feature of your own
is one class with a ``name``, a ``size`` and a batched ``__call__``; pass instances to
``DrivingTask(..., features=(MyFeature(),))`` (also ``EgoReplayEnv`` and the vector envs). Their
columns follow the built-in ones, in the order given, on either backend: the compiled step
keeps running and the feature is evaluated right after it, in NumPy, once per batch (so write
it vectorised over B: no Python loop over slots or vehicles).

Example: the ego's speed relative to the lane's speed limit as one more column::

    class SpeedOverLimit:
        name = "speed_over_limit"
        size = 1

        def __call__(self, inputs: FeatureInputs) -> np.ndarray:
            return (inputs.ego[:, 3:4] - 13.9) / 10.0
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .errors import ConfigError

__all__ = ["FeatureInputs", "Follower", "ObservationFeature", "check_features"]


class FeatureInputs:
    """What a feature reads, for every slot of the batch (read-only arrays).

    Attributes:
        ego: ``[B, 4]`` the simulated ego (x [m], y [m], heading [rad, CCW from +x], speed [m/s]).
        ego_length, ego_width: ``[B]`` the ego's box [m].
        episode: ``[B]`` int64 episode index of each slot (``DrivingTask.demos``).
        step: ``[B]`` int64 step of each slot in its episode.
        log_time: ``[B]`` the slots' time in their logs' clocks [s].
        others: name -> ``[B, N]`` the replayed vehicles now (``x``, ``y``, ``heading``,
            ``speed``, ``length``, ``width``, ``valid``), gathered on first access only, so a
            feature that does not read it costs nothing for it.
    """

    __slots__ = (
        "_others",
        "_read_others",
        "ego",
        "ego_length",
        "ego_width",
        "episode",
        "log_time",
        "step",
    )

    def __init__(
        self,
        ego: np.ndarray,
        ego_length: np.ndarray,
        ego_width: np.ndarray,
        episode: np.ndarray,
        step: np.ndarray,
        log_time: np.ndarray,
        others: Callable[[], Mapping[str, np.ndarray]],
    ) -> None:
        self.ego, self.ego_length, self.ego_width = ego, ego_length, ego_width
        self.episode, self.step, self.log_time = episode, step, log_time
        self._read_others = others
        self._others: Mapping[str, np.ndarray] | None = None

    @property
    def others(self) -> Mapping[str, np.ndarray]:
        if self._others is None:
            self._others = self._read_others()
        return self._others


@runtime_checkable
class ObservationFeature(Protocol):
    """A named group of ``size`` observation columns: ``feature(inputs) -> [B, size]``."""

    name: str
    size: int

    def __call__(self, inputs: FeatureInputs) -> np.ndarray: ...


def check_features(features: Any, builtin_names: set[str]) -> tuple[ObservationFeature, ...]:
    """Validate ``DrivingTask(features=...)``: a sequence of :class:`ObservationFeature` with
    positive integer sizes and names distinct from each other and from the built-in groups."""
    if features is None:
        return ()
    if isinstance(features, ObservationFeature) or not isinstance(features, list | tuple):
        raise ConfigError(
            f"DrivingTask: 'features' must be a tuple of observation features, got "
            f"{type(features).__name__}; wrap one feature as (feature,)"
        )
    seen = set(builtin_names)
    for feature in features:
        if not isinstance(feature, ObservationFeature):
            raise ConfigError(
                f"DrivingTask: feature {feature!r} lacks the ObservationFeature contract "
                "(name, size, __call__(inputs) -> [B, size]); see emdp_drive.features"
            )
        size = feature.size
        if isinstance(size, bool) or not isinstance(size, int | np.integer) or size < 1:
            raise ConfigError(
                f"DrivingTask: feature {feature.name!r} has size {size!r}; use a positive int"
            )
        if feature.name in seen:
            raise ConfigError(
                f"DrivingTask: feature name {feature.name!r} is used twice (or by a built-in "
                "group); give each feature its own name"
            )
        seen.add(feature.name)
    return tuple(features)


def write_features(
    features: tuple[ObservationFeature, ...], inputs: FeatureInputs, out: np.ndarray
) -> None:
    """Evaluate ``features`` into ``out`` ``[B, sum of sizes]`` float32, checking each result's
    shape and finiteness (a feature's bug gets its name, never a silent NaN)."""
    column = 0
    batch = out.shape[0]
    for feature in features:
        value = np.asarray(feature(inputs), np.float32)
        size = int(feature.size)
        if value.shape != (batch, size):
            if value.shape == (batch,) and size == 1:
                value = value[:, None]
            else:
                raise ConfigError(
                    f"feature {feature.name!r} returned shape {value.shape}, expected "
                    f"{(batch, size)}"
                )
        if not np.isfinite(value).all():
            raise ConfigError(
                f"feature {feature.name!r} returned NaN or inf; return finite values (e.g. cap "
                "an absent vehicle's distance)"
            )
        out[:, column : column + size] = value
        column += size


class Follower:
    """The nearest replayed vehicle *behind* the ego in its lane band: 3 columns
    ``(gap / position_scale, closing speed / speed_scale, present)``.

    Gap = bumper-to-bumper distance [m] along the ego's heading, capped at ``max_range``
    (``max_range`` when there is none); closing speed [m/s] = the follower's speed along the
    ego's heading minus the ego's (> 0: it is catching up); the band is ``lane_width`` [m]
    wide, centred on the ego. The built-in ``leaders`` group sees only vehicles ahead; in log
    replay a follower does not react, so one that closes in says the logged expert was
    faster than the ego is (and a rear-end collision is coming).
    """

    name = "follower"
    size = 3

    def __init__(
        self,
        max_range: float = 100.0,
        lane_width: float = 3.2,
        position_scale: float = 50.0,
        speed_scale: float = 30.0,
    ) -> None:
        for field, value in (
            ("max_range", max_range),
            ("lane_width", lane_width),
            ("position_scale", position_scale),
            ("speed_scale", speed_scale),
        ):
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"Follower: {field!r} must be > 0, got {value!r}")
        self.max_range, self.lane_width = float(max_range), float(lane_width)
        self.position_scale, self.speed_scale = float(position_scale), float(speed_scale)

    def __repr__(self) -> str:
        return (
            f"Follower(max_range={self.max_range:g}, lane_width={self.lane_width:g}, "
            f"position_scale={self.position_scale:g}, speed_scale={self.speed_scale:g})"
        )

    def __call__(self, inputs: FeatureInputs) -> np.ndarray:
        ego, others = inputs.ego, inputs.others
        cos, sin = np.cos(ego[:, 2:3]), np.sin(ego[:, 2:3])  # [B, 1]
        dx, dy = others["x"] - ego[:, 0:1], others["y"] - ego[:, 1:2]  # [B, N]
        ahead = cos * dx + sin * dy  # [B, N] along the ego's heading [m]
        left = -sin * dx + cos * dy
        gap = -ahead - 0.5 * (inputs.ego_length[:, None] + others["length"])
        behind = (
            others["valid"]
            & (ahead < 0.0)
            & (np.abs(left) < 0.5 * self.lane_width)
            & (gap < self.max_range)
        )
        gap = np.where(behind, np.maximum(gap, 0.0), np.inf)
        nearest = np.argmin(gap, axis=1)  # [B]
        rows = np.arange(len(ego))
        present = behind[rows, nearest]
        along = others["speed"][rows, nearest] * np.cos(
            others["heading"][rows, nearest] - ego[:, 2]
        )
        closing = np.where(present, along - ego[:, 3], 0.0)
        shown = np.where(present, gap[rows, nearest], self.max_range)
        return np.stack(
            [shown / self.position_scale, closing / self.speed_scale, present.astype(np.float64)],
            axis=1,
        )
