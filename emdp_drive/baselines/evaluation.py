"""Closed-loop evaluation of any policy in an eMDP: returns and driving metrics on pinned starts.

Every policy (SB3 model, :class:`~emdp_drive.baselines.bc.BehaviourCloning`, reference policy)
is rolled out through the same env from the same pinned (episode, start) pairs, so numbers are
comparable and deterministic. Driving episodes also report the displacement to the logged
expert (average displacement error, ADE, and final displacement, FDE, in metres), whether the
ego's box ever overlapped a replayed vehicle (collision) and whether it ever drifted farther
than ``divergence_distance`` from the expert (divergence).

Early termination never pays: the core charges a terminated episode its last reward for every
step it skipped (``StitchedSim(penalize_termination=True)``, the reward term
``"termination_penalty"``), so returns here include it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from ..errors import ConfigError

__all__ = [
    "EpisodeResult",
    "evaluation_pins",
    "run_episodes",
    "run_episodes_batched",
    "summarise",
]


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    """One evaluation episode.

    Attributes:
        episode: demonstration index it started in.
        start: start step.
        ret: cumulative eMDP reward (with any termination penalty).
        length: steps taken.
        terminated: ended by a termination term.
        ade: mean ego-to-expert position distance over the steps [m] (driving; NaN for games).
        fde: that distance at the last step [m] (driving; NaN for games).
        max_displacement: the largest distance [m] (driving; NaN for games).
        collided: the ego overlapped a replayed vehicle at some step (driving).
        diverged: ``max_displacement > divergence_distance`` (driving).
    """

    episode: int
    start: int
    ret: float
    length: int
    terminated: bool
    ade: float
    fde: float
    max_displacement: float
    collided: bool
    diverged: bool


def evaluation_pins(
    env: Any, window: int | None = None, limit: int | None = None
) -> list[tuple[int, int]]:
    """(episode, start) pairs that cover the env's demonstrations: each episode from step 0, or
    from every ``window``-th step when ``window`` is given (with at least one step left); the
    first ``limit`` pairs when given."""
    demos = env.unwrapped.sim.demos
    pins = []
    for episode, length in enumerate(demos.lengths):
        starts = [0] if window is None else range(0, int(length) - 1, int(window))
        pins.extend((episode, int(s)) for s in starts)
    return pins if limit is None else pins[: int(limit)]


def run_episodes(
    policy: Any,
    env: gym.Env,
    pins: Iterable[tuple[int, int]],
    *,
    max_steps: int | None = None,
    divergence_distance: float = 5.0,
    deterministic: bool = True,
    frames: list[np.ndarray] | None = None,
) -> list[EpisodeResult]:
    """Roll ``policy.predict(obs)`` from each pinned (episode, start) until the episode ends or
    ``max_steps`` steps were taken. ``frames``, when a list, receives ``env.render()`` output."""
    if not (np.isfinite(divergence_distance) and divergence_distance > 0):
        raise ConfigError(
            f"run_episodes: 'divergence_distance' must be > 0 m, got {divergence_distance}"
        )
    if hasattr(policy, "for_task"):  # a stateful wrapper: bind it to this env's task
        policy = policy.for_task(env.unwrapped.task)
    results = []
    for episode, start in pins:
        obs, info = env.reset(options={"episode": int(episode), "start": int(start)})
        if frames is not None:
            frames.append(env.render())
        total, steps, terminated = 0.0, 0, False
        distances, collided = [], False
        while max_steps is None or steps < max_steps:
            action, _ = policy.predict(obs, deterministic=deterministic)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            steps += 1
            if frames is not None:
                frames.append(env.render())
            if "ego" in info:
                distances.append(float(np.hypot(*(info["ego"][:2] - info["expert"][:2]))))
                collided |= bool(info.get("collision", False))
            if terminated or truncated:
                break
        if distances:
            ade, fde, worst = float(np.mean(distances)), distances[-1], float(np.max(distances))
        else:
            ade = fde = worst = float("nan")
        results.append(
            EpisodeResult(
                episode=int(episode),
                start=int(start),
                ret=total,
                length=steps,
                terminated=bool(terminated),
                ade=ade,
                fde=fde,
                max_displacement=worst,
                collided=collided,
                diverged=bool(distances) and worst > divergence_distance,
            )
        )
    return results


def run_episodes_batched(
    policy: Any,
    task: Any,
    pins: Sequence[tuple[int, int]],
    *,
    max_steps: int | None = None,
    divergence_distance: float = 5.0,
    deterministic: bool = True,
) -> list[EpisodeResult]:
    """:func:`run_episodes` for every pin at once: one slot per pinned (episode, start) of a
    :class:`~emdp_drive.envs.task.DrivingTask` with ``num_slots == len(pins)`` (build it with the
    same arguments as the single env), stepped in one batched call per step and one
    ``policy.predict`` on the ``[B, F]`` observations. Gives the results :func:`run_episodes`
    gives (tested), about a hundred times faster for SB3 models.

    A policy with a ``for_task(task)`` method (:class:`~emdp_drive.baselines.history.
    HistoryPolicy`, :class:`~emdp_drive.baselines.residual.HoldPolicy`) is bound to ``task``
    first, so its state starts fresh with the episodes."""
    if not (np.isfinite(divergence_distance) and divergence_distance > 0):
        raise ConfigError(
            f"run_episodes_batched: 'divergence_distance' must be > 0 m, got {divergence_distance}"
        )
    pins = list(pins)
    if hasattr(policy, "for_task"):  # a stateful wrapper (history, held actions): bind it here
        policy = policy.for_task(task)
    if task.num_slots != len(pins):
        raise ConfigError(
            f"run_episodes_batched: the task has {task.num_slots} slots for {len(pins)} pins; "
            "build it with num_slots=len(pins)"
        )
    episode = np.array([p[0] for p in pins], np.int64)
    start = np.array([p[1] for p in pins], np.int64)
    task.reset(None, episode=episode, start=start)
    sim, demos = task.sim, task.demos
    batch = len(pins)
    active = np.ones(batch, bool)
    total = np.zeros(batch)
    steps = np.zeros(batch, np.int64)
    terminated = np.zeros(batch, bool)
    distance_sum = np.zeros(batch)
    last = np.zeros(batch)
    worst = np.zeros(batch)
    collided = np.zeros(batch, bool)
    limit = np.iinfo(np.int64).max if max_steps is None else int(max_steps)
    while active.any() and steps.max(initial=0) < limit:
        action, _ = policy.predict(task.observe(), deterministic=deterministic)
        reward, term, trunc, _terms = task.step(task.physical_action(action), active=active)
        expert = demos.responsive[sim.episode, sim.step_index]
        distance = np.hypot(*(sim.responsive[:, :2] - expert[:, :2]).T)
        total += np.where(active, reward, 0.0)
        distance_sum += np.where(active, distance, 0.0)
        last = np.where(active, distance, last)
        worst = np.where(active, np.maximum(worst, distance), worst)
        collided |= active & task.collided()
        terminated |= active & term
        steps += active
        active &= ~(term | trunc) & (steps < limit)
    ade = distance_sum / np.maximum(steps, 1)
    return [
        EpisodeResult(
            episode=int(episode[b]),
            start=int(start[b]),
            ret=float(total[b]),
            length=int(steps[b]),
            terminated=bool(terminated[b]),
            ade=float(ade[b]),
            fde=float(last[b]),
            max_displacement=float(worst[b]),
            collided=bool(collided[b]),
            diverged=bool(worst[b] > divergence_distance),
        )
        for b in range(batch)
    ]


def summarise(results: Sequence[EpisodeResult]) -> dict[str, float]:
    """Means over episodes: ``return`` (and ``return_std``), ``length``, ``ade``, ``fde``,
    ``collision_rate``, ``divergence_rate``, ``termination_rate``, ``episodes``."""
    if not results:
        raise ConfigError("summarise: no episode results")
    returns = np.array([r.ret for r in results])
    out = {
        "return": float(returns.mean()),
        "return_std": float(returns.std()),
        "length": float(np.mean([r.length for r in results])),
        "termination_rate": float(np.mean([r.terminated for r in results])),
        "episodes": float(len(results)),
    }
    if not np.isnan(results[0].ade):
        # ADE over all steps, not a mean of per-episode means (long episodes weigh more)
        weights = np.array([r.length for r in results], np.float64)
        out["ade"] = float(np.sum([r.ade for r in results] * weights) / weights.sum())
        out["fde"] = float(np.mean([r.fde for r in results]))
        out["collision_rate"] = float(np.mean([r.collided for r in results]))
        out["divergence_rate"] = float(np.mean([r.diverged for r in results]))
    return out


def results_as_dicts(results: Sequence[EpisodeResult]) -> list[dict[str, Any]]:
    """JSON-ready per-episode results."""
    return [asdict(r) for r in results]
