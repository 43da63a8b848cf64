"""Reference policies of the eMDP: expert replay (the upper bound), constant velocity, random.

They follow Stable-Baselines3's ``predict(observation, state=None, episode_start=None,
deterministic=True) -> (action, None)``, so one evaluation loop serves them, behaviour cloning
and SB3 models alike. A single observation gives a single action; a batch ``[B, ...]`` gives
``[B, ...]`` actions.

Expert replay does not read the observation: it asks the environment it is bound to for the
action that reproduces the demonstration (driving: :meth:`DrivingTask.expert_action`, the
closed-loop inverse of the bicycle; games: the demonstrator's recorded action mapped to the
agent's set by ``GamePort.demo_to_agent``). Its eMDP return is ~0, the best any policy can get.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from ..errors import ConfigError

__all__ = [
    "ConstantVelocityPolicy",
    "ExpertReplayPolicy",
    "RandomPolicy",
    "idle_action",
    "reference_policies",
]


def _batch_size(observation: Any, single_shape: tuple[int, ...]) -> int | None:
    """None for one observation, B for a batch ``[B, *single_shape]``."""
    shape = np.shape(observation)
    if shape == tuple(single_shape):
        return None
    if len(shape) == len(single_shape) + 1 and shape[1:] == tuple(single_shape):
        return int(shape[0])
    raise ConfigError(
        f"predict: observation has shape {shape}, expected {tuple(single_shape)} or "
        f"[B, {', '.join(map(str, single_shape))}]"
    )


def _unwrap(env: Any) -> Any:
    return env.unwrapped if isinstance(env, gym.Env) else env


def _spaces(base: Any) -> tuple[gym.Space, tuple[int, ...]]:
    """(action space, observation shape) of one env or of a vector env's single env."""
    action_space = getattr(base, "action_space", None) or base.single_action_space
    observation_space = getattr(base, "observation_space", None) or base.single_observation_space
    return action_space, tuple(observation_space.shape)


def idle_action(env: Any) -> np.ndarray | int:
    """The action that keeps the current motion: ``(0, 0)`` (no acceleration, straight wheels)
    for continuous driving, the meta-action closest to it for discrete driving, and the agent
    action equal to the demonstrator's action 0 (NOOP) for the games."""
    base = _unwrap(env)
    if hasattr(base, "game"):  # a GameEnv
        return int(base.game.demo_to_agent(np.zeros(1, np.int64))[0])
    task = getattr(base, "task", base)
    if getattr(task, "action_kind", None) == "discrete":
        return int(np.argmin(np.linalg.norm(task.meta_actions, axis=1)))
    space = getattr(base, "action_space", None) or getattr(task, "single_action_space", None)
    if isinstance(space, gym.spaces.Box):
        return np.zeros(space.shape, np.float32)
    raise ConfigError(
        f"idle_action: cannot tell the idle action of {type(base).__name__}; pass an EgoReplayEnv, "
        "a DrivingTask or a GameEnv"
    )


class ConstantVelocityPolicy:
    """Always the idle action of :func:`idle_action`: keep speed and heading (driving), hold
    still (games)."""

    def __init__(self, env: Any) -> None:
        base = _unwrap(env)
        self.action_space, self.observation_shape = _spaces(base)
        self._idle = idle_action(base)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        batch = _batch_size(observation, self.observation_shape)
        idle = np.asarray(self._idle)
        if batch is None:
            return idle.copy(), None
        return np.repeat(idle[None], batch, axis=0), None


class RandomPolicy:
    """Uniform random actions from the action space, drawn from ``np.random.default_rng(seed)``."""

    def __init__(self, env: Any, seed: int = 0) -> None:
        base = _unwrap(env)
        self.action_space, self.observation_shape = _spaces(base)
        self.rng = np.random.default_rng(seed)

    def _draw(self, batch: int) -> np.ndarray:
        space = self.action_space
        if isinstance(space, gym.spaces.Discrete):
            return self.rng.integers(0, int(space.n), batch).astype(np.int64) + int(space.start)
        if isinstance(space, gym.spaces.Box):
            low = np.broadcast_to(space.low, space.shape)
            high = np.broadcast_to(space.high, space.shape)
            return self.rng.uniform(low, high, (batch, *space.shape)).astype(space.dtype)
        raise ConfigError(f"RandomPolicy: unsupported action space {space}")

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        batch = _batch_size(observation, self.observation_shape)
        actions = self._draw(1 if batch is None else batch)
        return (actions[0] if batch is None else actions), None


class ExpertReplayPolicy:
    """The action that reproduces the demonstration from the env's current state.

    Bound to one env (an :class:`~emdp_drive.env.EgoReplayEnv`, a
    :class:`~emdp_drive.games.env.GameEnv`, or a batched
    :class:`~emdp_drive.env.DrivingTask`); the observation only sets the batch shape.
    """

    def __init__(self, env: Any) -> None:
        self.env = _unwrap(env)
        if hasattr(self.env, "game") and hasattr(self.env, "recording"):
            self.kind = "game"
        elif hasattr(self.env, "task") or hasattr(self.env, "expert_action"):
            self.kind = "driving"
        else:
            raise ConfigError(
                f"ExpertReplayPolicy: cannot replay the expert in {type(self.env).__name__}; pass "
                "an EgoReplayEnv, a DrivingTask or a GameEnv"
            )
        space = getattr(self.env, "observation_space", None) or getattr(
            self.env, "single_observation_space", None
        )
        self.observation_shape = tuple(space.shape)

    def expert_actions(self) -> np.ndarray:
        """``[B, ...]`` expert actions of every slot of the bound env."""
        if self.kind == "game":
            sim = self.env.sim
            demos = self.env.recording.demo_actions
            last = demos.shape[1] - 1
            step = np.minimum(sim.step_index, last)
            demo = demos[sim.episode, step]
            demo = np.where(demo < 0, 0, demo)  # past the end: NOOP (never stepped)
            return np.asarray(self.env.game.demo_to_agent(demo), np.int64)
        task = getattr(self.env, "task", self.env)
        action = task.expert_action()
        if task.action_kind == "discrete":
            # the meta-action nearest the continuous expert action
            gaps = np.linalg.norm(action[:, None, :] - task.meta_actions[None], axis=-1)
            return np.argmin(gaps, axis=1).astype(np.int64)
        return np.asarray(action, np.float32)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        actions = self.expert_actions()
        batch = _batch_size(observation, self.observation_shape)
        return (actions[0] if batch is None else actions), None


def reference_policies(env: Any, seed: int = 0) -> dict[str, Any]:
    """``{"expert-replay", "constant-velocity", "random"}`` policies bound to ``env``."""
    return {
        "expert-replay": ExpertReplayPolicy(env),
        "constant-velocity": ConstantVelocityPolicy(env),
        "random": RandomPolicy(env, seed=seed),
    }
