"""Stable-Baselines3's ``predict`` for the baselines' own policies, written once.

Every policy here (the reference policies, behaviour cloning, the residual, history and
decision wrappers, a saved recipe) answers ``predict(observation, state=None,
episode_start=None, deterministic=True) -> (action, None)`` like an SB3 model, so one
evaluation loop runs them all; only the action itself differs, in :meth:`Predictor._act`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["Predictor"]


class Predictor:
    """SB3's ``predict`` over :meth:`_act`, which subclasses implement. ``state`` and
    ``episode_start`` (SB3's recurrent policies) are accepted and unused: these policies keep
    what state they need themselves."""

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """``(action, None)``: :meth:`_act` of ``observation`` (one or a batch ``[B, ...]``,
        as the policy accepts), SB3's return with no recurrent state."""
        return self._act(observation, deterministic), None

    def _act(self, observation: Any, deterministic: bool) -> np.ndarray:
        """The action for ``observation``: ``[...]`` for one, ``[B, ...]`` for a batch."""
        raise NotImplementedError(f"{type(self).__name__} does not implement _act")
