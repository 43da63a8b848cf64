"""`EgoReplayEnv`: the driving eMDP for one ego as a ``gymnasium.Env``, a B = 1 adapter over
:class:`~emdp_drive.envs.task.DrivingTask`, and its gymnasium registration."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from ..core import TERMINATION_PENALTY, StitchedSim, reset_pins
from ..default_log import DEFAULT_LOG
from ..errors import ConfigError
from ..render import TopDownView, log_title, render_topdown
from . import ENV_ID, register
from .config import TaskConfig, task_config
from .task import DrivingTask, LogsArg

__all__ = ["ENV_ID", "EgoReplayEnv", "register"]

_OWN_ARGUMENTS = ("log", "config", "render_mode", "view")


class EgoReplayEnv(gym.Env[np.ndarray, Any]):
    """The driving eMDP for one ego: a ``gymnasium.Env`` (registered as ``emdp_drive/EgoReplay-v0``).

    Each episode starts at a uniformly drawn (episode, step) of the demonstrations (the logged
    expert ego's state there), advances the ego with the kinematic bicycle, replays every other
    vehicle from the log, and ends with ``truncated=True`` at the log's end (the ego's last valid
    step) or ``terminated=True`` when a termination term fires (collision by default).

    ``info`` holds ``reward_terms`` and ``termination_terms`` (name -> value), ``expert`` (the
    logged ego [4]: x, y, heading, speed), ``ego`` (the simulated ego [4]), ``collision``,
    ``log_time`` [s], ``ego_id``, ``episode`` and ``step``.

    Args:
        log: the logs (as :class:`~emdp_drive.envs.task.DrivingTask` takes them; default the
            packaged log).
        config: the task's settings, a :class:`~emdp_drive.envs.config.TaskConfig` (which
            documents each one; ``reactive=ReactiveReplay()`` lets replayed vehicles brake for
            the ego); None: ``TaskConfig()``.
        render_mode: None or ``"rgb_array"``.
        view: the camera of the top-down frames.
        **task_kwargs: any :class:`~emdp_drive.envs.config.TaskConfig` field by name (``ego``,
            ``seed``, ``steps_per_action``...), applied over ``config``; an unknown one raises
            :class:`~emdp_drive.errors.ConfigError` listing them.

    Reset options: ``{"episode": i, "start": t}`` pins the start instead of drawing it.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012

    def __init__(
        self,
        log: LogsArg = DEFAULT_LOG,
        config: TaskConfig | None = None,
        *,
        render_mode: str | None = None,
        view: TopDownView | None = None,
        **task_kwargs: Any,
    ) -> None:
        config = task_config(config, task_kwargs, "EgoReplayEnv", _OWN_ARGUMENTS)
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(
                f"EgoReplayEnv: 'render_mode' must be None or 'rgb_array', got {render_mode!r}"
            )
        self.task = DrivingTask(log, config, num_slots=1)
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
        log_time, ego_id = task.slot_time_and_ego(0)
        return {
            "reward_terms": reward_terms,
            "termination_terms": termination_terms,
            "expert": task.demos.responsive[episode, step].copy(),
            "ego": sim.responsive[0].copy(),
            "collision": bool(task.collided()[0]),
            "log_time": log_time,
            "ego_id": ego_id,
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
        _, ego_id = self.task.slot_time_and_ego(0)
        return render_topdown(
            sim.responsive[0],
            (float(info["ego_length"][0]), float(info["ego_width"][0])),
            others,
            expert=sim.expert[0],
            road=log.road,
            view=self.view,
            agent_type=log.agent_type,
            log_time=float(self.task.log_time()[0]),
            title=log_title(log, ego_id),
        )
