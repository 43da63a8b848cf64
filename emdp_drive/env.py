"""`EgoReplayEnv`: the driving eMDP as a gymnasium env, on a batched `DrivingTask`.

:class:`DrivingTask` owns everything batched (the :class:`~emdp_drive.core.StitchedSim` over B
slots, the kernel, action scaling, observations); :class:`EgoReplayEnv` is its B = 1 gymnasium
adapter. Vector envs reuse :class:`DrivingTask` with B > 1.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from .core import RewardTerm, StitchedSim, TerminationTerm
from .ego_kernel import META_ACTIONS, BicycleParams, KinematicBicycle
from .errors import ActionError, ConfigError
from .geometry import to_frame, wrap_angle
from .log_replay import DrivingLog, load_log, to_demonstrations
from .render import TopDownView, render_topdown
from .shaping import CollisionTermination, ego_collides, position_log_distance

__all__ = [
    "ENV_ID",
    "DrivingTask",
    "EgoReplayEnv",
    "ObservationConfig",
    "observe",
    "register",
]

ENV_ID = "emdp_drive/EgoReplay-v0"

LogsArg = DrivingLog | str | os.PathLike[str] | Sequence[DrivingLog | str | os.PathLike[str]]

EGO_FEATURES = ("speed", "cos_heading", "sin_heading", "length", "width")
NEIGHBOR_FEATURES = ("x", "y", "vx", "vy", "heading", "length", "width", "present")


@dataclass(frozen=True, slots=True)
class ObservationConfig:
    """What the policy sees; all features are divided by the scales below (set 1 for SI units).

    The observation is ``[5 + 8 K]`` float32: the ego's (speed, cos heading, sin heading,
    length, width), then the K nearest valid replayed vehicles within ``max_range``, nearest
    first, each as (x, y, vx, vy, heading, length, width, present) in the ego frame (+x ahead,
    +y left; velocities relative to the ego's; heading relative to the ego's, wrapped). Empty
    neighbour rows are all zero (present = 0).

    Attributes:
        num_neighbors: K.
        max_range: neighbours farther than this [m] are not observed.
        position_scale: divisor of positions [m].
        speed_scale: divisor of speeds and velocities [m/s].
        size_scale: divisor of lengths and widths [m].
    """

    num_neighbors: int = 8
    max_range: float = 100.0
    position_scale: float = 50.0
    speed_scale: float = 30.0
    size_scale: float = 5.0

    def __post_init__(self) -> None:
        if int(self.num_neighbors) < 0:
            raise ConfigError(
                f"ObservationConfig: 'num_neighbors' must be >= 0, got {self.num_neighbors}"
            )
        for name in ("max_range", "position_scale", "speed_scale", "size_scale"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"ObservationConfig: field {name!r} must be > 0, got {value}")

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return len(EGO_FEATURES) + len(NEIGHBOR_FEATURES) * self.num_neighbors


def observe(
    ego: np.ndarray,
    ego_length: np.ndarray,
    ego_width: np.ndarray,
    others: dict[str, np.ndarray],
    config: ObservationConfig,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Batched observation ``[B, 5 + 8K]`` float32 of ego ``[B, 4]`` among ``others`` ``[B, N]``."""
    batch = ego.shape[0]
    k = config.num_neighbors
    if out is None:
        out = np.zeros((batch, config.size), np.float32)
    heading = ego[:, 2]
    out[:, 0] = ego[:, 3] / config.speed_scale
    out[:, 1] = np.cos(heading)
    out[:, 2] = np.sin(heading)
    out[:, 3] = np.asarray(ego_length) / config.size_scale
    out[:, 4] = np.asarray(ego_width) / config.size_scale
    if k == 0:
        return out
    rel_x, rel_y = to_frame(ego[:, 0:1], ego[:, 1:2], heading[:, None], others["x"], others["y"])
    dist = np.hypot(rel_x, rel_y)
    visible = others["valid"] & (dist <= config.max_range)
    num_vehicles = dist.shape[1]
    key = np.where(visible, dist, np.inf)
    if num_vehicles > k:
        nearest = np.argpartition(key, k - 1, axis=1)[:, :k]
    else:
        nearest = np.broadcast_to(np.arange(num_vehicles), (batch, num_vehicles))
    order = np.argsort(np.take_along_axis(key, nearest, axis=1), axis=1, kind="stable")
    nearest = np.take_along_axis(nearest, order, axis=1)  # [B, min(K, N)]

    def pick(array: np.ndarray) -> np.ndarray:
        return np.take_along_axis(array, nearest, axis=1)

    present = pick(visible)
    rel_heading = wrap_angle(pick(np.asarray(others["heading"], np.float64)) - heading[:, None])
    speed = pick(np.asarray(others["speed"], np.float64))
    # other velocity in the ego frame minus the ego's own velocity (v_ego, 0)
    vx = speed * np.cos(rel_heading) - ego[:, 3:4]
    vy = speed * np.sin(rel_heading)
    features = np.stack(
        [
            pick(rel_x) / config.position_scale,
            pick(rel_y) / config.position_scale,
            vx / config.speed_scale,
            vy / config.speed_scale,
            rel_heading,
            pick(np.asarray(others["length"], np.float64)) / config.size_scale,
            pick(np.asarray(others["width"], np.float64)) / config.size_scale,
            np.ones_like(rel_heading),
        ],
        axis=-1,
    )
    features *= present[..., None]
    block = out[:, len(EGO_FEATURES) :].reshape(batch, k, len(NEIGHBOR_FEATURES))
    block[:] = 0.0
    block[:, : features.shape[1]] = features
    return out


def _as_logs(log: LogsArg) -> list[DrivingLog]:
    items = [log] if isinstance(log, (DrivingLog, str, os.PathLike)) else list(log)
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


class DrivingTask:
    """The driving eMDP over B slots: demonstrations from logs, a bicycle kernel, terms, actions.

    Args:
        logs: a :class:`DrivingLog`, a path to a saved log, or a sequence of them.
        ego: which vehicle(s) are the ego (see :func:`~emdp_drive.log_replay.to_demonstrations`).
        kernel: the ego kernel; default a :class:`KinematicBicycle` with ``lf = lr`` = half the
            median ego length and the log's dt. Its dt must equal the logs' dt.
        reward_terms: default ``(position_log_distance(),)`` = Eq. 5 on (x, y).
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
    """

    def __init__(
        self,
        logs: LogsArg,
        *,
        ego: Any = None,
        kernel: KinematicBicycle | None = None,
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
    ) -> None:
        self.logs = _as_logs(logs)
        self.demos = to_demonstrations(self.logs, ego=ego, window=window, stride=stride)
        dt = self.logs[0].dt
        if kernel is None:
            half = float(np.median(self.demos.episode_info["ego_length"])) / 2
            kernel = KinematicBicycle(BicycleParams(lf=half, lr=half, dt=dt))
        if not isinstance(kernel, KinematicBicycle):
            raise ConfigError(
                f"EgoReplayEnv: 'kernel' must be a KinematicBicycle, got {type(kernel).__name__}"
            )
        if abs(kernel.params.dt - dt) > 1e-9:
            raise ConfigError(
                f"EgoReplayEnv: kernel dt {kernel.params.dt} s differs from the log dt {dt} s; "
                "build the kernel with BicycleParams(dt=log.dt) or resample the log"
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
        self.observation_config = observation or ObservationConfig()
        self.sim = StitchedSim(
            self.demos,
            kernel,
            num_slots=num_slots,
            reward_terms=(position_log_distance(),) if reward_terms is None else reward_terms,
            termination_terms=(CollisionTermination(),) if terminations is None else terminations,
            seed=seed,
        )
        self.num_slots = self.sim.num_slots
        if action == "continuous":
            self.single_action_space: gym.Space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        else:
            self.single_action_space = gym.spaces.Discrete(len(self.meta_actions))
        size = self.observation_config.size
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (size,), np.float32)
        self._obs = np.zeros((self.num_slots, size), np.float32)

    # -- actions ---------------------------------------------------------------------------------

    def physical_action(self, action: Any) -> np.ndarray:
        """Validate a batch of actions (``[B, 2]`` in [-1, 1] or ``[B]`` indices) and return the
        physical (acceleration [m/s^2], steering [rad]) ``[B, 2]``. Continuous values outside
        [-1, 1] are clipped; NaN, inf, wrong shapes and out-of-range indices raise ActionError."""
        batch = self.num_slots
        if self.action_kind == "continuous":
            try:
                array = np.asarray(action, dtype=np.float64)
            except (TypeError, ValueError):
                raise ActionError(
                    f"action must be numeric (acceleration, steering) in [-1, 1], got {action!r}"
                ) from None
            if array.shape != (batch, 2):
                raise ActionError(
                    f"action must have shape {(2,) if batch == 1 else (batch, 2)} "
                    f"(acceleration, steering) in [-1, 1], got shape {array.shape}"
                )
            if not np.all(np.isfinite(array)):
                raise ActionError(f"action holds NaN or inf: {array.tolist()}; pass finite values")
            return self.kernel.scale_action(array)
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
        return self.kernel.scale_action(self.meta_actions[index])

    def expert_action(self) -> np.ndarray:
        """``[B, 2]`` normalised actions that make the ego track the logged expert.

        Closed loop from the *simulated* state: steer towards the logged next position
        (``inverse(match="position")``) and choose the acceleration whose new speed covers the
        logged displacement of the following step, so that under the explicit-Euler kernel the
        ego lands on the logged positions. Clipped to the kernel's limits.
        """
        sim = self.sim
        lengths = self.demos.lengths[sim.episode]
        nxt = np.minimum(sim.step_index + 1, lengths - 1)
        after = np.minimum(sim.step_index + 2, lengths - 1)
        target = self.demos.responsive[sim.episode, nxt]
        following = self.demos.responsive[sim.episode, after]
        steer = self.kernel.inverse(sim.responsive, target, match="position").steering
        # where this step will put the ego (explicit Euler: position uses the current speed)
        landing = self.kernel.forward(sim.responsive, np.stack([np.zeros_like(steer), steer], -1))
        travel = np.hypot(*(following[:, :2] - landing[:, :2]).T) / self.kernel.params.dt
        next_speed = np.where(after > nxt, travel, target[:, 3])
        accel = (next_speed - sim.responsive[:, 3]) / self.kernel.params.dt
        return self.kernel.normalise_action(np.stack([accel, steer], -1)).astype(np.float32)

    # -- episode control -------------------------------------------------------------------------

    def reset(self, mask: np.ndarray | None = None, **pin: Any) -> np.ndarray:
        """Reset the slots in ``mask`` (all when None); ``episode=``/``start=`` pin rho_0."""
        return self.sim.reset(mask, **pin)

    def step(
        self, physical: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Hold the physical action ``[B, 2]`` for ``steps_per_action`` steps.

        Returns reward ``[B]``, terminated ``[B]``, truncated ``[B]`` and every term by name
        (rewards summed over the held steps, flags or-ed).
        """
        batch = self.num_slots
        reward = np.zeros(batch)
        terminated = np.zeros(batch, bool)
        truncated = np.zeros(batch, bool)
        terms: dict[str, np.ndarray] = {}
        active = None
        for repeat in range(self.steps_per_action):
            result = self.sim.step(physical, active=active)
            reward += result.reward
            terminated |= result.terminated
            truncated |= result.truncated
            for name, value in result.reward_terms.items():
                terms[name] = terms.get(name, 0.0) + value
            for name, flag in result.termination_terms.items():
                terms[name] = terms.get(name, False) | flag
            done = terminated | truncated
            if repeat + 1 < self.steps_per_action:
                if done.all():
                    break
                active = ~done
        return reward, terminated, truncated & ~terminated, terms

    def observe(self) -> np.ndarray:
        """``[B, F]`` float32 observations of the current stitched state (a shared buffer)."""
        info = self.sim.episode_info
        return observe(
            self.sim.responsive,
            info["ego_length"],
            info["ego_width"],
            self.sim.unresponsive,
            self.observation_config,
            out=self._obs,
        )

    def collided(self) -> np.ndarray:
        """``[B]`` bool: the ego's box overlaps a replayed vehicle now."""
        info = self.sim.episode_info
        return ego_collides(
            self.sim.responsive, info["ego_length"], info["ego_width"], self.sim.unresponsive
        )

    def log_time(self) -> np.ndarray:
        """``[B]`` the current time of each slot in its log's clock [s]."""
        sim = self.sim
        log_index = self.demos.episode_info["log_index"][sim.episode]
        t0 = np.array([log.t0 for log in self.logs])[log_index]
        step = self.demos.episode_info["start_step"][sim.episode] + sim.step_index
        return t0 + step * self.kernel.params.dt

    def ego_ids(self) -> list[str]:
        """The ego vehicle id of each slot."""
        info = self.demos.episode_info
        return [
            str(self.logs[int(i)].ids[int(c)])
            for i, c in zip(
                info["log_index"][self.sim.episode],
                info["ego_column"][self.sim.episode],
                strict=True,
            )
        ]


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
        log: LogsArg,
        *,
        ego: Any = None,
        kernel: KinematicBicycle | None = None,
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
        )
        self.action_space = self.task.single_action_space
        self.observation_space = self.task.single_observation_space
        self.render_mode = render_mode
        self.view = view or TopDownView()
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.task.kernel.params.dt)}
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
        pin = {}
        for key in ("episode", "start"):
            if options and key in options:
                pin[key] = int(options[key])
        self.task.reset(None, **pin)
        self._started = True
        return self.task.observe()[0].copy(), self._info({}, {})

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self._started:
            raise ConfigError("EgoReplayEnv.step: call reset() first")
        batched = np.asarray(action)[None] if np.ndim(action) else np.asarray([action])
        physical = self.task.physical_action(batched)
        reward, terminated, truncated, terms = self.task.step(physical)
        if terminated[0] or truncated[0]:
            self._started = False
        obs = self.task.observe()[0].copy()
        reward_terms = {t.name: float(terms[t.name][0]) for t in self.task.sim.reward_terms}
        termination_terms = {
            t.name: bool(terms[t.name][0]) for t in self.task.sim.termination_terms
        }
        return (
            obs,
            float(reward[0]),
            bool(terminated[0]),
            bool(truncated[0]),
            self._info(reward_terms, termination_terms),
        )

    def expert_action(self) -> np.ndarray:
        """``[2]`` the normalised action that tracks the logged expert from the current state."""
        return self.task.expert_action()[0]

    def _info(
        self, reward_terms: dict[str, float], termination_terms: dict[str, bool]
    ) -> dict[str, Any]:
        sim = self.task.sim
        return {
            "reward_terms": reward_terms,
            "termination_terms": termination_terms,
            "expert": sim.expert[0].copy(),
            "ego": sim.responsive[0].copy(),
            "collision": bool(self.task.collided()[0]),
            "log_time": float(self.task.log_time()[0]),
            "ego_id": self.task.ego_ids()[0],
            "episode": int(sim.episode[0]),
            "step": int(sim.step_index[0]),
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
        )


def register() -> None:
    """Register ``emdp_drive/EgoReplay-v0`` with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="emdp_drive.env:EgoReplayEnv")
