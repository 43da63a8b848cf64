"""Driving decisions at a lower rate than the log: the agent acts every ``repeat`` steps, on top
of a reference that still acts at every step, and sees its own recent motion.

:class:`DecisionVecEnv` is an SB3 vector env over one batched
:class:`~emdp_drive.envs.task.DrivingTask`: per agent action it simulates ``repeat`` log steps, each
with ``clip(reference(obs_t) + scale * action, -1, 1)`` (the reference, e.g. IDM, re-reads every
step's observation; the agent's residual is held), and returns the summed reward. A slot whose
episode ends inside the ``repeat`` steps stops there (the others go on) and is reset after
them. With ``history`` the observations end in the
:class:`~emdp_drive.baselines.history.HistoryTracker` features (updated at every log step).

:class:`DecisionPolicy` is its evaluation counterpart: bound to the task it is evaluated on
(``for_task``), it calls the reference at every step and the learner every ``repeat``-th step
from the episodes' start, so ``run_episodes_batched`` reports the trajectories the agent was
trained on, scored at every log step. This is a prototype outside the core: the task's own
``steps_per_action`` holds the *whole* action, reference included.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from .._sb3_base import BatchedVecEnv
from ..errors import ConfigError
from ._policy import Predictor
from .history import HistoryTracker
from .residual import _check_scale

__all__ = [
    "AntitheticPolicy",
    "DecisionPolicy",
    "DecisionVecEnv",
    "ShardedDecisionVecEnv",
    "TwinAdvantages",
]


def _columns(task: Any, features: tuple[str, ...] | None) -> np.ndarray:
    """Observation columns of ``features`` (None: the built-in ones): built-in feature names, or the name
    of a task feature (``DrivingTask(features=...)``) for all of its columns."""
    config = task.observation_config
    names = config.feature_names()
    if features is None:
        return np.arange(len(names))
    extra: dict[str, list[int]] = {}
    start = len(names)
    for feature in getattr(task, "features", ()):
        extra[feature.name] = list(range(start, start + int(feature.size)))
        start += int(feature.size)
    unknown = [f for f in features if f not in names and f not in extra]
    if unknown:
        raise ConfigError(
            f"decisions: 'features' {unknown} are not in the observation; it has {names} and "
            f"the task features {list(extra)} (add e.g. DrivingTask(features=(Follower(),)))"
        )
    columns = [c for f in features for c in (extra[f] if f in extra else [names.index(f)])]
    return np.array(columns, np.int64)


def _check_horizon(horizon: float | None) -> float | None:
    if horizon is None:
        return None
    if isinstance(horizon, bool) or not (np.isfinite(horizon) and horizon > 0):
        raise ConfigError(f"decisions: 'horizon' must be seconds > 0 or None, got {horizon!r}")
    return float(horizon)


def _gated(residual: np.ndarray, task: Any, horizon: float | None) -> np.ndarray:
    """The residual where the episode began less than ``horizon`` seconds ago, else 0."""
    if horizon is None:
        return residual
    sim = task.sim
    recent = (sim.step_index - sim.start) * task.kernel.dt < horizon - 1e-9
    return np.where(recent[:, None], residual, 0.0).astype(np.float32)


_SETTINGS = ("repeat", "history", "scale", "features", "history_mode", "horizon")
"""The keywords :class:`DecisionVecEnv` and :class:`DecisionPolicy` share: how the agent acts."""


def _settings(source: Any) -> dict[str, Any]:
    """``{keyword: value}`` of :data:`_SETTINGS` read from ``source`` (a
    :class:`~emdp_drive.baselines.recipe.DrivingRecipe` or a :class:`DecisionPolicy`), for the
    env that trains the agent and the policy that evaluates it."""
    return {name: getattr(source, name) for name in _SETTINGS}


def _check(repeat: int, scale: Any) -> np.ndarray:
    """Validate ``repeat``; the residual's scale per action component (a number: both)."""
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ConfigError(f"decisions: 'repeat' must be an integer >= 1, got {repeat!r}")
    return _check_scale(scale)


class DecisionVecEnv(BatchedVecEnv):
    """``num_envs`` driving eMDPs whose agent acts every ``repeat`` log steps (see the module).

    Args:
        logs: as for :class:`~emdp_drive.envs.task.DrivingTask`.
        num_envs: B.
        seed: the slots' reset streams.
        reference: ``task -> policy`` (e.g. ``IDMPolicy``) acting at every step under the
            agent's residual, or None (the agent's action alone, held).
        repeat: log steps per agent action.
        history: lags [s] of the history features, or None for none.
        scale: the residual's scale (normalised action units; one per component, e.g.
            ``(1, 0)`` leaves steering to the reference).
        **task_kwargs: :class:`~emdp_drive.envs.task.DrivingTask` keywords (``steps_per_action``
            must stay 1).
    """

    def __init__(
        self,
        logs: Any,
        num_envs: int,
        *,
        seed: int | None = None,
        reference: Callable[[Any], Any] | None = None,
        repeat: int = 1,
        history: tuple[float, ...] | None = None,
        scale: float | tuple[float, float] = 1.0,
        twins: bool = False,
        features: tuple[str, ...] | None = None,
        history_mode: str = "own",
        horizon: float | None = None,
        task_features: Any = None,
        **task_kwargs: Any,
    ) -> None:
        from ..envs.task import DrivingTask

        scales = _check(repeat, scale)
        if twins and (int(num_envs) < 2 or int(num_envs) % 2):
            raise ConfigError(f"DecisionVecEnv: 'twins' needs an even num_envs, got {num_envs}")
        self.twins = bool(twins)
        if int(task_kwargs.get("steps_per_action", 1)) != 1:
            raise ConfigError("DecisionVecEnv: use 'repeat', not 'steps_per_action'")
        if task_kwargs.get("action", "continuous") != "continuous":
            raise ConfigError("DecisionVecEnv: needs continuous actions")
        if task_features is not None:  # ``features`` here names the actor's columns
            task_kwargs["features"] = task_features
        self._task_kwargs = task_kwargs
        self._render = None
        self.render_mode = None
        self.repeat, self.scale = int(repeat), scales
        self.horizon = _check_horizon(horizon)
        self._reference_factory, self._features = reference, features
        self._history = None if history is None else tuple(history)
        self._history_mode = history_mode
        self._bind(DrivingTask(logs, num_slots=num_envs, seed=seed, **task_kwargs))
        size = len(self.columns) + (0 if self.tracker is None else self.tracker.size)
        space = gym.spaces.Box(-np.inf, np.inf, (size,), np.float32)
        super().__init__(self.task.num_slots, space, self.task.single_action_space)
        self._actions: np.ndarray | None = None

    def _bind(self, task: Any) -> None:
        """Make ``task`` the env's task, with the parts bound to it: the reference, the history
        tracker and the observation columns (a later task must keep the observation layout)."""
        columns = _columns(task, self._features)
        if hasattr(self, "columns") and (
            not np.array_equal(columns, self.columns)
            or task.observation_config != self.task.observation_config
        ):
            raise ConfigError(
                f"{type(self).__name__}: the new task's observation layout differs from the "
                "first one's; give an explicit observation (ObservationConfig(lane_features=...))"
            )
        self.task, self.columns = task, columns
        factory = self._reference_factory
        self.reference = None if factory is None else factory(task)
        self.tracker = (
            None
            if self._history is None
            else HistoryTracker(task, self._history, self._history_mode)
        )

    def _observation(self) -> np.ndarray:
        obs = self.task.observe()[:, self.columns]
        if self.tracker is None:
            return obs
        self.tracker.update()
        return np.concatenate([obs, self.tracker.features()], axis=1)

    def _reset(self, mask: np.ndarray | None) -> None:
        """Reset the slots in ``mask`` (None: all); with ``twins`` slot ``i + B/2`` restarts
        where slot ``i`` restarts (the pair's envs always share their episode and step)."""
        task = self.task
        if not self.twins:
            task.reset(mask)
            return
        half = self.num_envs // 2
        lead = np.ones(half, bool) if mask is None else mask[:half] | mask[half:]
        if not lead.any():
            return
        task.reset(np.concatenate([lead, np.zeros(half, bool)]))
        rows = np.flatnonzero(lead)
        task.reset(
            np.concatenate([np.zeros(half, bool), lead]),
            episode=task.sim.episode[rows].copy(),
            start=task.sim.start[rows].copy(),
        )

    def reset(self) -> np.ndarray:
        super().reset()
        if self.twins:
            self._reset(None)
        if self.tracker is not None:
            self.tracker.refill(np.arange(self.num_envs))
        return self._observation()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, np.float32)

    def _physical(self, residual: np.ndarray) -> np.ndarray:
        residual = _gated(residual, self.task, self.horizon)
        if self.reference is None:
            return self.task.physical_action(np.clip(residual, -1.0, 1.0))
        base, _ = self.reference.predict(self.task.observe(), deterministic=True)
        total = np.asarray(base, np.float32) + self.scale * residual
        return self.task.physical_action(np.clip(total, -1.0, 1.0))

    def step_wait(self) -> Any:
        if self._actions is None:
            raise ConfigError("DecisionVecEnv.step_wait: call step_async (or step) first")
        task, batch = self.task, self.num_envs
        residual = np.asarray(self._actions, np.float32).reshape(batch, -1)
        self._actions = None
        reward = np.zeros(batch)
        terminated = np.zeros(batch, bool)
        truncated = np.zeros(batch, bool)
        collided = np.zeros(batch, bool)
        for k in range(self.repeat):
            active = ~(terminated | truncated)
            physical = self._physical(residual)
            step_reward, step_term, step_trunc, _ = task.step(
                physical, active=None if k == 0 else active
            )
            reward += np.where(active, step_reward, 0.0)
            collided |= active & task.collided()
            terminated |= active & step_term
            truncated |= active & step_trunc & ~step_term
            if self.tracker is not None:
                self.tracker.update()
            if (terminated | truncated).all():
                break
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(batch)]
        if dones.any():
            finished = np.flatnonzero(dones)
            final = self._observation()[finished]
            for row, slot in enumerate(finished):
                infos[slot]["terminal_observation"] = final[row]
                infos[slot]["TimeLimit.truncated"] = bool(truncated[slot])
                infos[slot]["collision"] = bool(collided[slot])
            self._reset(dones)
            if self.tracker is not None:
                self.tracker.refill(finished)
        return self._observation(), reward.astype(np.float32), dones, infos

    def get_images(self) -> list[None]:
        return [None for _ in range(self.num_envs)]


class ShardedDecisionVecEnv(DecisionVecEnv):
    """A :class:`DecisionVecEnv` over a :class:`~emdp_drive.dataset.LogDataset` larger than
    memory, one shard of logs at a time, as :class:`~emdp_drive.envs.sharded.ShardedVecEnv`
    does (the same :class:`~emdp_drive.envs.sharded.ShardSource`): ``shard_logs`` logs are
    resident, the next shard's task is built in a background thread (``prefetch``), and every
    ``rotate_every`` env-steps (agent decisions summed over the envs) every env ends its
    episode as time-limit truncated (``terminal_observation`` in its info) and the env swaps to
    the next shard. At a swap the reference, the history tracker and the observation columns are
    bound to the new task and, with ``twins``, env ``i + B/2`` again replays env ``i``'s
    episode. ``observation.lane_features=None`` resolves over the whole dataset and the kernel
    (None: the bicycle sized by shard 0's median ego) is kept for every shard, so the
    observation layout and the dynamics never change. ``seed`` (None: 0) seeds the shuffle and
    every shard's reset streams. Other keywords: as for :class:`DecisionVecEnv`.

    ``shards`` is the :class:`~emdp_drive.envs.sharded.ShardSource` (``shard``,
    ``shard_indices``, ``epoch``)."""

    def __init__(
        self,
        dataset: Any,
        num_envs: int,
        *,
        shard_logs: int = 64,
        rotate_every: int = 100_000,
        prefetch: bool = True,
        seed: int | None = None,
        **kwargs: Any,
    ) -> None:
        from ..envs.sharded import ShardSource, dataset_observation
        from ..envs.task import DrivingTask

        self.shards = ShardSource(
            dataset,
            shard_logs,
            rotate_every,
            seed=seed,
            prefetch=prefetch,
            who="ShardedDecisionVecEnv",
        )
        kwargs["observation"] = dataset_observation(kwargs.get("observation"), self.shards.dataset)
        super().__init__(self.shards.first_logs(), num_envs, seed=self.shards.seed_of(0), **kwargs)
        task_kwargs = {**self._task_kwargs, "kernel": self.task.kernel}
        self.shards.check_prefetch_memory(self.task, "ShardedDecisionVecEnv")
        self.shards.start(
            lambda logs, seed: DrivingTask(logs, num_slots=self.num_envs, seed=seed, **task_kwargs)
        )

    def step_wait(self) -> Any:
        from ..envs.sharded import end_at_swap

        observation, reward, dones, infos = super().step_wait()
        if self.shards.due(self.num_envs):
            dones = end_at_swap(observation, dones, infos)
            self._bind(self.shards.advance())
            self._reset(None)
            if self.tracker is not None:
                self.tracker.refill(np.arange(self.num_envs))
            observation = self._observation()
        return observation, reward, dones, infos

    def close(self) -> None:
        self.shards.close()


def _callback_base() -> type:
    from stable_baselines3.common.callbacks import BaseCallback

    return BaseCallback


class TwinAdvantages(_callback_base()):  # type: ignore[misc]
    """Common random numbers for PPO on a ``DecisionVecEnv(twins=True)``: after each rollout,
    every step's advantage becomes its λ-return minus its twin's (the env ``B/2`` away, same
    episode, same step, independent exploration noise). The twin's return does not depend on
    this env's action, so it is a valid baseline, and it cancels what no critic can predict
    from the observation: what the logged expert will do next. Value targets are unchanged.
    """

    def __init__(self, mode: str = "return") -> None:
        super().__init__()
        if mode not in ("return", "advantage"):
            raise ConfigError(
                f"TwinAdvantages: 'mode' must be 'return' or 'advantage', got {mode!r}"
            )
        self.mode = mode

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        buffer = self.model.rollout_buffer
        source = buffer.returns if self.mode == "return" else buffer.advantages  # [n_steps, B]
        half = source.shape[1] // 2
        twin = np.concatenate([np.arange(half, 2 * half), np.arange(half)])
        buffer.advantages = (source - source[:, twin]).astype(buffer.advantages.dtype)


class DecisionPolicy(Predictor):
    """The agent of a :class:`DecisionVecEnv` for evaluation: ``clip(reference(obs) + scale *
    learner([obs, history]), -1, 1)`` with the learner's output held for ``repeat`` steps.

    Unbound (``task=None``) it is a recipe; :meth:`for_task` binds a fresh copy (its counter
    and history start with the episodes). ``reference``: ``task -> policy`` or None."""

    def __init__(
        self,
        learner: Any,
        *,
        reference: Callable[[Any], Any] | None = None,
        repeat: int = 1,
        history: tuple[float, ...] | None = None,
        scale: float | tuple[float, float] = 1.0,
        features: tuple[str, ...] | None = None,
        history_mode: str = "own",
        horizon: float | None = None,
        task: Any = None,
    ) -> None:
        scales = _check(repeat, scale)
        self.features = features
        self.columns = None if task is None else _columns(task, features)
        self.learner, self.reference_factory = learner, reference
        self.repeat, self.history, self.scale = int(repeat), history, scales
        self.task = task
        self.reference = None if task is None or reference is None else reference(task)
        self.history_mode = history_mode
        self.horizon = _check_horizon(horizon)
        self.tracker = (
            None if task is None or history is None else HistoryTracker(task, history, history_mode)
        )
        self._held: np.ndarray | None = None
        self._calls = 0

    def for_task(self, task: Any) -> DecisionPolicy:
        """A fresh copy bound to ``task`` (a :class:`~emdp_drive.envs.task.DrivingTask`)."""
        return DecisionPolicy(
            self.learner, reference=self.reference_factory, task=task, **_settings(self)
        )

    def _act(self, observation: Any, deterministic: bool) -> np.ndarray:
        if self.task is None:
            raise ConfigError(
                "DecisionPolicy: bind it to a task first (for_task(task)); run_episodes and "
                "run_episodes_batched do that"
            )
        obs = np.asarray(observation, np.float32)
        single = obs.ndim == 1 and self.task.num_slots == 1
        if single:
            obs = obs[None]
        if obs.ndim != 2 or obs.shape[0] != self.task.num_slots:
            raise ConfigError(
                f"DecisionPolicy: needs the bound task's [B, F] observations "
                f"(B = {self.task.num_slots}), got shape {np.shape(observation)}"
            )
        if self.tracker is not None:
            self.tracker.update()
        sim = self.task.sim
        if np.all(sim.step_index == sim.start):  # every slot at its episode's start
            self._calls = 0
        if self._held is None or self._calls % self.repeat == 0:
            seen = obs[:, self.columns]
            full = seen if self.tracker is None else np.hstack([seen, self.tracker.features()])
            action, _ = self.learner.predict(full, deterministic=deterministic)
            self._held = np.asarray(action, np.float32).reshape(obs.shape[0], -1)
        self._calls += 1
        held = _gated(self._held, self.task, self.horizon)
        if self.reference is None:
            out = np.clip(held, -1.0, 1.0).astype(np.float32)
        else:
            base, _ = self.reference.predict(obs, deterministic=True)
            total = np.asarray(base, np.float32) + self.scale * held
            out = np.clip(total, -1.0, 1.0).astype(np.float32)
        return out[0] if single else out


def _policy_base() -> type:
    from stable_baselines3.common.policies import ActorCriticPolicy

    return ActorCriticPolicy


class AntitheticPolicy(_policy_base()):  # type: ignore[misc]
    """SB3's ``MlpPolicy`` whose exploration noise is antithetic across twins: env ``i + B/2``
    draws ``-eps`` where env ``i`` draws ``eps`` (Gaussian actions only, even batches; other
    batches sample as usual). With :class:`TwinAdvantages` the pair's return difference is
    then, to first order, a finite difference of the return along the noise, whatever the
    noise's size, so exploration can be small without the likelihood-ratio gradient's
    variance growing as 1/sigma."""

    def forward(self, obs: Any, deterministic: bool = False) -> tuple[Any, Any, Any]:
        import torch

        features = self.extract_features(obs)
        latent_pi, latent_vf = self.mlp_extractor(features)
        values = self.value_net(latent_vf)
        distribution = self._get_action_dist_from_latent(latent_pi)
        batch = latent_pi.shape[0]
        if deterministic or batch % 2 or not hasattr(distribution.distribution, "stddev"):
            actions = distribution.get_actions(deterministic=deterministic)
        else:
            gaussian = distribution.distribution
            eps = torch.randn_like(gaussian.mean[: batch // 2])
            actions = gaussian.mean + gaussian.stddev * torch.cat([eps, -eps])
        log_prob = distribution.log_prob(actions)
        return actions.reshape((-1, *self.action_space.shape)), values, log_prob
