"""Reference policies of the eMDP: expert replay (the upper bound), IDM car following with lane
keeping (the bar a learner should clear), constant velocity, random.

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

from ..errors import ConfigError, check_positive
from ..observation import ObservationConfig
from ._policy import Predictor

__all__ = [
    "ConstantVelocityPolicy",
    "ExpertReplayPolicy",
    "IDMPolicy",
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


class ConstantVelocityPolicy(Predictor):
    """Always the idle action of :func:`idle_action`: keep speed and heading (driving), hold
    still (games)."""

    def __init__(self, env: Any) -> None:
        base = _unwrap(env)
        self.action_space, self.observation_shape = _spaces(base)
        self._idle = idle_action(base)

    def _act(self, observation: Any, deterministic: bool) -> np.ndarray:
        batch = _batch_size(observation, self.observation_shape)
        idle = np.asarray(self._idle)
        if batch is None:
            return idle.copy()
        return np.repeat(idle[None], batch, axis=0)


class RandomPolicy(Predictor):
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

    def _act(self, observation: Any, deterministic: bool) -> np.ndarray:
        batch = _batch_size(observation, self.observation_shape)
        actions = self._draw(1 if batch is None else batch)
        return actions[0] if batch is None else actions


class ExpertReplayPolicy(Predictor):
    """The action that reproduces the demonstration from the env's current state.

    Bound to one env (an :class:`~emdp_drive.envs.gym_env.EgoReplayEnv`, a
    :class:`~emdp_drive.games.env.GameEnv`, or a batched
    :class:`~emdp_drive.envs.task.DrivingTask`); the observation only sets the batch shape.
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

    def _act(self, observation: Any, deterministic: bool) -> np.ndarray:
        actions = self.expert_actions()
        batch = _batch_size(observation, self.observation_shape)
        return actions[0] if batch is None else actions


class IDMPolicy(Predictor):
    """The Intelligent Driver Model for acceleration and a lane-keeping steering law, computed
    from the observation alone (its ``leaders`` and ``lane`` groups; batched, no env state).

    Acceleration (Treiber et al. 2000), with ``v`` the ego speed, ``s`` the bumper gap to the
    leader in the ego's lane band and ``dv`` the closing speed::

        a_IDM = a_max * (1 - (v / v0)^4 - (s* / s)^2),   s* = s0 + v T + v dv / (2 sqrt(a_max b))

    (no leader: the last term is 0). A driver's desired speed ``v0`` is not observable, so by
    default (``desired_speed="hold"``) the ego keeps its speed unless IDM asks it to brake:
    ``a = min(0, a_max (1 - (s*/s)^2))``, constant velocity with IDM's braking. On the shipped
    SUMO highways this is the best of the variants we measured (``docs/training.md``).
    ``desired_speed="limit"`` is textbook IDM with ``v0`` = the lane's speed limit times
    ``speed_factor`` (the current speed where the limit is unknown); a number is ``v0`` [m/s].

    Steering turns the ego towards a point ``lookahead`` seconds ahead on its lane's centre line
    (pure pursuit on the ``lane_offset`` and ``lane_heading`` features); without the lane group
    it keeps the wheels straight. Actions are normalised by the kernel's action scale.

    Args:
        env: an :class:`~emdp_drive.envs.gym_env.EgoReplayEnv`, a vector env over driving tasks or a
            :class:`~emdp_drive.envs.task.DrivingTask` (read once for the layout and the scales).
        desired_speed: ``"hold"``, ``"limit"`` or v0 [m/s].
        time_headway: T [s]. min_gap: s0 [m]. max_accel: a_max [m/s^2]. comfort_brake: b [m/s^2].
        speed_factor: multiplier on the speed limit for v0 (``"limit"``).
        lookahead: pure-pursuit preview [s] (at least 10 m).
    """

    def __init__(
        self,
        env: Any,
        *,
        desired_speed: str | float = "hold",
        time_headway: float = 1.0,
        min_gap: float = 2.0,
        max_accel: float = 1.5,
        comfort_brake: float = 3.0,
        speed_factor: float = 1.0,
        lookahead: float = 2.0,
        follow_gap: float = 20.0,
    ) -> None:
        base = _unwrap(env)
        if not hasattr(base, "task") and hasattr(base, "unwrapped"):  # an SB3 VecEnvWrapper
            base = base.unwrapped
        task = getattr(base, "task", base)
        config = getattr(task, "observation_config", None)
        kernel = getattr(task, "kernel", None)
        if not isinstance(config, ObservationConfig) or kernel is None:
            raise ConfigError(
                f"IDMPolicy: {type(base).__name__} is not a driving env; pass an EgoReplayEnv, "
                "a driving vector env or a DrivingTask"
            )
        if not config.leader_features:
            raise ConfigError(
                "IDMPolicy: needs the observation's leader group; build the env with "
                "ObservationConfig(leader_features=True)"
            )
        if isinstance(desired_speed, str):
            if desired_speed not in ("hold", "leader", "limit"):
                raise ConfigError(
                    f"IDMPolicy: 'desired_speed' must be 'hold', 'leader', 'limit' or a speed in "
                    "m/s, got "
                    f"{desired_speed!r}"
                )
        elif isinstance(desired_speed, bool) or not (
            isinstance(desired_speed, int | float)
            and np.isfinite(desired_speed)
            and desired_speed > 0
        ):
            raise ConfigError(f"IDMPolicy: 'desired_speed' must be > 0 m/s, got {desired_speed!r}")
        check_positive(
            "IDMPolicy",
            time_headway=time_headway,
            min_gap=min_gap,
            max_accel=max_accel,
            comfort_brake=comfort_brake,
            speed_factor=speed_factor,
            lookahead=lookahead,
            follow_gap=follow_gap,
        )
        # the built-in groups, then any task features (``DrivingTask(features=...)``)
        self.observation_shape = (int(getattr(task, "observation_size", config.size)),)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.desired_speed = desired_speed
        self.time_headway, self.min_gap = float(time_headway), float(min_gap)
        self.max_accel, self.comfort_brake = float(max_accel), float(comfort_brake)
        self.speed_factor, self.lookahead = float(speed_factor), float(lookahead)
        self.follow_gap = float(follow_gap)
        self._config = config
        self._column = {name: config.column(name) for name in config.feature_names()}
        self._lanes = bool(config.lane_features)
        self._scale = np.array(kernel.params.action_scale)
        self._wheelbase = float(kernel.params.lf + kernel.params.lr)

    def physical(self, observation: np.ndarray) -> np.ndarray:
        """``[B, 2]`` (acceleration [m/s^2], steering [rad]) for observations ``[B, F]``."""
        obs = np.asarray(observation, np.float64)
        cfg, col = self._config, self._column
        speed = np.maximum(obs[:, col["speed"]] * cfg.speed_scale, 0.0)
        gap = np.maximum(obs[:, col["lead_gap"]] * cfg.position_scale, 0.1)
        closing = obs[:, col["lead_closing"]] * cfg.speed_scale
        present = obs[:, col["lead_present"]] > 0.5
        wanted = (
            self.min_gap
            + speed * self.time_headway
            + speed * closing / (2.0 * np.sqrt(self.max_accel * self.comfort_brake))
        )
        interaction = np.where(present, (np.maximum(wanted, 0.0) / gap) ** 2, 0.0)
        if self.desired_speed == "hold":
            accel = np.minimum(self.max_accel * (1.0 - interaction), 0.0)
        elif self.desired_speed == "leader":
            # "hold", and towards the leader's speed when it is faster (a queue that moves off)
            leader = np.where(present & (gap < self.follow_gap), speed - closing, 0.0)
            free = np.where(leader > speed, 1.0 - (speed / np.maximum(leader, 0.1)) ** 4, 0.0)
            accel = self.max_accel * np.minimum(1.0 - interaction, free)
        else:
            if self.desired_speed == "limit":
                desired = speed
                if self._lanes:
                    limit = obs[:, col["lane_speed_limit"]] * cfg.speed_scale
                    desired = np.where(limit > 0, limit * self.speed_factor, speed)
            else:
                desired = np.full_like(speed, float(self.desired_speed))
            free = 1.0 - (speed / np.maximum(desired, 0.1)) ** 4
            accel = self.max_accel * (free - interaction)
        steer = np.zeros_like(accel)
        if self._lanes:
            offset = obs[:, col["lane_offset"]] * cfg.size_scale
            lane_heading = obs[:, col["lane_heading"]]
            preview = np.maximum(speed * self.lookahead, 10.0)
            # the direction to the centre-line point `preview` ahead, relative to the heading
            alpha = lane_heading + np.arctan2(-offset, preview)
            # pure pursuit: curvature 2 sin(alpha) / preview; bicycle: tan(delta) = L kappa
            steer = np.arctan(self._wheelbase * 2.0 * np.sin(alpha) / preview)
        return np.stack([accel, steer], axis=-1)

    def _act(self, observation: Any, deterministic: bool) -> np.ndarray:
        batch = _batch_size(observation, self.observation_shape)
        batched = np.asarray(observation)[None] if batch is None else np.asarray(observation)
        action = np.clip(self.physical(batched) / self._scale, -1.0, 1.0).astype(np.float32)
        return action[0] if batch is None else action


def reference_policies(env: Any, seed: int = 0) -> dict[str, Any]:
    """``{"expert-replay", "idm", "constant-velocity", "random"}`` policies bound to ``env``
    (``idm`` only for driving envs whose observation has the leader group)."""
    policies: dict[str, Any] = {"expert-replay": ExpertReplayPolicy(env)}
    config = getattr(getattr(_unwrap(env), "task", None), "observation_config", None)
    if isinstance(config, ObservationConfig) and config.leader_features:
        if getattr(_unwrap(env).task, "action_kind", "continuous") == "continuous":
            policies["idm"] = IDMPolicy(env)
    policies["constant-velocity"] = ConstantVelocityPolicy(env)
    policies["random"] = RandomPolicy(env, seed=seed)
    return policies
