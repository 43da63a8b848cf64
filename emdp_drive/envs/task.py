"""`DrivingTask`: the batched driving eMDP over B slots.

:class:`DrivingTask` owns everything batched (the :class:`~emdp_drive.core.StitchedSim` over B
slots, the kernel, action scaling, observations, the choice between the NumPy and the compiled
step); :class:`~emdp_drive.envs.gym_env.EgoReplayEnv` is its B = 1 gymnasium adapter and the
vector envs (:mod:`emdp_drive.envs.sb3`, :mod:`emdp_drive.envs.vector`) reuse it with B > 1.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from ..core import (
    StitchedSim,
)
from ..driving_log import DrivingLog
from ..ego_kernel import META_ACTIONS, BicycleParams, EgoKernel, KinematicBicycle, Unicycle
from ..egos import check_ego_spec
from ..errors import ActionError, ConfigError
from ..features import (
    FeatureInputs,
    ObservationFeature,
    bind_features,
    check_features,
    write_features,
)
from ..limits import require_memory
from ..log_replay import REPLAY_FIELDS, DemonstrationShape, packed_replay, to_demonstrations
from ..observation import ObservationConfig
from ..road import LANE_BLOCK_BYTES, LaneSegments
from ..shaping import CollisionTermination, state_log_distance
from ..sources.collection import load_logs
from . import _fused
from .compiled_terms import compiled_role
from .config import TaskConfig, task_config
from .fused_backend import FusedBackend
from .numpy_backend import NumpyBackend, StepBackend
from .reactive import ReactiveReplay, ReactiveSim, ReactiveState

__all__ = ["DrivingTask", "LogsArg", "TaskConfig", "task_memory"]

_OWN_ARGUMENTS = ("logs", "config", "num_slots")
"""DrivingTask's arguments that are not task keywords (named when a keyword is unknown)."""

_FLOAT_TYPES = (np.dtype(np.float32), np.dtype(np.float64))  # actions taken without a copy
_LINEAR_SCALINGS = (KinematicBicycle.scale_action, Unicycle.scale_action)
"""The ``scale_action`` methods that are ``clip(u, -1, 1) * action_scale``."""

LogsArg = DrivingLog | str | os.PathLike[str] | Sequence[DrivingLog | str | os.PathLike[str]]


def _as_logs(log: LogsArg) -> list[DrivingLog]:
    """The logs of a log, a file, a folder, a glob, a LogDataset or a list of them
    (:func:`emdp_drive.sources.collection.load_logs`)."""
    if isinstance(log, DrivingLog):
        return [log]
    try:
        return load_logs(log)
    except ConfigError as exc:
        raise ConfigError(f"DrivingTask: {exc}") from None


_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    """A UserWarning the first time ``message`` comes up in this process."""
    if message not in _WARNED:
        _WARNED.add(message)
        warnings.warn(message, UserWarning, stacklevel=4)


SLOT_VEHICLE_BYTES = 6 * 8 + 1
"""Bytes [B] one slot holds per replayed vehicle: the float64 (x, y, heading, speed, length,
width) buffers the replay is gathered into and the valid mask."""
NUMPY_STEP_VEHICLE_BYTES = 192
"""Bytes [B] per replayed vehicle of one slot that the NumPy step's temporaries take at their
peak (the observation's distances, frames and sort; 138 B measured)."""
SCRATCH_VEHICLE_BYTES = 16
"""Bytes [B] per replayed vehicle of one slot of the compiled step's scan rows (threads > 1)."""
SLOT_BYTES = 1024
"""Bytes [B] of one slot whatever the log: the ego state, episode and step indices, random
key, action, reward, flags and episode facts (~450 B measured)."""
OBSERVATION_COPIES = 3
"""Copies of one slot's float32 observation counted: the task's buffer, the step's fresh one and
the copy an env returns (a gymnasium vector env adds its batched observation space:
:func:`emdp_drive._vector_base.batched_space_bytes`)."""
REACTIVE_PLACE_BYTES = 13 * 8
"""Bytes [B] of one reactive place of one slot (column, time, speed, 10 floats of work)."""
REACTIVE_VEHICLE_BYTES = 1024
"""Bytes [B] per replayed vehicle of one slot that the NumPy reactive step's temporaries take
(candidates, overlay; 750-880 B measured)."""
TASK_EPISODE_BYTES = 128
"""Bytes [B] the task keeps per episode: the ego's box and start time, its id text."""
INDEX_CELL_BYTES = 28
"""Bytes [B] per replay cell of the compiled step's spatial index (a column, a position,
about two grid bounds)."""
INDEX_STEP_BYTES = 160
"""Bytes [B] per log step of the spatial index (its grid record and bound slack)."""
LANE_SEGMENT_BYTES = 256
"""Bytes [B] per lane segment: the packed float64 record, its construction and its grid."""


def task_memory(
    shape: DemonstrationShape,
    *,
    num_slots: int,
    observation_size: int,
    features: Sequence[Any] = (),
    numpy_step: bool = True,
    spatial_index: bool = False,
    threads: int = 1,
    reactive_places: int = 0,
    lane_segments: Sequence[int] = (),
) -> dict[str, int]:
    """Bytes [B] a :class:`DrivingTask` takes at its peak (built, reset and stepping), by part;
    an estimate on the high side (``tests/test_hostile_inputs.py`` checks it against the
    measured peak of real tasks). With B = ``num_slots``, N = ``shape.num_vehicles``, F =
    ``observation_size`` (the built-in groups and every feature's columns):

    * ``demonstrations``: :attr:`~emdp_drive.log_replay.DemonstrationShape.nbytes` plus
      :data:`TASK_EPISODE_BYTES` per episode;
    * ``slots``: ``B x (N x v + F x 4 x OBSERVATION_COPIES`` (3) ``+ SLOT_BYTES`` (1024)
      ``+ M x REACTIVE_PLACE_BYTES`` (104)``)`` with M reactive places and, per replayed
      vehicle, ``v = SLOT_VEHICLE_BYTES`` (49) ``+ NUMPY_STEP_VEHICLE_BYTES`` (192) when the
      NumPy step runs ``+ SCRATCH_VEHICLE_BYTES`` (16) with threads ``+
      REACTIVE_VEHICLE_BYTES`` (1024) when reactive replay runs in NumPy;
    * ``features``: the sum of ``feature.buffer_bytes(B, shape)`` of the features that keep
      buffers (:class:`~emdp_drive.features.EgoHistory`'s history window);
    * ``spatial_index``: ``S T N x INDEX_CELL_BYTES`` (28) ``+ S T x INDEX_STEP_BYTES`` (160)
      when the compiled step indexes the replay;
    * ``lanes``: ``LANE_SEGMENT_BYTES`` (256) per lane segment (``lane_segments``: each road's
      count) plus the padded ``[R, G, 8]`` block, and on the NumPy step the search blocks of
      :func:`~emdp_drive.road.lane_features` (``2 x B x g x 64``, g segments per block).
    """
    batch, vehicles = int(num_slots), shape.num_vehicles
    per_vehicle = SLOT_VEHICLE_BYTES
    per_vehicle += NUMPY_STEP_VEHICLE_BYTES if numpy_step else 0
    per_vehicle += SCRATCH_VEHICLE_BYTES if threads > 1 else 0
    per_vehicle += REACTIVE_VEHICLE_BYTES if reactive_places and numpy_step else 0
    per_slot = (
        vehicles * per_vehicle
        + int(observation_size) * 4 * OBSERVATION_COPIES
        + SLOT_BYTES
        + int(reactive_places) * REACTIVE_PLACE_BYTES
    )
    feature_bytes = 0
    for feature in features:
        estimate = getattr(feature, "buffer_bytes", None)
        if callable(estimate):
            feature_bytes += int(estimate(batch, shape))
    index = 0
    if spatial_index:
        steps = shape.num_logs * shape.num_steps
        index = shape.replay_cells * INDEX_CELL_BYTES + steps * INDEX_STEP_BYTES
    lanes = 0
    if lane_segments:
        widest = max(lane_segments)
        lanes = sum(lane_segments) * LANE_SEGMENT_BYTES + len(lane_segments) * widest * 64
        if numpy_step:
            block = min(widest, max(64, LANE_BLOCK_BYTES // max(1, batch * 64)))
            lanes += 2 * batch * block * 64
    return {
        "demonstrations": shape.nbytes + shape.num_episodes * TASK_EPISODE_BYTES,
        "slots": batch * per_slot,
        "features": feature_bytes,
        "spatial_index": index,
        "lanes": lanes,
    }


def _runs_numpy_step(backend: Any, kernel: Any) -> bool:
    """Whether a task with ``backend`` and ``kernel`` (None: the default bicycle) may step in
    NumPy: asked for, numba missing, or a kernel without a compiled form of its own."""
    if backend == "numpy" or not _fused.AVAILABLE:
        return True
    if kernel is None:
        return False
    if "compiled_params" not in vars(type(kernel)):
        return True
    return kernel.compiled_params() is None


class DrivingTask:
    """The driving eMDP over B slots: demonstrations from logs, a bicycle kernel, terms, actions.

    Args:
        logs: a :class:`DrivingLog`, a file of any readable format, a folder, a glob, a
            :class:`~emdp_drive.dataset.LogDataset`, or a list of them
            (:mod:`emdp_drive.sources.collection`).
        config: the task's settings (:class:`~emdp_drive.envs.config.TaskConfig`, which
            documents each one); None: ``TaskConfig()``.
        num_slots: B.
        **overrides: any :class:`~emdp_drive.envs.config.TaskConfig` field by name (``ego``,
            ``kernel``, ``reward_terms``, ``terminations``, ``action``, ``meta_actions``,
            ``steps_per_action``, ``observation``, ``window``, ``stride``, ``seed``,
            ``backend``, ``penalize_termination``, ``threads``, ``features``, ``reactive``),
            applied over ``config``; an unknown one raises :class:`ConfigError` listing them.

    ``config`` holds the merged settings; ``backend`` says which step runs (``"numpy"`` or
    ``"numba"``, chosen once here) and ``engine`` is that step
    (:class:`~emdp_drive.envs.numpy_backend.StepBackend`).
    """

    def __init__(
        self,
        logs: LogsArg,
        config: TaskConfig | None = None,
        *,
        num_slots: int = 1,
        **overrides: Any,
    ) -> None:
        self.config = task_config(config, overrides, "DrivingTask", _OWN_ARGUMENTS)
        """The :class:`TaskConfig` this task was built from (``kernel`` None: the default
        bicycle, held as ``kernel``)."""
        cfg = self.config
        ego, kernel, action, meta_actions = cfg.ego, cfg.kernel, cfg.action, cfg.meta_actions
        steps_per_action, window, stride = cfg.steps_per_action, cfg.window, cfg.stride
        self.logs = _as_logs(logs)
        check_ego_spec(ego)
        observation = ObservationConfig() if cfg.observation is None else cfg.observation
        if not isinstance(observation, ObservationConfig):
            raise ConfigError(
                "DrivingTask: 'observation' must be an ObservationConfig, got "
                f"{type(observation).__name__}"
            )
        # lane_features=None: the lane group when every log carries its road
        roads = all(log.road is not None for log in self.logs)
        self.observation_config = observation.resolved(roads)
        checked = check_features(cfg.features, set(self.observation_config.layout()))
        self.memory_estimate: dict[str, int] = {}
        """:func:`task_memory`'s estimate of this task's bytes [B] by part, checked against
        the machine's memory before anything was allocated."""

        def check_memory(shape: DemonstrationShape) -> None:
            self.memory_estimate = self._check_memory(
                shape, num_slots, checked, cfg.backend, kernel, cfg.threads, cfg.reactive
            )

        self.demos = to_demonstrations(
            self.logs, ego=ego, window=window, stride=stride, memory_check=check_memory
        )
        dt = self.logs[0].dt
        if kernel is None:
            half = float(np.median(self.demos.episode_info["ego_length"])) / 2
            kernel = KinematicBicycle(BicycleParams(lf=half, lr=half, dt=dt))
        if not isinstance(kernel, EgoKernel):
            missing = [
                name
                for name in (
                    "dt", "action_scale", "scale_action", "normalise_action", "forward", "step",
                    "inverse", "track", "compiled_params",
                )
                if not hasattr(kernel, name)
            ]  # fmt: skip
            raise ConfigError(
                f"DrivingTask: 'kernel' {type(kernel).__name__} lacks {missing} of the "
                "ego_kernel.EgoKernel contract; see KinematicBicycle or Unicycle"
            )
        if abs(kernel.dt - dt) > 1e-9:
            raise ConfigError(
                f"DrivingTask: kernel dt {kernel.dt} s differs from the log dt {dt} s; "
                "build the kernel with the log's dt (e.g. BicycleParams(dt=log.dt)) or "
                "resample the log"
            )
        if action not in ("continuous", "discrete"):
            raise ConfigError(
                f"DrivingTask: 'action' must be 'continuous' or 'discrete', got {action!r}"
            )
        if int(steps_per_action) < 1:
            raise ConfigError(
                f"DrivingTask: 'steps_per_action' must be >= 1, got {steps_per_action}"
            )
        self.kernel = kernel
        self._dt = float(kernel.dt)
        self.action_kind = action
        self.meta_actions = np.asarray(
            META_ACTIONS if meta_actions is None else meta_actions, np.float32
        )
        if (
            self.meta_actions.ndim != 2
            or self.meta_actions.shape[1] != 2
            or not np.all(np.abs(self.meta_actions) <= 1)
        ):
            raise ConfigError("DrivingTask: 'meta_actions' must be [M, 2] in [-1, 1]")
        self.steps_per_action = int(steps_per_action)
        self.lanes = self._lane_segments()
        self.features = bind_features(checked, self)  # stateful features get their own copy
        self._base_size = self.observation_config.size
        self.observation_size = self._base_size + sum(int(f.size) for f in self.features)
        """F: the built-in groups' ``observation_config.size`` plus every feature's size."""
        info = self.demos.episode_info
        self._ego_size = np.stack([info["ego_length"], info["ego_width"]], -1).astype(np.float64)
        sim_options: dict[str, Any] = {
            "num_slots": num_slots,
            "reward_terms": (
                (state_log_distance(),) if cfg.reward_terms is None else cfg.reward_terms
            ),
            "termination_terms": (
                (CollisionTermination(),) if cfg.terminations is None else cfg.terminations
            ),
            "seed": cfg.seed,
            "penalize_termination": cfg.penalize_termination,
        }
        reactive = cfg.reactive
        if reactive is None:
            self.sim = StitchedSim(self.demos, kernel, **sim_options)
        else:
            self.sim = self._reactive_sim(reactive, kernel, sim_options)
        self.reactive = reactive
        """The :class:`~emdp_drive.envs.reactive.ReactiveReplay` settings, or None (pure replay)."""
        self.num_slots = self.sim.num_slots
        self.backend, roles = self._choose_backend(cfg.backend)
        self.threads = self._choose_threads(cfg.threads)
        batch = self.num_slots
        t0 = np.array([log.t0 for log in self.logs])
        self._episode_t0 = t0[info["log_index"]] + info["start_step"] * dt
        self._episode_ids = [
            str(self.logs[int(i)].ids[int(c)])
            for i, c in zip(info["log_index"], info["ego_column"], strict=True)
        ]
        floats = [name for name in REPLAY_FIELDS if name != "valid"]
        num_vehicles = self.demos.unresponsive["x"].shape[2]
        self._others = np.zeros((batch, num_vehicles, len(floats)), np.float64)
        buffers = {name: self._others[..., k] for k, name in enumerate(floats)}
        buffers["valid"] = np.zeros(self._others.shape[:2], bool)
        self.sim.provide_buffers(buffers)
        self._collided = np.zeros(batch, bool)
        self._obs = np.zeros((batch, self.observation_size), np.float32)
        self._obs_fresh = False
        self._action_scale = np.array(kernel.action_scale, np.float64)  # symmetric, [2]
        # the fast scaling (clip, times action_scale) is the built-in kernels' scale_action;
        # any other kernel's scale_action is called, for continuous as for discrete actions
        self._linear_scaling = type(kernel).scale_action in _LINEAR_SCALINGS
        self._meta_physical = kernel.scale_action(self.meta_actions)
        # the compiled step's spatial index of the replay (_fused.SpatialIndex), built by the
        # FusedBackend for replays of at least _fused.INDEX_MIN_VEHICLES columns; else None
        self.spatial_index: _fused.SpatialIndex | None = None
        self.compiled: FusedBackend | None = None
        """The compiled backend (kernel, replay, terms, observation in one loop) when
        ``backend == "numba"``; None on the NumPy path."""
        self.engine: StepBackend
        """The step, reset and observation of the backend chosen (``backend``)."""
        # what either backend reads: the observation layout, the buffers it writes in place
        # (observations, collision flags) and the ego's size
        shared: dict[str, Any] = {
            "observation": self.observation_config,
            "obs": self._obs,
            "collided": self._collided,
            "ego_size": self._ego_size,
        }
        if self.backend == "numba":
            assert roles is not None
            self.compiled = FusedBackend(
                self.sim, roles=roles, lanes=self.lanes, threads=self.threads, **shared
            )
            self.spatial_index = self.compiled.spatial_index
            self.engine = self.compiled
        else:
            self.engine = NumpyBackend(self.sim, lane_inputs=self.lane_inputs, **shared)
        if action == "continuous":
            self.single_action_space: gym.Space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        else:
            self.single_action_space = gym.spaces.Discrete(len(self.meta_actions))
        size = self.observation_size
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (size,), np.float32)

    def _check_memory(
        self,
        shape: DemonstrationShape,
        num_slots: Any,
        features: tuple[ObservationFeature, ...],
        backend: str,
        kernel: Any,
        threads: Any,
        reactive: Any,
    ) -> dict[str, int]:
        """:func:`task_memory` of this task (before any of it is allocated); a
        :class:`ConfigError` with the GiB it needs when that exceeds the machine's memory."""
        try:
            batch = int(num_slots)
        except (TypeError, ValueError, OverflowError):
            return {}  # StitchedSim names the bad value
        if batch < 1:
            return {}
        size = self.observation_config.size + sum(int(f.size) for f in features)
        numpy_step = _runs_numpy_step(backend, kernel)
        lane_segments = []
        if self.observation_config.lane_features:
            for log in self.logs:
                if log.road is not None:
                    points = log.road.point_valid
                    lane_segments.append(int(np.sum(points[:, 1:] & points[:, :-1])))
        estimate = task_memory(
            shape,
            num_slots=batch,
            observation_size=size,
            features=features,
            numpy_step=numpy_step,
            spatial_index=not numpy_step and shape.num_vehicles >= _fused.INDEX_MIN_VEHICLES,
            threads=threads if isinstance(threads, int) else 1,
            reactive_places=int(reactive.max_agents) if isinstance(reactive, ReactiveReplay) else 0,
            lane_segments=lane_segments,
        )
        require_memory(
            sum(estimate.values()),
            f"DrivingTask: num_slots (num_envs) = {batch} with {size} observation columns "
            f"over demonstrations of {shape.describe()}",
            "use fewer envs, a smaller 'window' or larger 'stride', fewer logs or egos, or shard "
            "them over processes (envs.sharded)",
            parts=estimate,
        )
        return estimate

    def _reactive_sim(
        self, reactive: Any, kernel: EgoKernel, options: dict[str, Any]
    ) -> ReactiveSim:
        if not isinstance(reactive, ReactiveReplay):
            raise ConfigError(
                f"DrivingTask: 'reactive' must be a ReactiveReplay or None, got "
                f"{type(reactive).__name__}; e.g. reactive=ReactiveReplay()"
            )
        replay = packed_replay(self.demos)
        if replay is None:
            raise ConfigError(
                "DrivingTask: reactive replay needs demonstrations in the packed driving layout "
                "(log_replay.to_demonstrations)"
            )
        return ReactiveSim(
            self.demos, kernel, reactive=reactive, replay=replay, ego_size=self._ego_size,
            **options,
        )  # fmt: skip

    @property
    def reactive_state(self) -> ReactiveState | None:
        """The slots' reactive vehicles (:class:`~emdp_drive.envs.reactive.ReactiveState`:
        column, replay time, speed per place ``[B, M]``), or None without reactive replay."""
        sim = self.sim
        return sim.reactive if isinstance(sim, ReactiveSim) else None

    def _lane_segments(self) -> LaneSegments | None:
        if not self.observation_config.lane_features:
            return None
        missing = [
            str(log.metadata.get("path", log.metadata.get("source", f"log {i}")))
            for i, log in enumerate(self.logs)
            if log.road is None
        ]
        if missing:
            raise ConfigError(
                f"DrivingTask: ObservationConfig(lane_features=True) needs road geometry, but "
                f"{', '.join(missing)} has none (field 'road'); record SUMO logs with their net "
                "(emdp_drive.sources.sumo reads it) or turn lane_features off"
            )
        return LaneSegments.from_roads([log.road for log in self.logs if log.road is not None])

    def lane_inputs(self, episode: np.ndarray) -> tuple[LaneSegments, np.ndarray] | None:
        """The ``lanes`` argument of :func:`observe` for slots in episodes ``episode`` [B]."""
        if self.lanes is None:
            return None
        return self.lanes, self.demos.episode_info["log_index"][episode]

    # -- backends ------------------------------------------------------------------------------

    def _fused_plan(self) -> tuple[dict[str, Any] | None, str]:
        """(the compiled step's terms by role, "") or (None, why it cannot run).

        A term the compiled step computes itself is one of
        :data:`~emdp_drive.envs.compiled_terms.COMPILED_TERMS` (its first instance of each role); every other term, a user's included, is an *extra*: the compiled
        step runs and the extras are evaluated right after it, in NumPy, on the same transition
        (``roles["extra_rewards"]`` / ``roles["extra_terminations"]``)."""
        kernel_class = type(self.kernel)
        if "compiled_params" not in vars(kernel_class):
            return None, (
                f"the kernel class {kernel_class.__name__} does not declare compiled_params itself (a "
                "subclass may change forward or scale_action, which the compiled step would not "
                "run; define compiled_params on the class to say its step is the compiled one)"
            )
        if self.kernel.compiled_params() is None:
            return None, f"the kernel {kernel_class.__name__} has no compiled form"
        roles: dict[str, Any] = {"extra_rewards": [], "extra_terminations": []}
        for kind, terms in (
            ("reward", self.sim.reward_terms),
            ("termination", self.sim.termination_terms),
        ):
            for term in terms:
                role = compiled_role(term, kind)
                if role is not None and role not in roles:
                    roles[role] = term
                else:
                    roles[f"extra_{kind}s"].append(term)
        return roles, ""

    def _choose_backend(self, backend: str) -> tuple[str, dict[str, Any] | None]:
        """(the backend that runs, the compiled step's terms by role or None)."""
        if backend not in ("auto", "numba", "numpy"):
            raise ConfigError(
                f"DrivingTask: 'backend' must be 'auto', 'numba' or 'numpy', got {backend!r}"
            )
        roles, why = self._fused_plan()
        if backend == "numba":
            if not _fused.AVAILABLE:
                raise ConfigError(
                    "DrivingTask: backend='numba' needs numba: pip install 'emdp_drive[fast]'"
                )
            if roles is None:
                raise ConfigError(
                    f"DrivingTask: backend='numba' cannot run this task: {why}; a kernel runs "
                    "compiled when its compiled_params() describes it (KinematicBicycle); use "
                    "backend='numpy'"
                )
            return "numba", roles
        if backend == "auto" and _fused.AVAILABLE:
            if roles is not None:
                return "numba", roles
            _warn_once(
                f"DrivingTask: the NumPy path runs (about 20x slower than the compiled step) "
                f"because {why}; pass backend='numpy' to silence this"
            )
        return "numpy", None

    def _choose_threads(self, threads: int) -> int:
        available = _fused.threads()
        if isinstance(threads, bool) or not isinstance(threads, int | np.integer):
            raise ConfigError(f"DrivingTask: 'threads' must be an int, got {threads!r}")
        if not 1 <= int(threads) <= available:
            raise ConfigError(
                f"DrivingTask: 'threads' must be in 1..{available} (NUMBA_NUM_THREADS), "
                f"got {threads}"
            )
        return int(threads) if self.backend == "numba" else 1

    # -- actions ---------------------------------------------------------------------------------

    def physical_action(self, action: Any) -> np.ndarray:
        """Validate a batch of actions (``[B, 2]`` in [-1, 1] or ``[B]`` indices) and return the
        physical (acceleration [m/s^2], steering [rad]) ``[B, 2]``. Continuous values outside
        [-1, 1] are clipped; NaN, inf, wrong shapes and out-of-range indices raise ActionError."""
        batch = self.num_slots
        if self.action_kind == "continuous":
            try:  # float32 (what policies give) goes to the compiled scaling as it is
                floating = isinstance(action, np.ndarray) and action.dtype in _FLOAT_TYPES
                array = action if floating else np.asarray(action, dtype=np.float64)
            except (TypeError, ValueError):
                raise ActionError(
                    f"action must be numeric (acceleration, steering) in [-1, 1], got {action!r}"
                ) from None
            if array.shape != (batch, 2):
                raise ActionError(
                    f"action must have shape {(2,) if batch == 1 else (batch, 2)} "
                    f"(acceleration, steering) in [-1, 1], got shape {array.shape}"
                )
            if self._linear_scaling:  # the backend's fast scaling, when it has one
                out = self.engine.scale_actions(array, self._action_scale)
                if out is not None:
                    return out
            if not np.isfinite(array).all():
                raise ActionError(f"action holds NaN or inf: {array.tolist()}; pass finite values")
            if not self._linear_scaling:  # the kernel's own mapping, as for discrete actions
                return np.asarray(self.kernel.scale_action(array), np.float64)
            # KinematicBicycle.scale_action, written for speed at small B
            clipped = np.clip(array.astype(np.float64, copy=False), -1.0, 1.0)
            return clipped * self._action_scale
        array = np.asarray(action)
        if array.shape != (batch,) or not (
            np.issubdtype(array.dtype, np.integer)
            or (np.issubdtype(array.dtype, np.floating) and np.all(array == np.round(array)))
        ):
            raise ActionError(
                f"discrete action must be {'an integer' if batch == 1 else f'{batch} integers'} in "
                f"0..{len(self.meta_actions) - 1}, got {action!r}"
            )
        index = array.astype(np.int64)
        if np.any(index < 0) or np.any(index >= len(self.meta_actions)):
            raise ActionError(
                f"discrete action out of range 0..{len(self.meta_actions) - 1}: {index.tolist()}"
            )
        return self._meta_physical[index]

    def expert_action(self) -> np.ndarray:
        """``[B, 2]`` normalised actions that make the ego track the logged expert: closed
        loop from the *simulated* state, by the kernel's ``track``
        (:meth:`~emdp_drive.ego_kernel.KinematicBicycle.track`)."""
        sim = self.sim
        lengths = self.demos.lengths[sim.episode]
        nxt = np.minimum(sim.step_index + 1, lengths - 1)
        after = np.minimum(sim.step_index + 2, lengths - 1)
        target = self.demos.responsive[sim.episode, nxt]
        following = self.demos.responsive[sim.episode, after]
        physical = self.kernel.track(sim.responsive, target, following, after == nxt)
        return self.kernel.normalise_action(physical).astype(np.float32)

    # -- episode control -------------------------------------------------------------------------

    def reset(self, mask: np.ndarray | None = None, **pin: Any) -> np.ndarray:
        """Reset the slots in ``mask`` (all when None); ``episode=``/``start=`` pin rho_0."""
        engine = self.engine
        slots = engine.reset(mask, self._obs_fresh, **pin)  # else observe() does all
        if slots.size:
            if engine.observes and self._obs_fresh:  # the backend observed the reset slots
                self._write_features()
            else:
                self._obs_fresh = False
        return slots

    def step(
        self, physical: np.ndarray, active: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Hold the physical action ``[B, 2]`` for ``steps_per_action`` steps.

        ``active`` [B] bool restricts the step to some slots (the others keep their state and
        report zeros). Returns reward ``[B]``, terminated ``[B]``, truncated ``[B]`` and every
        term by name (rewards summed over the held steps, flags or-ed).
        """
        batch = self.num_slots
        reward: np.ndarray
        terminated: np.ndarray
        truncated: np.ndarray
        if self.steps_per_action == 1:  # the sums below start from the first step's arrays
            reward, terminated, truncated = np.empty(0), np.empty(0, bool), np.empty(0, bool)
        else:
            reward = np.zeros(batch)
            terminated = np.zeros(batch, bool)
            truncated = np.zeros(batch, bool)
        terms: dict[str, np.ndarray] = {}
        if active is not None:
            active = np.asarray(active, bool)
        engine = self.engine
        for repeat in range(self.steps_per_action):
            step_reward, step_terminated, step_truncated, step_terms = engine.step(physical, active)
            if self.steps_per_action == 1:
                reward, terminated, truncated, terms = (
                    step_reward,
                    step_terminated,
                    step_truncated,
                    step_terms,
                )
                break
            reward += step_reward
            terminated |= step_terminated
            truncated |= step_truncated
            for name, value in step_terms.items():
                terms[name] = terms[name] + value if name in terms else value.copy()
            done = terminated | truncated
            if repeat + 1 < self.steps_per_action:
                if done.all():
                    break
                active = ~done if active is None else active & ~done
        engine.end_step()
        if engine.observes:
            self._write_features()  # the backend wrote the built-in columns
        self._obs_fresh = engine.observes
        return reward, terminated, truncated & ~terminated, terms

    def observe(self) -> np.ndarray:
        """``[B, F]`` float32 observations of the current stitched state (a shared buffer)."""
        if self._obs_fresh:
            return self._obs
        self.engine.observe()
        self._write_features()
        self._obs_fresh = True
        return self._obs

    def _write_features(self) -> None:
        """Every slot's user features (``features``) into the columns after the built-in ones."""
        if self.features:
            sim = self.sim
            self.feature_values(
                sim.responsive,
                sim.episode,
                sim.step_index,
                lambda: sim.unresponsive,
                out=self._obs[:, self._base_size :],
            )

    def feature_values(
        self,
        ego: np.ndarray,
        episode: np.ndarray,
        step: np.ndarray,
        others: Any,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """The user features ``[B, F - observation_config.size]`` float32 of egos ``ego``
        ``[B, 4]`` in episodes ``episode`` [B] at steps ``step`` [B]; ``others`` is a callable
        returning the replayed vehicles there (read only by features that need them)."""
        if out is None:
            out = np.zeros((len(ego), self.observation_size - self._base_size), np.float32)
        size = self._ego_size[episode]
        inputs = FeatureInputs(
            ego=ego,
            ego_length=size[:, 0],
            ego_width=size[:, 1],
            episode=episode,
            step=step,
            log_time=self._episode_t0[episode] + step * self.kernel.dt,
            others=others,
        )
        write_features(self.features, inputs, out)
        return out

    def collided(self) -> np.ndarray:
        """``[B]`` bool: the ego's box overlaps a replayed vehicle now."""
        return self._collided

    def log_time(self) -> np.ndarray:
        """``[B]`` the current time of each slot in its log's clock [s]."""
        return self._episode_t0[self.sim.episode] + self.sim.step_index * self.kernel.dt

    @property
    def ego_size(self) -> np.ndarray:
        """``[E, 2]`` the ego's (length, width) [m] in each episode (read-only)."""
        view = self._ego_size.view()
        view.flags.writeable = False
        return view

    def slot_time_and_ego(self, slot: int) -> tuple[float, str]:
        """(the log time [s], the ego id) of one slot: :meth:`log_time` and :meth:`ego_ids`
        for a single env without building the batch's arrays."""
        episode = int(self.sim.episode[slot])
        time = float(self._episode_t0[episode]) + int(self.sim.step_index[slot]) * self._dt
        return time, self._episode_ids[episode]

    def ego_ids(self) -> list[str]:
        """The ego vehicle id of each slot."""
        return [self._episode_ids[e] for e in self.sim.episode]
