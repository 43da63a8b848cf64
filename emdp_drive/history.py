"""The ego's own recent motion as observation features.

One frame does not show what a driver intends: a car that has been accelerating for a second
will most likely keep accelerating, one that held its speed is at its desired speed. These
features give the policy the ego's mean acceleration [m/s^2] and yaw rate [rad/s] over the last
``lags`` seconds. At a reset the history is the logged expert's own past before the start step
(from the logs the demonstrations were cut from; the earliest logged state is repeated where
the vehicle was not yet in the log), afterwards it is the simulated ego's.

:class:`HistoryTracker` keeps the ``[B, H + 1]`` speed and heading buffers of a
:class:`~emdp_drive.envs.task.DrivingTask`; the observation feature
:class:`~emdp_drive.features.EgoHistory` reads it inside the task, and
:class:`~emdp_drive.baselines.decisions.DecisionVecEnv` appends its features to the agent's
observations in training (:class:`~emdp_drive.baselines.history.HistoryPolicy` and
:class:`~emdp_drive.baselines.decisions.DecisionPolicy` do it in front of a policy for
evaluation). It sits beside the features, below the envs and the trainers. The tracker finds steps and resets by the slots' (episode, step index), so it
needs no hook in the core: a slot whose step index moved on by ``d`` steps in the same
episode appends ``d`` states (the held steps of ``steps_per_action`` linearly interpolated),
any other change refills the slot from the log.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = ["ACCEL_SCALE", "YAW_SCALE", "HistoryTracker", "history_feature_names"]

ACCEL_SCALE = 2.0
"""Divisor of the mean accelerations [m/s^2] (SUMO's car accel is 2.6)."""
YAW_SCALE = 0.1
"""Divisor of the mean yaw rates [rad/s]."""


def history_feature_names(lags: tuple[float, ...]) -> list[str]:
    """``accel_<lag>s`` then ``yaw_rate_<lag>s`` for each lag [s]."""
    return [f"accel_{lag:g}s" for lag in lags] + [f"yaw_rate_{lag:g}s" for lag in lags]


def _task_of(env: Any) -> Any:
    base = env
    for _ in range(16):
        if hasattr(base, "sim") and hasattr(base, "demos"):
            return base
        if hasattr(base, "task"):
            base = base.task
        elif hasattr(base, "venv"):
            base = base.venv
        elif hasattr(base, "unwrapped") and base.unwrapped is not base:
            base = base.unwrapped
        else:
            break
    raise ConfigError(
        f"history: {type(env).__name__} holds no DrivingTask; pass a DrivingTask, an "
        "EgoReplayEnv or an EgoReplayVecEnv (possibly wrapped)"
    )


class HistoryTracker:
    """Speed [m/s] and heading [rad] of the last ``H`` steps of every slot of a driving task.

    Args:
        task: a :class:`~emdp_drive.envs.task.DrivingTask` (or an env holding one).
        lags: the windows [s] over which mean acceleration and yaw rate are reported.
        refill_at_start: refill a slot from the log whenever it is at its episode's start
            step (a tracker that lives longer than one evaluation, e.g. in
            :class:`~emdp_drive.features.EgoHistory`: a reset to a start a few steps ahead in
            the same episode then does not look like a step). Off by default, so the recipe's
            training keeps its measured numbers.
    """

    def __init__(
        self,
        task: Any,
        lags: tuple[float, ...] = (0.5, 1.0, 2.0),
        mode: str = "own",
        refill_at_start: bool = False,
    ) -> None:
        task = _task_of(task)
        self.refill_at_start = bool(refill_at_start)
        if mode not in ("own", "start"):
            raise ConfigError(f"HistoryTracker: 'mode' must be 'own' or 'start', got {mode!r}")
        self.mode = mode
        if not lags or any(not (np.isfinite(lag) and lag > 0) for lag in lags):
            raise ConfigError(f"HistoryTracker: 'lags' must be seconds > 0, got {lags!r}")
        self.task = task
        dt = float(task.kernel.dt)
        self.steps = np.array([max(1, round(lag / dt)) for lag in lags], np.int64)
        self.lags = tuple(float(lag) for lag in lags)
        self.dt = dt
        self.depth = int(self.steps.max())
        depth = self.depth
        demos = task.demos
        info = demos.episode_info
        episodes, max_len = demos.responsive.shape[:2]
        # per episode: the logged past [H] before its step 0, then its own demonstration
        speed = np.empty((episodes, depth + max_len))
        heading = np.empty((episodes, depth + max_len))
        speed[:, depth:] = demos.responsive[..., 3]
        heading[:, depth:] = demos.responsive[..., 2]
        for index, log in enumerate(task.logs):  # setup, once per log (not the hot path)
            rows = np.flatnonzero(info["log_index"] == index)
            if rows.size == 0:
                continue
            first = info["start_step"][rows]
            column = info["ego_column"][rows]
            steps = first[:, None] + np.arange(-depth, 0)[None]  # [E, H]
            inside = steps >= 0
            clamped = np.clip(steps, 0, log.num_steps - 1)
            valid = inside & log.valid[clamped, column[:, None]]
            past_speed = log.speed[clamped, column[:, None]]
            past_heading = log.heading[clamped, column[:, None]]
            # before the vehicle was logged: repeat the first state we know (zero motion)
            own_speed = demos.responsive[rows, 0, 3][:, None]
            own_heading = demos.responsive[rows, 0, 2][:, None]
            speed[rows, :depth] = np.where(valid, past_speed, own_speed)
            heading[rows, :depth] = np.where(valid, past_heading, own_heading)
            # a gap in the presence: everything before the last invalid step is unknown
            last_invalid = np.where(~valid, np.arange(depth)[None], -1).max(axis=1)
            earlier = np.arange(depth)[None] <= last_invalid[:, None]
            speed[rows, :depth] = np.where(earlier, own_speed, speed[rows, :depth])
            heading[rows, :depth] = np.where(earlier, own_heading, heading[rows, :depth])
        heading = np.unwrap(heading, axis=1)
        self._log_speed, self._log_heading = speed, heading
        batch = task.num_slots
        self.speed = np.zeros((batch, depth + 1))
        self.heading = np.zeros((batch, depth + 1))
        self._episode = np.full(batch, -1, np.int64)
        self._step = np.full(batch, -1, np.int64)
        self.start_features = np.zeros((batch, 2 * len(self.lags)), np.float32)
        self.start_step = np.zeros(batch, np.int64)
        self.names = history_feature_names(self.lags)

    @property
    def size(self) -> int:
        """Number of features."""
        return 2 * len(self.lags) + (1 if self.mode == "start" else 0)

    def _fill(self, slots: np.ndarray) -> None:
        sim = self.task.sim
        episode, step = sim.episode[slots], sim.step_index[slots]
        columns = step[:, None] + np.arange(self.depth + 1)[None]  # [S, H+1]: ends at `step`
        self.speed[slots] = self._log_speed[episode[:, None], columns]
        self.heading[slots] = self._log_heading[episode[:, None], columns]
        self.start_features[slots] = self._features(self.speed[slots], self.heading[slots])
        self.start_step[slots] = step

    def refill(self, slots: np.ndarray) -> None:
        """Restart slots ``slots`` from the log at their current (episode, step) (after a
        reset)."""
        slots = np.asarray(slots, np.int64)
        if slots.size:
            self._fill(slots)
            self._episode[slots] = self.task.sim.episode[slots]
            self._step[slots] = self.task.sim.step_index[slots]

    def update(self) -> None:
        """Bring every slot's buffers up to the task's current state (call once per
        observation): appends the states of slots that moved on, refills the others."""
        sim = self.task.sim
        episode, step = sim.episode, sim.step_index
        moved = step - self._step
        same = episode == self._episode
        advance = same & (moved > 0) & (moved <= self.depth)
        refill = ~same | (moved < 0) | (same & (moved > self.depth))
        if self.refill_at_start:  # a slot at its episode's start holds the logged past
            at_start = step == sim.start
            refill |= at_start
            advance &= ~at_start
        if refill.any():
            self._fill(np.flatnonzero(refill))
        if advance.any():
            rows = np.flatnonzero(advance)
            self._append(rows, moved[rows], sim.responsive[rows, 3], sim.responsive[rows, 2])
        self._episode, self._step = episode.copy(), step.copy()

    def _append(
        self, rows: np.ndarray, moved: np.ndarray, speed: np.ndarray, heading: np.ndarray
    ) -> None:
        """Shift rows ``rows`` by ``moved`` [R] steps, the new states linearly interpolated
        from the last one to (``speed``, ``heading``) [R]."""
        width = self.depth + 1
        last_speed = self.speed[rows, -1]
        last_heading = self.heading[rows, -1]
        turn = np.angle(np.exp(1j * (heading - last_heading)))  # wrapped to (-pi, pi]
        # index into [old buffer | moved new states]: position k of the result is old index
        # k + moved (< width) or the (k + moved - width + 1)-th new state
        k = np.arange(width)[None] + moved[:, None]
        new_fraction = (k - width + 1) / moved[:, None]
        old = np.minimum(k, width - 1)
        old_speed = np.take_along_axis(self.speed[rows], old, axis=1)
        old_heading = np.take_along_axis(self.heading[rows], old, axis=1)
        fresh = k >= width
        self.speed[rows] = np.where(
            fresh, last_speed[:, None] + new_fraction * (speed - last_speed)[:, None], old_speed
        )
        self.heading[rows] = np.where(
            fresh, last_heading[:, None] + new_fraction * turn[:, None], old_heading
        )

    def features(self) -> np.ndarray:
        """``[B, 2 L]`` float32: mean acceleration over each lag / ACCEL_SCALE, then mean yaw
        rate / YAW_SCALE (call :meth:`update` first). Mode ``"start"``: those of the logged
        past at the episode's start, held, then the time since the start / 10 s."""
        if self.mode == "start":
            elapsed = (self.task.sim.step_index - self.start_step) * self.dt / 10.0
            return np.hstack([self.start_features, elapsed[:, None].astype(np.float32)])
        return self._features(self.speed, self.heading)

    def _features(self, speed: np.ndarray, heading: np.ndarray) -> np.ndarray:
        past = -1 - self.steps
        seconds = self.steps * self.dt
        accel = (speed[:, -1:] - speed[:, past]) / seconds / ACCEL_SCALE
        yaw = (heading[:, -1:] - heading[:, past]) / seconds / YAW_SCALE
        return np.concatenate([accel, yaw], axis=1).astype(np.float32)
