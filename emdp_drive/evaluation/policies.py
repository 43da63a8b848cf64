"""Policies for evaluation: what :func:`~emdp_drive.evaluation.runner.evaluate` accepts
(:func:`as_actor`), the planner interface (:class:`PlannerInput`, :func:`planner`) and the
reference policies."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..core import counter_uniform
from ..ego_kernel import BicycleParams, KinematicBicycle
from ..envs.task import DrivingTask
from ..errors import ConfigError


@dataclass(frozen=True, slots=True)
class PlannerInput:
    """What a planner sees at one step, batched over B slots (the past only, never the future).

    Attributes:
        ego: ``[B, 4]`` simulated ego (x [m], y [m], heading [rad], speed [m/s]).
        ego_length: ``[B]`` [m]. ego_width: ``[B]`` [m].
        others: name -> ``[B, N]`` replayed vehicles now (x, y, heading, speed, length, width,
            valid).
        expert_history: ``[B, T, 4]`` the logged expert ego from the scenario start up to and
            including the current step; later entries are zero.
        history_valid: ``[B, T]`` bool, which entries of ``expert_history`` are filled.
        step: ``[B]`` steps since the scenario start.
        time: ``[B]`` seconds since the scenario start.
        dt: step [s].
        params: the ego kernel's parameters (to turn physical commands into normalised ones
            with :meth:`normalise`).
    """

    ego: np.ndarray
    ego_length: np.ndarray
    ego_width: np.ndarray
    others: Mapping[str, np.ndarray]
    expert_history: np.ndarray
    history_valid: np.ndarray
    step: np.ndarray
    time: np.ndarray
    dt: float
    params: BicycleParams

    def normalise(self, physical: np.ndarray) -> np.ndarray:
        """Physical (acceleration [m/s^2], steering [rad]) ``[B, 2]`` -> normalised [-1, 1]."""
        return KinematicBicycle(self.params).normalise_action(physical)


@dataclass(frozen=True, slots=True)
class EvalContext:
    """What an :class:`Actor` may read at a step.

    Attributes:
        task: the batched driving task (its ``sim`` holds the stitched state).
        scenario_index: ``[B]`` index of each slot's scenario in the evaluated list.
        step: ``[B]`` steps since each scenario's start.
    """

    task: DrivingTask
    scenario_index: np.ndarray
    step: np.ndarray

    def planner_input(self) -> PlannerInput:
        """The :class:`PlannerInput` of the current state (expert future masked out)."""
        sim = self.task.sim
        history = sim.demos.responsive[sim.episode]  # [B, T, 4]
        filled = np.arange(history.shape[1])[None, :] <= self.step[:, None]
        dt = self.task.kernel.params.dt
        return PlannerInput(
            ego=sim.responsive.copy(),
            ego_length=np.asarray(sim.episode_info["ego_length"], np.float64).copy(),
            ego_width=np.asarray(sim.episode_info["ego_width"], np.float64).copy(),
            others={k: v.copy() for k, v in sim.unresponsive.items()},
            expert_history=np.where(filled[..., None], history, 0.0),
            history_valid=filled,
            step=self.step.copy(),
            time=self.step * dt,
            dt=dt,
            params=self.task.kernel.params,
        )


@runtime_checkable
class Actor(Protocol):
    """A policy as :func:`evaluate` runs it: ``actor(context) -> action`` for every slot.

    The action is what :meth:`DrivingTask.physical_action` accepts: ``[B, 2]`` normalised
    (acceleration, steering) or ``[B]`` discrete indices. ``max_batch`` caps B (1 for policies
    that take one observation at a time).
    """

    name: str
    max_batch: int | None

    def __call__(self, context: EvalContext) -> np.ndarray: ...


@dataclass(frozen=True)
class ExpertReplay:
    """Track the logged expert from the simulated state (``DrivingTask.expert_action``)."""

    name: str = "expert"
    max_batch: int | None = None

    def __call__(self, context: EvalContext) -> np.ndarray:
        task = context.task
        if task.action_kind != "continuous":
            raise ConfigError(
                "ExpertReplay: needs action='continuous' (it outputs continuous actions)"
            )
        return np.array(task.expert_action(), np.float32)


@dataclass(frozen=True)
class ConstantVelocity:
    """Hold speed and heading: action 0 (the idle meta-action for discrete tasks)."""

    name: str = "constant-velocity"
    max_batch: int | None = None

    def __call__(self, context: EvalContext) -> np.ndarray:
        task = context.task
        if task.action_kind == "continuous":
            return np.zeros((task.num_slots, 2), np.float32)
        idle = np.flatnonzero(np.all(task.meta_actions == 0, axis=1))
        if idle.size == 0:
            raise ConfigError("ConstantVelocity: the meta-action set has no idle (0, 0) action")
        return np.full(task.num_slots, int(idle[0]), np.int64)


class IDM:
    """IDM car following with pure-pursuit lane keeping
    (:class:`~emdp_drive.baselines.reference.IDMPolicy` with its defaults), built for each
    task it runs on from the task's observation layout."""

    name: str = "idm"
    max_batch: int | None = None

    def __init__(self) -> None:
        self._bound: tuple[Any, Any] | None = None

    def __call__(self, context: EvalContext) -> np.ndarray:
        from ..baselines.reference import IDMPolicy

        task = context.task
        if task.action_kind != "continuous":
            raise ConfigError("IDM: needs action='continuous' (it outputs continuous actions)")
        if self._bound is None or self._bound[0] is not task:
            self._bound = (task, IDMPolicy(task))
        action, _ = self._bound[1].predict(task.observe().copy())
        return np.asarray(action, np.float32)


@dataclass(frozen=True)
class RandomPolicy:
    """Uniform random actions, a reproducible stream per (seed, scenario, step).

    Draws come from :func:`emdp_drive.core.counter_uniform` keyed by ``SeedSequence([seed,
    scenario index])``, so a scenario's actions do not depend on the batch it ran in.
    """

    seed: int = 0
    name: str = "random"
    max_batch: int | None = None

    def _keys(self, scenario_index: np.ndarray) -> np.ndarray:
        return np.array(
            [
                np.random.SeedSequence([self.seed, int(i)]).generate_state(1, np.uint64)[0]
                for i in scenario_index
            ],
            np.uint64,
        )

    def __call__(self, context: EvalContext) -> np.ndarray:
        task = context.task
        keys = self._keys(context.scenario_index)
        counter = context.step.astype(np.uint64) * np.uint64(2)
        first = counter_uniform(keys, counter)
        if task.action_kind == "discrete":
            return np.minimum(
                (first * len(task.meta_actions)).astype(np.int64), len(task.meta_actions) - 1
            )
        second = counter_uniform(keys, counter + np.uint64(1))
        return (np.stack([first, second], axis=-1) * 2.0 - 1.0).astype(np.float32)


@dataclass(frozen=True)
class ObservationPolicy:
    """A function of observations: ``fn(obs [B, F]) -> action [B, A]`` (or ``[F] -> [A]``
    with ``batched=False``, which evaluates one scenario per batch)."""

    fn: Callable[[np.ndarray], Any]
    batched: bool = True
    name: str = "callable"

    @property
    def max_batch(self) -> int | None:
        return None if self.batched else 1

    def __call__(self, context: EvalContext) -> np.ndarray:
        obs = context.task.observe().copy()
        if self.batched:
            return np.asarray(self.fn(obs))
        return np.asarray(self.fn(obs[0]))[None]


@dataclass(frozen=True)
class _Sb3Policy:
    """An SB3 model: ``model.predict(obs [B, F], deterministic=True)[0]``."""

    model: Any
    deterministic: bool = True
    name: str = "sb3"
    max_batch: int | None = None

    def __call__(self, context: EvalContext) -> np.ndarray:
        action, _ = self.model.predict(
            context.task.observe().copy(), deterministic=self.deterministic
        )
        return np.asarray(action)


@dataclass(frozen=True)
class _PlannerPolicy:
    fn: Callable[[PlannerInput], Any]
    name: str = "planner"
    max_batch: int | None = None

    def __call__(self, context: EvalContext) -> np.ndarray:
        return np.asarray(self.fn(context.planner_input()))


def planner(fn: Callable[[PlannerInput], Any]) -> _PlannerPolicy:
    """Mark ``fn(PlannerInput) -> normalised action [B, 2]`` as a planner (usable as a decorator)."""
    if not callable(fn):
        raise ConfigError(f"planner: expected a function of PlannerInput, got {type(fn).__name__}")
    return _PlannerPolicy(fn, name=getattr(fn, "__name__", "planner"))


REFERENCE_POLICIES: dict[str, Callable[[], Actor]] = {
    "expert": ExpertReplay,
    "idm": IDM,
    "constant-velocity": ConstantVelocity,
    "random": RandomPolicy,
}
"""The built-in reference policies by their CLI names."""


def as_actor(policy: Any) -> Actor:
    """Adapt ``policy`` to an :class:`Actor`.

    Accepts an Actor (including the reference policies and :func:`planner` results), a
    reference policy name (``"expert"``, ``"idm"``, ``"constant-velocity"``, ``"random"``), an object with
    ``.predict`` (SB3 models) or a callable of batched observations.
    """
    if isinstance(policy, str):
        if policy not in REFERENCE_POLICIES:
            raise ConfigError(
                f"unknown policy {policy!r}; use one of {', '.join(REFERENCE_POLICIES)} or pass a "
                "callable / SB3 model"
            )
        return REFERENCE_POLICIES[policy]()
    if isinstance(
        policy,
        (
            ExpertReplay,
            IDM,
            ConstantVelocity,
            RandomPolicy,
            ObservationPolicy,
            _Sb3Policy,
            _PlannerPolicy,
        ),
    ):
        return policy
    if callable(getattr(policy, "predict", None)):
        name = getattr(policy, "name", None)
        return _Sb3Policy(policy, name=name if isinstance(name, str) else type(policy).__name__)
    if callable(policy):
        return ObservationPolicy(policy, name=getattr(policy, "__name__", type(policy).__name__))
    raise ConfigError(
        f"policy of type {type(policy).__name__} is neither callable nor has .predict; pass a "
        "function obs -> action, an SB3 model, planner(fn) or a reference policy name"
    )
