"""Observation features beyond the built-in groups: the contract a user feature keeps.

The built-in observation (:class:`~emdp_drive.observation.ObservationConfig`: ego, neighbours,
leaders, lane) is computed by the NumPy path and the compiled step alike. A feature of your own
is one class with a ``name``, a ``size`` and a batched ``__call__``; pass instances to
``DrivingTask(..., features=(MyFeature(),))`` (also ``EgoReplayEnv`` and the vector envs). Their
columns follow the built-in ones, in the order given, on either backend: the compiled step
keeps running and the feature is evaluated right after it, in NumPy, once per batch (so write
it vectorised over B: no Python loop over slots or vehicles).

A feature that keeps buffers of its own may say how large they get with an optional
``buffer_bytes(num_slots, shape) -> int`` [B] (``shape``: the
:class:`~emdp_drive.log_replay.DemonstrationShape`); the task adds it to the memory it checks
before allocating anything (``docs/reliability.md``).

Built in (and rebuilt by name from a saved task layout): :class:`EgoHistory` (the ego's mean
acceleration and yaw rate over the last seconds, the training recipe's inputs; it keeps
per-slot buffers, so each task binds its own copy through ``for_task``) and
:class:`Follower` (the nearest replayed vehicle behind the ego in its lane).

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

from .errors import ConfigError, check_positive
from .registry import FEATURES, parameters

__all__ = [
    "BUILTIN_FEATURES",
    "EgoHistory",
    "FeatureInputs",
    "Follower",
    "ObservationFeature",
    "bind_features",
    "check_features",
    "feature_from_spec",
    "feature_spec",
]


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
        check_positive(
            "Follower",
            max_range=max_range,
            lane_width=lane_width,
            position_scale=position_scale,
            speed_scale=speed_scale,
        )
        self.max_range, self.lane_width = float(max_range), float(lane_width)
        self.position_scale, self.speed_scale = float(position_scale), float(speed_scale)

    def __repr__(self) -> str:
        return (
            f"Follower(max_range={self.max_range:g}, lane_width={self.lane_width:g}, "
            f"position_scale={self.position_scale:g}, speed_scale={self.speed_scale:g})"
        )

    def spec(self) -> dict[str, Any]:
        """What a saved task layout records to rebuild it."""
        return {
            "kind": "Follower",
            "name": self.name,
            "size": self.size,
            "max_range": self.max_range,
            "lane_width": self.lane_width,
            "position_scale": self.position_scale,
            "speed_scale": self.speed_scale,
        }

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


class EgoHistory:
    """The ego's own recent motion: ``2 L`` columns, its mean acceleration [m/s^2] / 2 over
    each of the ``lags`` [s], then its mean yaw rate [rad/s] / 0.1 over each
    (:class:`~emdp_drive.history.HistoryTracker`, the features the training recipe's
    actor reads). At a reset the history is the logged expert's own past before the start
    step; afterwards the simulated ego's (steps between two observations are interpolated).

    It keeps per-slot buffers, so a task binds its own copy (:meth:`for_task`; ``DrivingTask``
    does that for every feature that has the method): one instance can be passed to many
    tasks.
    """

    name = "ego_history"

    def __init__(self, lags: tuple[float, ...] = (0.5, 1.0, 2.0), *, _task: Any = None) -> None:
        values = tuple(lags) if isinstance(lags, list | tuple) else ()
        if not values or any(
            isinstance(v, bool) or not isinstance(v, int | float) or not (np.isfinite(v) and v > 0)
            for v in values
        ):
            raise ConfigError(f"EgoHistory: 'lags' must be a tuple of seconds > 0, got {lags!r}")
        self.lags = tuple(float(v) for v in values)
        self.size = 2 * len(self.lags)
        self._task = _task
        self._tracker: Any = None

    def __repr__(self) -> str:
        return f"EgoHistory(lags={self.lags!r})"

    def for_task(self, task: Any) -> EgoHistory:
        """A copy bound to ``task`` (its buffers start empty)."""
        return EgoHistory(self.lags, _task=task)

    def buffer_bytes(self, num_slots: int, shape: Any) -> int:
        """Bytes [B] its buffers take in a task of ``num_slots`` slots over demonstrations of
        ``shape`` (:class:`~emdp_drive.log_replay.DemonstrationShape`), for the task's memory
        check: with H the longest lag in steps, per slot the float64 speed and heading of H + 1
        steps, two indices and the start features (``2 (H + 1) x 8 + 24 + 8 x lags``); per
        episode the logged past and the demonstration, H + L steps of float64 speed and
        heading, counted 6 times (the arrays, the unwrapped copy, the fill's temporaries)."""
        depth = max(1, round(max(self.lags) / float(shape.dt)))
        per_slot = 2 * (depth + 1) * 8 + 24 + 8 * len(self.lags)
        per_episode = 6 * 2 * (depth + int(shape.max_length)) * 8
        return int(num_slots) * per_slot + int(shape.num_episodes) * per_episode

    def spec(self) -> dict[str, Any]:
        """What a saved task layout records to rebuild it."""
        return {"kind": "EgoHistory", "name": self.name, "size": self.size, "lags": list(self.lags)}

    def __call__(self, inputs: FeatureInputs) -> np.ndarray:
        if self._task is None:
            raise ConfigError(
                "EgoHistory: not bound to a task; pass it as DrivingTask(features=(EgoHistory(),))"
            )
        if self._tracker is None:
            from .history import HistoryTracker

            self._tracker = HistoryTracker(self._task, self.lags, refill_at_start=True)
        self._tracker.update()
        return self._tracker.features()


FEATURES.register("EgoHistory", EgoHistory, builtin=True)
FEATURES.register("Follower", Follower, builtin=True)

BUILTIN_FEATURES: Mapping[str, type] = FEATURES.view()
"""The features a saved task layout can rebuild by name (``spec()["kind"]``): a live view of
:data:`emdp_drive.registry.FEATURES` (the built-in ones, yours from
:func:`~emdp_drive.registry.register_feature` and installed packages' entry points)."""


def bind_features(features: tuple[Any, ...], task: Any) -> tuple[Any, ...]:
    """``features`` with every one that has a ``for_task`` method replaced by its copy bound
    to ``task`` (features that keep per-slot state, e.g. :class:`EgoHistory`)."""
    return tuple(
        f.for_task(task) if callable(getattr(f, "for_task", None)) else f for f in features
    )


def feature_spec(feature: Any) -> dict[str, Any]:
    """The JSON record of one feature: its ``spec()`` when it has one (the built-in ones); for
    a registered class (:func:`~emdp_drive.registry.register_feature`) its registered name
    (``kind``), ``name``, ``size`` and ``params`` (a dataclass's init fields; none for a class
    without constructor arguments); else its name, size and repr with ``kind`` None (a feature
    the layout cannot rebuild)."""
    spec = getattr(feature, "spec", None)
    if callable(spec):
        return dict(spec())
    kind = FEATURES.name_of(type(feature))
    record: dict[str, Any] = {
        "kind": kind,
        "name": str(feature.name),
        "size": int(feature.size),
    }
    if kind is None:
        record["repr"] = repr(feature)
    else:
        record["params"] = parameters(feature, f"feature {feature.name!r}")
    return record


def feature_from_spec(spec: Any, where: str = "layout") -> Any:
    """The feature :func:`feature_spec` recorded; :class:`ConfigError` naming ``where`` for a
    feature whose class is not registered (which only its own code can rebuild) or a malformed
    record."""
    if not isinstance(spec, dict) or "name" not in spec:
        raise ConfigError(f"{where}: field 'features' holds {spec!r}, expected a feature record")
    kind = spec.get("kind")
    if not isinstance(kind, str) or kind not in FEATURES:
        raise ConfigError(
            f"{where}: the model was trained with the observation feature {spec['name']!r} "
            f"({spec.get('repr', kind)}), which is not built in nor registered; register its "
            "class with emdp_drive.register_feature (or install the package that does), or "
            "evaluate it from Python with evaluate(..., features=(YourFeature(),))"
        )
    cls = FEATURES.get(kind, where)
    if "params" in spec:
        options = dict(spec["params"] or {})
    else:  # the built-in records: the options beside kind, name and size
        options = {k: v for k, v in spec.items() if k not in ("kind", "name", "size")}
    options = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
    try:
        feature = cls(**options)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: malformed {kind} record {spec!r} ({exc})") from None
    if str(feature.name) != str(spec["name"]) or int(feature.size) != int(
        spec.get("size", feature.size)
    ):
        raise ConfigError(
            f"{where}: {kind} record {spec!r} rebuilds a feature named {feature.name!r} of size "
            f"{feature.size}; the class changed since the model was saved"
        )
    return feature
