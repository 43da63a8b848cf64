"""The ego's recent motion in front of a policy: :class:`HistoryPolicy` (the tracker itself,
:class:`~emdp_drive.history.HistoryTracker`, sits beside the observation features and is
importable from here too)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ConfigError
from ..history import ACCEL_SCALE, YAW_SCALE, HistoryTracker, history_feature_names
from ._policy import Predictor

__all__ = [
    "ACCEL_SCALE",
    "YAW_SCALE",
    "HistoryPolicy",
    "HistoryTracker",
    "history_feature_names",
]


class HistoryPolicy(Predictor):
    """``policy.predict([obs, history features])`` on a driving task's observations: the
    evaluation counterpart of the history in
    :class:`~emdp_drive.baselines.decisions.DecisionVecEnv`.

    Unbound (``task=None``) it is a recipe: :meth:`for_task` returns a copy bound to the task
    it is evaluated on (``run_episodes_batched`` and ``ValidationScorer`` call it)."""

    def __init__(
        self, policy: Any, task: Any = None, lags: tuple[float, ...] = (0.5, 1.0, 2.0)
    ) -> None:
        self.policy, self.lags = policy, tuple(lags)
        self.tracker = None if task is None else HistoryTracker(task, self.lags)

    def for_task(self, task: Any) -> HistoryPolicy:
        """A copy bound to ``task`` (its history starts empty)."""
        inner = self.policy.for_task(task) if hasattr(self.policy, "for_task") else self.policy
        return HistoryPolicy(inner, task, self.lags)

    def _act(self, observation: Any, deterministic: bool) -> np.ndarray:
        if self.tracker is None:
            raise ConfigError("HistoryPolicy: bind it to a task first (for_task(task))")
        obs = np.asarray(observation, np.float32)
        if obs.ndim != 2 or obs.shape[0] != self.tracker.task.num_slots:
            raise ConfigError(
                f"HistoryPolicy: needs the bound task's [B, F] observations "
                f"(B = {self.tracker.task.num_slots}), got shape {obs.shape}"
            )
        self.tracker.update()
        full = np.concatenate([obs, self.tracker.features()], axis=1)
        action, _ = self.policy.predict(full, deterministic=deterministic)
        return action
