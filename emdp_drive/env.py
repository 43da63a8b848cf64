"""`EgoReplayEnv`: the driving eMDP as a gymnasium env, on a batched `DrivingTask`.

:class:`DrivingTask` owns everything batched (the :class:`~emdp_drive.core.StitchedSim` over B
slots, the kernel, action scaling, observations); :class:`EgoReplayEnv` is its B = 1 gymnasium
adapter. Vector envs reuse :class:`DrivingTask` with B > 1.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from ..core import (
    TERMINATION_PENALTY,
    LogDistance,
    RewardTerm,
    StitchedSim,
    TerminationTerm,
    reset_pins,
)
from ..default_log import DEFAULT_LOG
from ..ego_kernel import META_ACTIONS, BicycleParams, EgoKernel, KinematicBicycle
from ..errors import ActionError, ConfigError
from ..log_replay import REPLAY_FIELDS, DrivingLog, load_log, to_demonstrations
from ..observation import ObservationConfig, observe
from ..render import TopDownView, render_topdown
from ..road import LaneSegments
from ..shaping import (
    CollisionTermination,
    DivergenceTermination,
    ProximityCost,
    ego_collides,
    state_log_distance,
)
from . import _fused

__all__ = [
    "ENV_ID",
    "DrivingTask",
    "EgoReplayEnv",
    "ObservationConfig",
    "observe",
    "register",
]

ENV_ID = "emdp_drive/EgoReplay-v0"
_FLOAT_TYPES = (np.dtype(np.float32), np.dtype(np.float64))  # actions taken without a copy

LogsArg = DrivingLog | str | os.PathLike[str] | Sequence[DrivingLog | str | os.PathLike[str]]


def _as_logs(log: LogsArg) -> list[DrivingLog]:
    if isinstance(log, (DrivingLog, str, os.PathLike)):
        items: list[Any] = [log]
    elif isinstance(log, Sequence):
        items = list(log)
    else:
        raise ConfigError(
            f"EgoReplayEnv: 'log' must be a DrivingLog, a path or a sequence of them, got "
            f"{type(log).__name__}"
        )
    if not items:
        raise ConfigError("EgoReplayEnv: 'log' is an empty sequence; pass a DrivingLog or a path")
    out = []
    for item in items:
        if isinstance(item, DrivingLog):
            out.append(item)
        elif isinstance(item, (str, os.PathLike)):
            out.append(load_log(item))
        else:
            raise ConfigError(
                f"EgoReplayEnv: 'log' items must be DrivingLog or paths, got {type(item).__name__}"
            )
    return out


_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    """A UserWarning the first time ``message`` comes up in this process."""
    if message not in _WARNED:
        _WARNED.add(message)
        warnings.warn(message, UserWarning, stacklevel=4)


def _check_ego(ego: Any) -> None:
    """ConfigError unless ``ego`` is None, a vehicle id or column, "all", or a sequence of ids
    and columns (what :func:`~emdp_drive.log_replay.to_demonstrations` takes)."""

    def single(item: Any) -> bool:
        return isinstance(item, str) or (
            isinstance(item, int | np.integer) and not isinstance(item, bool)
        )

    if ego is None or single(ego):
        return
    if isinstance(ego, Sequence | np.ndarray) and len(ego) > 0 and all(single(e) for e in ego):
        return
    raise ConfigError(
        f"EgoReplayEnv: 'ego' must be a vehicle id (str), a column (int), 'all', or a non-empty "
        f"list of them, got {ego!r}"
    )


class DrivingTask:
    """The driving eMDP over B slots: demonstrations from logs, a bicycle kernel, terms, actions.

    Args:
        logs: a :class:`DrivingLog`, a path to a saved log, or a sequence of them.
        ego: which vehicle(s) are the ego (see :func:`~emdp_drive.log_replay.to_demonstrations`).
        kernel: the ego kernel; default a :class:`KinematicBicycle` with ``lf = lr`` = half the
            median ego length and the log's dt. Its dt must equal the logs' dt.
        reward_terms: default ``(state_log_distance(),)`` = Eq. 5 on (x, y, 20 heading,
            speed); ``(position_log_distance(),)`` for the paper's position-only distance.
        terminations: default ``(CollisionTermination(),)`` (App. D); ``()`` for none.
        action: ``"continuous"`` (``Box([-1, 1]^2)`` -> acceleration, steering) or ``"discrete"``
            (indices into ``meta_actions``).
        meta_actions: ``[M, 2]`` normalised actions of the discrete set (default
            :data:`~emdp_drive.ego_kernel.META_ACTIONS`).
        steps_per_action: log steps simulated per action (the action is held); rewards add up.
        observation: the observation layout.
        window, stride: split long presences into episodes of ``window`` steps.
        num_slots: B.
        seed: the slots' random streams (rho_0 draws).
        penalize_termination: charge a terminated episode its last reward for every step it
            skipped (see :class:`~emdp_drive.core.StitchedSim`), so crashing never pays.
        backend: ``"auto"`` (compiled when numba is installed and every term is a built-in one),
            ``"numba"`` (require it) or ``"numpy"``. Both give the same numbers; ``backend``
            on the instance says which one runs.
        threads: threads of the compiled step (default 1, serial; at most
            ``NUMBA_NUM_THREADS``). More threads pay off only on cores nothing else uses: a
            parallel step waits for its slowest thread (see ``docs/driving_env.md``).
    """

    def __init__(
        self,
        logs: LogsArg,
        *,
        ego: Any = None,
        kernel: EgoKernel | None = None,
        reward_terms: Sequence[RewardTerm] | None = None,
        terminations: Sequence[TerminationTerm] | None = None,
        action: str = "continuous",
        meta_actions: np.ndarray | None = None,
        steps_per_action: int = 1,
        observation: ObservationConfig | None = None,
        window: int | None = None,
        stride: int | None = None,
        num_slots: int = 1,
        seed: int | None = None,
        backend: str = "auto",
        penalize_termination: bool = True,
        threads: int = 1,
    ) -> None:
        self.logs = _as_logs(logs)
        _check_ego(ego)
        self.demos = to_demonstrations(self.logs, ego=ego, window=window, stride=stride)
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
                f"EgoReplayEnv: 'kernel' {type(kernel).__name__} lacks {missing} of the "
                "ego_kernel.EgoKernel contract; see KinematicBicycle or Unicycle"
            )
        if abs(kernel.dt - dt) > 1e-9:
            raise ConfigError(
                f"EgoReplayEnv: kernel dt {kernel.dt} s differs from the log dt {dt} s; "
                "build the kernel with the log's dt (e.g. BicycleParams(dt=log.dt)) or "
                "resample the log"
            )
        if action not in ("continuous", "discrete"):
            raise ConfigError(
                f"EgoReplayEnv: 'action' must be 'continuous' or 'discrete', got {action!r}"
            )
        if int(steps_per_action) < 1:
            raise ConfigError(
                f"EgoReplayEnv: 'steps_per_action' must be >= 1, got {steps_per_action}"
            )
        self.kernel = kernel
        self.action_kind = action
        self.meta_actions = np.asarray(
            META_ACTIONS if meta_actions is None else meta_actions, np.float32
        )
        if (
            self.meta_actions.ndim != 2
            or self.meta_actions.shape[1] != 2
            or not np.all(np.abs(self.meta_actions) <= 1)
        ):
            raise ConfigError("EgoReplayEnv: 'meta_actions' must be [M, 2] in [-1, 1]")
        self.steps_per_action = int(steps_per_action)
        config = ObservationConfig() if observation is None else observation
        if not isinstance(config, ObservationConfig):
            raise ConfigError(
                "EgoReplayEnv: 'observation' must be an ObservationConfig, got "
                f"{type(config).__name__}"
            )
        # lane_features=None: the lane group when every log carries its road
        self.observation_config = config.resolved(all(log.road is not None for log in self.logs))
        self.lanes = self._lane_segments()
        self.sim = StitchedSim(
            self.demos,
            kernel,
            num_slots=num_slots,
            reward_terms=(state_log_distance(),) if reward_terms is None else reward_terms,
            termination_terms=(CollisionTermination(),) if terminations is None else terminations,
            seed=seed,
            penalize_termination=penalize_termination,
        )
        self.num_slots = self.sim.num_slots
        self.backend = self._choose_backend(backend)
        self.threads = self._choose_threads(threads)
        batch = self.num_slots
        info = self.demos.episode_info
        self._ego_size = np.stack([info["ego_length"], info["ego_width"]], -1).astype(np.float64)
        t0 = np.array([log.t0 for log in self.logs])
        self._episode_t0 = t0[info["log_index"]] + info["start_step"] * dt
        self._episode_ids = [
            str(self.logs[int(i)].ids[int(c)])
            for i, c in zip(info["log_index"], info["ego_column"], strict=True)
        ]
        self._others = np.zeros((batch, self.demos.unresponsive["x"].shape[2], 6), np.float64)
        buffers = {name: self._others[..., k] for k, name in enumerate(REPLAY_FIELDS[:-1])}
        buffers["valid"] = np.zeros(self._others.shape[:2], bool)
        self.sim.provide_buffers(buffers)
        self._collided = np.zeros(batch, bool)
        self._obs = np.zeros((batch, self.observation_config.size), np.float32)
        self._obs_fresh = False
        self._action_scale = np.array(kernel.action_scale, np.float64)  # symmetric, [2]
        self._meta_physical = kernel.scale_action(self.meta_actions)
        if self.backend == "numba":
            self._setup_fused()
        if action == "continuous":
            self.single_action_space: gym.Space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        else:
            self.single_action_space = gym.spaces.Discrete(len(self.meta_actions))
        size = self.observation_config.size
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (size,), np.float32)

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
                f"EgoReplayEnv: ObservationConfig(lane_features=True) needs road geometry, but "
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

    def _fused_terms(self) -> dict[str, Any] | None:
        """The built-in terms by role, or None when some part needs the generic NumPy path."""
        return self._fused_plan()[0]

    def _fused_plan(self) -> tuple[dict[str, Any] | None, str]:
        """(the built-in terms by role, "") or (None, why the compiled step cannot run)."""
        if self.kernel.compiled_params() is None:
            return None, f"the kernel {type(self.kernel).__name__} has no compiled form"
        roles: dict[str, Any] = {}
        for term in self.sim.reward_terms:
            if isinstance(term, LogDistance) and "log" not in roles:
                weights = term.weights
                angular = term.angular
                if (weights is not None and len(weights) != 4) or (
                    angular is not None and tuple(angular) != (False, False, True, False)
                ):
                    return None, f"the reward term {term.name!r} is not on (x, y, heading, speed)"
                if angular is None and weights is not None and weights[2] != 0:
                    return None, f"the reward term {term.name!r} weighs an unwrapped heading"
                roles["log"] = term
            elif isinstance(term, ProximityCost) and "proximity" not in roles:
                roles["proximity"] = term
            else:
                return (
                    None,
                    f"the reward term {term.name!r} ({type(term).__name__}) is not built in",
                )
        for term in self.sim.termination_terms:
            if isinstance(term, CollisionTermination) and "collision" not in roles:
                roles["collision"] = term
            elif isinstance(term, DivergenceTermination) and "divergence" not in roles:
                roles["divergence"] = term
            else:
                return None, (
                    f"the termination term {term.name!r} ({type(term).__name__}) is not built in"
                )
        return roles, ""

    def _choose_backend(self, backend: str) -> str:
        if backend not in ("auto", "numba", "numpy"):
            raise ConfigError(
                f"EgoReplayEnv: 'backend' must be 'auto', 'numba' or 'numpy', got {backend!r}"
            )
        roles, why = self._fused_plan()
        if backend == "numba":
            if not _fused.AVAILABLE:
                raise ConfigError(
                    "EgoReplayEnv: backend='numba' needs numba: pip install 'emdp_drive[fast]'"
                )
            if roles is None:
                raise ConfigError(
                    f"EgoReplayEnv: backend='numba' cannot run this task: {why}; the compiled "
                    "step runs the KinematicBicycle with LogDistance, ProximityCost, "
                    "CollisionTermination and DivergenceTermination; use backend='numpy'"
                )
            return "numba"
        if backend == "auto" and _fused.AVAILABLE:
            if roles is not None:
                return "numba"
            _warn_once(
                f"DrivingTask: the NumPy path runs (about 20x slower than the compiled step) "
                f"because {why}; pass backend='numpy' to silence this"
            )
        return "numpy"

    def _choose_threads(self, threads: int) -> int:
        available = _fused.threads()
        if isinstance(threads, bool) or not isinstance(threads, int | np.integer):
            raise ConfigError(f"EgoReplayEnv: 'threads' must be an int, got {threads!r}")
        if not 1 <= int(threads) <= available:
            raise ConfigError(
                f"EgoReplayEnv: 'threads' must be in 1..{available} (NUMBA_NUM_THREADS), "
                f"got {threads}"
            )
        return int(threads) if self.backend == "numba" else 1

    def _setup_fused(self) -> None:
        roles = self._fused_terms()
        assert roles is not None
        self._roles = roles
        params = self.kernel.compiled_params()
        assert params is not None and len(params) == len(_fused.Param)
        self._params = np.ascontiguousarray(params, np.float64)
        T = _fused.Term
        terms = np.zeros(len(T))
        log = roles.get("log")
        weights = (1.0, 1.0, 1.0, 1.0) if log is None or log.weights is None else log.weights
        terms[[T.LOG_WX, T.LOG_WY, T.LOG_WH, T.LOG_WV]] = weights
        terms[T.LOG_SCALE] = 0.0 if log is None else log.scale
        terms[T.LOG_ON] = float(log is not None)
        terms[T.COLLISION_ON] = float("collision" in roles)
        terms[T.DIVERGENCE_ON] = float("divergence" in roles)
        terms[T.PENALTY_ON] = float(self.sim.penalize_termination)
        prox = roles.get("proximity")
        if prox is not None:
            terms[T.PROX_ON] = 1.0
            terms[T.PROX_MIN_GAP] = prox.min_gap
            terms[T.PROX_HEADWAY] = prox.time_headway
            terms[T.PROX_MIN_LAT] = prox.min_lateral_gap
            terms[T.PROX_LAT_MARGIN] = prox.lateral_margin
            terms[T.PROX_WEIGHT] = prox.weight
        div = roles.get("divergence")
        terms[T.DIV_MAX] = np.inf if div is None else div.max_distance
        cfg = self.observation_config
        layout = cfg.layout()
        terms[T.K] = cfg.num_neighbors
        terms[T.MAX_RANGE] = cfg.max_range
        terms[T.POS_SCALE] = cfg.position_scale
        terms[T.SPEED_SCALE] = cfg.speed_scale
        terms[T.SIZE_SCALE] = cfg.size_scale
        terms[T.LANE_ON] = float(self.lanes is not None)
        terms[T.LANE_BASE] = layout["lane"].start if "lane" in layout else -1
        terms[T.LEADER_ON] = float(bool(cfg.leader_features))
        terms[T.LEADER_BASE] = layout["leaders"].start if "leaders" in layout else -1
        terms[T.LANE_WIDTH] = cfg.lane_width
        self._terms = terms
        if self.lanes is None:  # the kernels take the arrays either way
            lane_arrays = (np.zeros((1, 1, 8)), np.ones(1, np.int64))
        else:
            lane_arrays = (self.lanes.packed, self.lanes.count)
        batch = self.num_slots
        demos = self.demos
        self._replay = demos.unresponsive["x"].base  # the packed [S, T, N, 8] block
        if self._replay is None or self._replay.shape[-1] != 8:
            raise ConfigError("DrivingTask: demonstrations are not in the packed driving layout")
        # the largest replayed box (padding holds 1 m): the kernels' bound on who is near
        terms[T.OTHER_MAX_LENGTH] = float(self._replay[..., 4].max(initial=0.0))
        terms[T.OTHER_MAX_WIDTH] = float(self._replay[..., 5].max(initial=0.0))
        self._rewards = np.zeros((batch, 3))
        self._total = np.zeros(batch)
        self._flags = np.zeros((batch, 4), bool)
        k = max(cfg.num_neighbors, 1)
        rows = batch if self.threads > 1 else 1  # a row per slot only when slots run at once
        self._all_active = np.ones(batch, bool)
        self._fused_kernel = _fused.fused_step_parallel if self.threads > 1 else _fused.fused_step
        # (term name, output buffer, column) of every term the step reports
        columns = {
            "log": (self._rewards, 0),
            "proximity": (self._rewards, 1),
            "collision": (self._flags, 0),
            "divergence": (self._flags, 1),
        }
        self._term_columns = [(term.name, *columns[role]) for role, term in roles.items()]
        if self.sim.penalize_termination:
            self._term_columns.append((TERMINATION_PENALTY, self._rewards, 2))
        # what the compiled step, observe and reset read and write besides the slots' state
        self._scene = _fused.Scene(
            source=demos.source,
            offset=demos.offset,
            self_index=demos.self_index,
            ego_size=self._ego_size,
            replay=self._replay,
            replay_valid=demos.unresponsive["valid"],
            terms=self._terms,
            obs=self._obs,
            collided=self._collided,
            # the K nearest of each slot, also the kernels' hint for the next scan: distinct
            # columns or -1 (_fused._scan_vehicles)
            near_index=np.full((batch, k), -1, np.int64),
            scratch_dist=np.zeros((rows, self._replay.shape[2])),
            scratch_index=np.zeros((rows, self._replay.shape[2]), np.int64),
            scratch_leader=np.zeros((rows, 12)),
            lanes=lane_arrays[0],
            lane_count=lane_arrays[1],
            episode_road=np.ascontiguousarray(self.demos.episode_info["log_index"], np.int64),
        )

    def _step_fused(
        self, physical: np.ndarray, active: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        sim = self.sim
        demos = self.demos
        if self.threads > 1:
            _fused.set_threads(self.threads)  # numba's count is per calling thread
        pending = self._fused_kernel(
            physical,
            self._all_active if active is None else active,
            sim.responsive,
            sim.episode,
            sim.step_index,
            sim._needs_reset,
            demos.responsive,
            demos.lengths,
            self._params,
            self._rewards,
            self._total,
            self._flags,
            self._scene,
        )
        if pending:
            raise ConfigError(
                "StitchedSim.step: some slots finished (or were never reset); call reset(mask) on "
                "them before stepping"
            )
        sim.mark_unresponsive_stale()  # the kernel read the replay in place
        terms = {}
        for name, source, column in self._term_columns:
            terms[name] = source[:, column].copy()
        return self._total.copy(), self._flags[:, 3].copy(), self._flags[:, 2].copy(), terms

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
            if self.backend == "numba":
                out = np.empty((batch, 2))
                if _fused.scale_actions(array, self._action_scale, out):
                    return out
            if not np.isfinite(array).all():
                raise ActionError(f"action holds NaN or inf: {array.tolist()}; pass finite values")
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
        if self.backend == "numba":
            return self._reset_fused(mask, **pin)
        slots = self.sim.reset(mask, **pin)
        if slots.size:
            self._collided[slots] = self._collides(slots)
            self._obs_fresh = False
        return slots

    def _reset_fused(self, mask: np.ndarray | None, **pin: Any) -> np.ndarray:
        """``StitchedSim.reset`` with one compiled pass (begin, collide, observe) after the
        starts are drawn (``StitchedSim.pick_starts``); the same state as the NumPy path."""
        sim, demos = self.sim, self.demos
        slots, episode, start = sim.pick_starts(mask, **pin)  # drawn (compiled) or pinned
        if slots.size == 0:
            return slots
        if pin:  # pins broadcast read-only: the kernel is compiled for writable int64 arrays
            episode = np.array(episode, np.int64)
            start = np.array(start, np.int64)
        _fused.fused_reset(
            slots,
            episode,
            start,
            sim.episode,
            sim.start,
            sim.step_index,
            sim._needs_reset,
            sim.responsive,
            demos.responsive,
            self._scene,
            self._obs_fresh,  # else observe() computes every slot anyway
        )
        sim.write_episode_info(slots)
        sim.mark_unresponsive_stale()
        return slots

    def _observe_fused(self, slots: np.ndarray) -> None:
        sim = self.sim
        _fused.fused_observe(slots, sim.responsive, sim.episode, sim.step_index, self._scene)

    def _collides(self, slots: np.ndarray) -> np.ndarray:
        sim = self.sim
        others = {key: value[slots] for key, value in sim.unresponsive.items()}
        size = self._ego_size[sim.episode[slots]]
        return ego_collides(sim.responsive[slots], size[:, 0], size[:, 1], others)

    def step(
        self, physical: np.ndarray, active: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Hold the physical action ``[B, 2]`` for ``steps_per_action`` steps.

        ``active`` [B] bool restricts the step to some slots (the others keep their state and
        report zeros). Returns reward ``[B]``, terminated ``[B]``, truncated ``[B]`` and every
        term by name (rewards summed over the held steps, flags or-ed).
        """
        batch = self.num_slots
        if self.steps_per_action == 1:  # the sums below start from the first step's arrays
            reward = terminated = truncated = np.empty(0)
        else:
            reward = np.zeros(batch)
            terminated = np.zeros(batch, bool)
            truncated = np.zeros(batch, bool)
        terms: dict[str, np.ndarray] = {}
        if active is not None:
            active = np.asarray(active, bool)
        fused = self.backend == "numba"
        for repeat in range(self.steps_per_action):
            if fused:
                step_reward, step_terminated, step_truncated, step_terms = self._step_fused(
                    physical, active
                )
            else:
                result = self.sim.step(physical, active=active)
                step_reward, step_terminated, step_truncated = (
                    result.reward,
                    result.terminated,
                    result.truncated,
                )
                step_terms = {**result.reward_terms, **result.termination_terms}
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
        if not fused:
            self._collided[:] = self._collides(np.arange(batch))
        self._obs_fresh = fused
        return reward, terminated, truncated & ~terminated, terms

    def observe(self) -> np.ndarray:
        """``[B, F]`` float32 observations of the current stitched state (a shared buffer)."""
        if self._obs_fresh:
            return self._obs
        sim = self.sim
        size = self._ego_size[sim.episode]
        if self.backend == "numba":
            self._observe_fused(np.arange(self.num_slots))
        else:
            observe(
                sim.responsive,
                size[:, 0],
                size[:, 1],
                sim.unresponsive,
                self.observation_config,
                out=self._obs,
                lanes=self.lane_inputs(sim.episode),
            )
        self._obs_fresh = True
        return self._obs

    def collided(self) -> np.ndarray:
        """``[B]`` bool: the ego's box overlaps a replayed vehicle now."""
        return self._collided

    def log_time(self) -> np.ndarray:
        """``[B]`` the current time of each slot in its log's clock [s]."""
        return self._episode_t0[self.sim.episode] + self.sim.step_index * self.kernel.dt

    def ego_ids(self) -> list[str]:
        """The ego vehicle id of each slot."""
        return [self._episode_ids[e] for e in self.sim.episode]


class EgoReplayEnv(gym.Env[np.ndarray, Any]):
    """The driving eMDP for one ego: a ``gymnasium.Env`` (registered as ``emdp_drive/EgoReplay-v0``).

    Each episode starts at a uniformly drawn (episode, step) of the demonstrations (the logged
    expert ego's state there), advances the ego with the kinematic bicycle, replays every other
    vehicle from the log, and ends with ``truncated=True`` at the log's end (the ego's last valid
    step) or ``terminated=True`` when a termination term fires (collision by default).

    ``info`` holds ``reward_terms`` and ``termination_terms`` (name -> value), ``expert`` (the
    logged ego [4]: x, y, heading, speed), ``ego`` (the simulated ego [4]), ``collision``,
    ``log_time`` [s], ``ego_id``, ``episode`` and ``step``.

    Args: see :class:`DrivingTask`; ``render_mode`` is None or ``"rgb_array"``; ``view`` sets the
    camera of the top-down frames.

    Reset options: ``{"episode": i, "start": t}`` pins the start instead of drawing it.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012

    def __init__(
        self,
        log: LogsArg = DEFAULT_LOG,
        *,
        ego: Any = None,
        kernel: EgoKernel | None = None,
        reward_terms: Sequence[RewardTerm] | None = None,
        terminations: Sequence[TerminationTerm] | None = None,
        action: str = "continuous",
        meta_actions: np.ndarray | None = None,
        steps_per_action: int = 1,
        observation: ObservationConfig | None = None,
        window: int | None = None,
        stride: int | None = None,
        render_mode: str | None = None,
        view: TopDownView | None = None,
        seed: int | None = None,
        backend: str = "auto",
        penalize_termination: bool = True,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(
                f"EgoReplayEnv: 'render_mode' must be None or 'rgb_array', got {render_mode!r}"
            )
        self.task = DrivingTask(
            log,
            ego=ego,
            kernel=kernel,
            reward_terms=reward_terms,
            terminations=terminations,
            action=action,
            meta_actions=meta_actions,
            steps_per_action=steps_per_action,
            observation=observation,
            window=window,
            stride=stride,
            num_slots=1,
            seed=seed,
            backend=backend,
            penalize_termination=penalize_termination,
        )
        self.action_space = self.task.single_action_space
        self.observation_space = self.task.single_observation_space
        self.render_mode = render_mode
        self.view = view or TopDownView()
        self._reward_names = [term.name for term in self.task.sim.reward_terms]
        if self.task.sim.penalize_termination:
            self._reward_names.append(TERMINATION_PENALTY)
        self._termination_names = [term.name for term in self.task.sim.termination_terms]
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.task.kernel.dt)}
        self._started = False

    @property
    def sim(self) -> StitchedSim:
        """The underlying one-slot stitched simulation."""
        return self.task.sim

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self.task.sim.reseed(seed)
        pin = reset_pins(options, "EgoReplayEnv")
        self.task.reset(None, **pin)
        self._started = True
        return self.task.observe()[0].copy(), self._info({}, {})

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self._started:
            raise ConfigError("EgoReplayEnv.step: call reset() first")
        task = self.task
        physical = task.physical_action(np.asarray(action)[None] if np.ndim(action) else [action])
        reward, terminated, truncated, terms = task.step(physical)
        done_terminated, done_truncated = bool(terminated[0]), bool(truncated[0])
        if done_terminated or done_truncated:
            self._started = False
        obs = task.observe()[0].copy()
        reward_terms = {name: float(terms[name][0]) for name in self._reward_names}
        termination_terms = {name: bool(terms[name][0]) for name in self._termination_names}
        info = self._info(reward_terms, termination_terms)
        return obs, float(reward[0]), done_terminated, done_truncated, info

    def expert_action(self) -> np.ndarray:
        """``[2]`` the normalised action that tracks the logged expert from the current state."""
        return self.task.expert_action()[0]

    def _info(
        self, reward_terms: dict[str, float], termination_terms: dict[str, bool]
    ) -> dict[str, Any]:
        task = self.task
        sim = task.sim
        episode, step = int(sim.episode[0]), int(sim.step_index[0])
        return {
            "reward_terms": reward_terms,
            "termination_terms": termination_terms,
            "expert": task.demos.responsive[episode, step].copy(),
            "ego": sim.responsive[0].copy(),
            "collision": bool(task._collided[0]),
            "log_time": float(task._episode_t0[episode] + step * task.kernel.dt),
            "ego_id": task._episode_ids[episode],
            "demo_episode": episode,
            "step": step,
        }

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode != "rgb_array":
            return None
        sim = self.task.sim
        info = sim.episode_info
        others = {key: value[0] for key, value in sim.unresponsive.items()}
        log = self.task.logs[int(self.task.demos.episode_info["log_index"][sim.episode[0]])]
        return render_topdown(
            sim.responsive[0],
            (float(info["ego_length"][0]), float(info["ego_width"][0])),
            others,
            expert=sim.expert[0],
            road=log.road,
            view=self.view,
            agent_type=log.agent_type,
            log_time=float(self.task.log_time()[0]),
        )


def register() -> None:
    """Register ``emdp_drive/EgoReplay-v0`` with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="emdp_drive.envs.gym_env:EgoReplayEnv",
            vector_entry_point="emdp_drive.envs.vector:make_vector_env",
        )
