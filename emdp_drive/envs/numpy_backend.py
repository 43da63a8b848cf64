"""The NumPy backend of :class:`~emdp_drive.envs.task.DrivingTask`, and the contract both
backends keep.

:class:`DrivingTask` chooses its backend once, when it is built (``backend="auto"``, ``"numba"``
or ``"numpy"``), and from then on calls one object with the methods of :class:`StepBackend`:
:class:`NumpyBackend` (here: :class:`~emdp_drive.core.StitchedSim`'s vectorised step and
:func:`~emdp_drive.observation.observe`) or :class:`~.fused_backend.FusedBackend` (the numba
step). Both give the same numbers (``tests/test_env.py``, ``tests/test_fused_scan.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from ..core import StitchedSim
from ..observation import ObservationConfig, observe
from ..road import LaneSegments
from ..shaping import ego_collides

__all__ = ["NumpyBackend", "StepBackend"]

StepResult = tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]
"""(reward [B], terminated [B], truncated [B], every term by name [B])."""


class StepBackend(Protocol):
    """What :class:`~emdp_drive.envs.task.DrivingTask` calls of its backend.

    Attributes:
        name: ``"numpy"`` or ``"numba"`` (``DrivingTask.backend``).
        observes: whether ``step`` and ``reset`` write the built-in observation columns
            themselves (the compiled step does; the NumPy path observes on demand).
    """

    name: str
    observes: bool

    def step(self, physical: np.ndarray, active: np.ndarray | None) -> StepResult:
        """One log step of the physical action ``[B, 2]`` for the slots in ``active`` [B]
        (None: all)."""
        ...

    def end_step(self) -> None:
        """After the held steps of one action: bring the collision flags up to date."""
        ...

    def reset(self, mask: np.ndarray | None, observe: bool, **pin: Any) -> np.ndarray:
        """Reset the slots in ``mask`` (None: all; ``episode=``/``start=`` pin rho_0), observing
        them when ``observe`` and the backend ``observes``; returns the reset slots."""
        ...

    def observe(self) -> None:
        """Write every slot's built-in observation columns into the task's buffer."""
        ...

    def scale_actions(self, action: np.ndarray, scale: np.ndarray) -> np.ndarray | None:
        """``clip(action, -1, 1) * scale`` ``[B, 2]`` float64 by a fast path, or None when there
        is none (or the action holds NaN or inf: the task then names the problem)."""
        ...


class NumpyBackend:
    """The NumPy step of one :class:`~emdp_drive.envs.task.DrivingTask`, built from its
    simulator and settings (it knows nothing of the task): ``sim``'s step and reset,
    :func:`~emdp_drive.observation.observe` with the resolved ``observation`` layout and the
    lanes ``lane_inputs(episode)`` gives (None: no lane features) into ``obs`` [B, F] float32,
    and the collision flags into ``collided`` [B] bool (the task's buffers, in place);
    ``ego_size`` [E, 2] is every episode's ego (length, width) [m]."""

    name = "numpy"
    observes = False

    def __init__(
        self,
        sim: StitchedSim,
        *,
        observation: ObservationConfig,
        lane_inputs: Callable[[np.ndarray], tuple[LaneSegments, np.ndarray] | None],
        obs: np.ndarray,
        collided: np.ndarray,
        ego_size: np.ndarray,
    ) -> None:
        self.sim = sim
        self._observation = observation
        self._lane_inputs = lane_inputs
        self._obs = obs
        self._collided = collided
        self._ego_size = ego_size
        self._all = np.arange(sim.num_slots)

    def step(self, physical: np.ndarray, active: np.ndarray | None) -> StepResult:
        result = self.sim.step(physical, active=active)
        terms = {**result.reward_terms, **result.termination_terms}
        return result.reward, result.terminated, result.truncated, terms

    def end_step(self) -> None:
        self._collided[:] = self._collides(self._all)

    def reset(self, mask: np.ndarray | None, observe: bool, **pin: Any) -> np.ndarray:
        slots = self.sim.reset(mask, **pin)
        if slots.size:
            self._collided[slots] = self._collides(slots)
        return slots

    def observe(self) -> None:
        sim = self.sim
        size = self._ego_size[sim.episode]
        observe(
            sim.responsive,
            size[:, 0],
            size[:, 1],
            sim.unresponsive,
            self._observation,
            out=self._obs[:, : self._observation.size],
            lanes=self._lane_inputs(sim.episode),
        )

    def scale_actions(self, action: np.ndarray, scale: np.ndarray) -> np.ndarray | None:
        return None

    def _collides(self, slots: np.ndarray) -> np.ndarray:
        sim = self.sim
        others = {key: value[slots] for key, value in sim.unresponsive.items()}
        size = self._ego_size[sim.episode[slots]]
        return ego_collides(sim.responsive[slots], size[:, 0], size[:, 1], others)
