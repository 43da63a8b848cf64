"""The compiled backend of :class:`~emdp_drive.envs.task.DrivingTask`: the numba step, reset
and observe (:mod:`._fused`) over a :class:`~emdp_drive.core.StitchedSim`'s state, and the NumPy
evaluation of the terms the compiled step does not compute itself (``COMPILED_TERMS``), on the
same transition.

:class:`FusedBackend` owns what only the compiled path needs: the term vector (``_fused.Term``
slots), the kernel parameters, the packed replay and its spatial index, the output buffers,
and the :class:`~._fused.Scene` record the compiled functions read. It keeps the contract of
:class:`~.numpy_backend.StepBackend`; the task holds one as ``task.compiled`` (and as its
``engine``) when ``backend == "numba"``, built from its simulator and settings: the backend
knows nothing of the task.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .._compile_notice import announce_compilation
from ..core import TERMINATION_PENALTY, StitchedSim
from ..errors import ConfigError
from ..fields import (
    FLAG_COLLIDED,
    FLAG_DIVERGED,
    FLAG_TERMINATED,
    FLAG_TRUNCATED,
    REPLAY_LENGTH,
    REPLAY_SIZE,
    REPLAY_WIDTH,
    REWARD_LOG,
    REWARD_PROXIMITY,
    STEP_FLAGS,
    STEP_REWARDS,
)
from ..log_replay import packed_replay
from ..observation import ObservationConfig
from ..road import LaneSegments
from . import _fused
from . import reactive as _reactive
from .compiled_terms import COMPILED_TERMS

__all__ = ["FusedBackend"]


class FusedBackend:
    """The compiled step of one :class:`~emdp_drive.envs.task.DrivingTask` (see the module)."""

    name = "numba"
    observes = True  # the compiled step and reset write the built-in observation columns

    def __init__(
        self,
        sim: StitchedSim,
        *,
        roles: Mapping[str, Any],
        observation: ObservationConfig,
        lanes: LaneSegments | None,
        threads: int,
        obs: np.ndarray,
        collided: np.ndarray,
        ego_size: np.ndarray,
    ) -> None:
        """Set up the compiled step of ``sim`` (a :class:`~emdp_drive.core.StitchedSim`, or a
        :class:`~emdp_drive.envs.reactive.ReactiveSim` for reactive replay) with the built-in
        terms ``roles`` (``DrivingTask``'s plan: term by role, and the extras), the resolved
        ``observation`` layout, the ``lanes`` it reads (None: no lane features) and ``threads``
        (1: serial). Observations are written into ``obs`` [B, F] float32 and the collision
        flags into ``collided`` [B] bool (the task's buffers, in place); ``ego_size`` [E, 2] is
        every episode's ego (length, width) [m]."""
        self.sim = sim
        self.threads = int(threads)
        self.reactive_state: _reactive.ReactiveState | None = (
            sim.reactive if isinstance(sim, _reactive.ReactiveSim) else None
        )
        if self.reactive_state is None:
            self._fused_kernel = (
                _fused.fused_step_parallel if self.threads > 1 else _fused.fused_step
            )
        else:  # the builds with the reactive branches (_fused._REACTIVE)
            self._fused_kernel = (
                _fused.fused_step_reactive_parallel
                if self.threads > 1
                else _fused.fused_step_reactive
            )
        announce_compilation(self._fused_kernel, _fused.fused_reset, _fused.fused_observe)
        self._roles = roles
        kernel: Any = sim.kernel  # an EgoKernel: DrivingTask checked its compiled form
        params = kernel.compiled_params()
        assert params is not None and len(params) == len(_fused.Param)
        self._params = np.ascontiguousarray(params, np.float64)
        T = _fused.Term
        terms = np.zeros(len(T))
        for entry in COMPILED_TERMS.values():
            entry.pack(roles.get(entry.role), terms)
        # the termination penalty is StitchedSim.termination_penalty, in NumPy after the step
        # (one rule for every path; it runs only for the slots that terminated)
        cfg = observation
        layout = cfg.layout()
        terms[T.K] = cfg.num_neighbors
        terms[T.MAX_RANGE] = cfg.max_range
        terms[T.POS_SCALE] = cfg.position_scale
        terms[T.SPEED_SCALE] = cfg.speed_scale
        terms[T.SIZE_SCALE] = cfg.size_scale
        terms[T.LANE_ON] = float(lanes is not None)
        terms[T.LANE_BASE] = layout["lane"].start if "lane" in layout else -1
        terms[T.LEADER_ON] = float(bool(cfg.leader_features))
        terms[T.LEADER_BASE] = layout["leaders"].start if "leaders" in layout else -1
        terms[T.LANE_WIDTH] = cfg.lane_width
        self.terms = terms
        if lanes is None:  # the kernels take the arrays either way
            lane_arrays = (np.zeros((1, 1, 8)), np.ones(1, np.int64))
        else:
            lane_arrays = (lanes.packed, lanes.count)
        # each road's lane segments in grid cells, so the lane group's nearest segment is sought
        # among the ego's neighbouring cells, not all of a city's thousands (_fused.LaneIndex)
        self.lane_index = _fused.build_lane_index(*lane_arrays)
        batch = sim.num_slots
        demos = sim.demos
        self.replay = packed_replay(demos)  # the packed [S, T, N, 8] block
        if self.replay is None or self.replay.shape[-1] != REPLAY_SIZE:
            raise ConfigError("DrivingTask: demonstrations are not in the packed driving layout")
        # the largest replayed box (padding holds 1 m): the kernels' bound on who is near
        terms[T.OTHER_MAX_LENGTH] = float(self.replay[..., REPLAY_LENGTH].max(initial=0.0))
        terms[T.OTHER_MAX_WIDTH] = float(self.replay[..., REPLAY_WIDTH].max(initial=0.0))
        self._rewards = np.zeros((batch, len(STEP_REWARDS)))  # fields.REWARD_*
        self._total = np.zeros(batch)
        self._flags = np.zeros((batch, len(STEP_FLAGS)), bool)  # fields.FLAG_*
        self._all_slots = np.arange(batch)
        k = max(cfg.num_neighbors, 1)
        rows = batch if self.threads > 1 else 1  # a row per slot only when slots run at once
        self._all_active = np.ones(batch, bool)
        # (term name, output buffer, column) of every term the step reports
        columns = {
            "log": (self._rewards, REWARD_LOG),
            "proximity": (self._rewards, REWARD_PROXIMITY),
            "collision": (self._flags, FLAG_COLLIDED),
            "divergence": (self._flags, FLAG_DIVERGED),
        }
        self._term_columns = [
            (term.name, *columns[role]) for role, term in roles.items() if role in columns
        ]
        self._extra_rewards = tuple(roles["extra_rewards"])
        self._extra_terminations = tuple(roles["extra_terminations"])
        replay_valid = demos.unresponsive["valid"]
        # the replay's vehicles per step in grid cells, so a slot's scan visits its neighbourhood
        # and not all N (_fused.SpatialIndex); small replays are cheaper to scan whole
        indexed = self.replay.shape[2] >= _fused.INDEX_MIN_VEHICLES
        cell = (float(_fused.INDEX_CELL[0]), float(_fused.INDEX_CELL[1]))  # profiling.index_cell
        index = (
            _fused.build_index(self.replay, replay_valid, cell) if indexed else _fused.empty_index()
        )
        terms[T.INDEX_ON] = float(indexed)
        self.spatial_index: _fused.SpatialIndex | None = index if indexed else None
        self.index_cell: tuple[float, float] | None = cell if indexed else None
        """(length along u, height along v) [m] of the cells the index was built with (before
        :func:`~._fused.build_index` enlarges them in sparse steps); None without an index."""
        reactive = self._reactive_arrays(rows, replay_valid)
        # what the compiled step, observe and reset read and write besides the slots' state
        self.scene = _fused.Scene(
            source=demos.source,
            offset=demos.offset,
            self_index=demos.self_index,
            ego_size=ego_size,
            replay=self.replay,
            replay_valid=replay_valid,
            terms=self.terms,
            obs=obs,
            collided=collided,
            # the K nearest of each slot, also the kernels' hint for the next scan: distinct
            # columns or -1 (_fused._scan_vehicles)
            near_index=np.full((batch, k), -1, np.int64),
            scratch_dist=np.zeros((rows, self.replay.shape[2])),
            scratch_index=np.zeros((rows, self.replay.shape[2]), np.int64),
            scratch_leader=np.zeros((rows, 16)),  # leader bands and the index's box
            # each slot's band leaders of its last step (-1: none), prefetched for its next
            leader_hint=np.full((batch, 3), -1, np.int64),
            lanes=lane_arrays[0],
            lane_count=lane_arrays[1],
            episode_road=np.ascontiguousarray(demos.episode_info["log_index"], np.int64),
            index_grid=index.grid,
            index_shape=index.shape,
            index_bounds=index.bounds,
            index_column=index.column,
            index_position=index.position,
            lane_grid=self.lane_index.grid,
            lane_cells=self.lane_index.cells,
            **reactive,
        )

    def _reactive_arrays(self, rows: int, replay_valid: np.ndarray) -> dict[str, np.ndarray]:
        """The scene's reactive-replay fields: the simulator's :class:`~.reactive.ReactiveState`
        (shared with the NumPy side, which overlays ``sim.unresponsive`` from it) and a scan
        row per work row; [1]-sized stubs (``RParam.ON`` = 0) without reactive replay."""
        sim = self.sim
        state = self.reactive_state
        plain = self.terms.copy()
        plain[_fused.Term.INDEX_ON] = 0.0  # an overlay row is scanned whole
        if state is None:
            params = np.zeros(len(_reactive.RParam))
            state = _reactive.ReactiveState.empty(1, 1)
            rows, num = 1, 1
        else:
            assert isinstance(sim, _reactive.ReactiveSim) and self.replay is not None
            params = sim.reactive_params
            num = self.replay.shape[2]
        return {
            "reactive_params": params,
            "reactive_column": state.column,
            "reactive_time": state.time,
            "reactive_speed": state.speed,
            "reactive_work": state.work,
            "overlay": np.zeros((rows, 1, num, 8)),
            # the layout of replay_valid, so the compiled scan takes either
            "overlay_valid": np.zeros((rows, 1, num), bool)
            if replay_valid.flags.c_contiguous
            else np.zeros((rows, 1, num, 1), bool)[..., 0],
            "terms_plain": plain,
        }

    def step(
        self, physical: np.ndarray, active: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        sim = self.sim
        demos = sim.demos
        extras = self._extra_rewards or self._extra_terminations
        previous = sim.responsive.copy() if extras else sim.responsive
        if self.threads > 1:
            _fused.set_threads(self.threads)  # numba's count is per calling thread
        pending = self._fused_kernel(
            physical,
            self._all_active if active is None else active,
            sim.responsive,
            sim.episode,
            sim.step_index,
            sim.needs_reset_flags,
            demos.responsive,
            demos.lengths,
            self._params,
            self._rewards,
            self._total,
            self._flags,
            self.scene,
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
        if extras:
            return self._with_extra_terms(previous, physical, active, terms)
        reward, terminated = self._total.copy(), self._flags[:, FLAG_TERMINATED].copy()
        if sim.penalize_termination:
            penalty = sim.termination_penalty(terminated, terms)
            terms[TERMINATION_PENALTY] = penalty
            reward += penalty
        return reward, terminated, self._flags[:, FLAG_TRUNCATED].copy(), terms

    def _with_extra_terms(
        self,
        previous: np.ndarray,
        physical: np.ndarray,
        active: np.ndarray | None,
        terms: dict[str, np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """The compiled step's result with the extra (non-built-in) terms evaluated in NumPy on
        the same transition, combined as ``StitchedSim.step`` combines them: rewards summed,
        terminations or-ed, then the termination penalty on the whole reward."""
        sim = self.sim
        transition = sim.transition_after(previous, physical)
        # log and proximity (0 when off)
        reward = self._rewards[:, REWARD_LOG] + self._rewards[:, REWARD_PROXIMITY]
        terminated = self._flags[:, FLAG_TERMINATED].copy()
        for term in self._extra_rewards:
            value = np.asarray(term(transition), np.float64)
            if active is not None:
                value = np.where(active, value, 0.0)
            terms[term.name] = value
            reward = reward + value
        for term in self._extra_terminations:
            flag = np.asarray(term(transition), bool)
            if active is not None:
                flag = flag & active
            terms[term.name] = flag
            terminated |= flag
        if sim.penalize_termination:
            penalty = sim.termination_penalty(terminated, terms)
            terms[TERMINATION_PENALTY] = penalty
            reward = reward + penalty
        sim.end_episodes(terminated)
        return reward, terminated, self._flags[:, FLAG_TRUNCATED].copy(), terms

    def reset(self, mask: np.ndarray | None, observe: bool, **pin: Any) -> np.ndarray:
        """``StitchedSim.reset`` with one compiled pass (begin, collide and, with ``observe``,
        observe) after the starts are drawn (``StitchedSim.pick_starts``); the same state as
        the NumPy path."""
        sim, demos = self.sim, self.sim.demos
        if self.reactive_state is not None:  # a reset slot's vehicles are pure replay again
            self.reactive_state.clear(sim.reset_mask(mask))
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
            sim.needs_reset_flags,
            sim.responsive,
            demos.responsive,
            self.scene,
            observe,
        )
        sim.write_episode_info(slots)
        sim.mark_unresponsive_stale()
        return slots

    def observe(self, slots: np.ndarray | None = None) -> None:
        """Observe ``slots`` (None: every slot) into the task's buffer."""
        sim = self.sim
        slots = self._all_slots if slots is None else slots
        _fused.fused_observe(slots, sim.responsive, sim.episode, sim.step_index, self.scene)

    def end_step(self) -> None:
        """Nothing: the compiled step wrote the collision flags."""

    def scale_actions(self, action: np.ndarray, scale: np.ndarray) -> np.ndarray | None:
        """``clip(action, -1, 1) * scale`` [B, 2] compiled, or None for a NaN or inf in it."""
        out = np.empty((action.shape[0], 2))
        return out if _fused.scale_actions(action, scale, out) else None
