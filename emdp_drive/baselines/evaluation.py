"""Closed-loop evaluation of any policy in an eMDP: returns and driving metrics on pinned starts.

Every policy (SB3 model, :class:`~emdp_drive.baselines.bc.BehaviourCloning`, reference policy)
is rolled out through the same env from the same pinned (episode, start) pairs, so numbers are
comparable and deterministic. Driving episodes also report the displacement to the logged
expert (average displacement error, ADE, and final displacement, FDE, in metres), whether the
ego's box ever overlapped a replayed vehicle (collision) and whether it ever drifted farther
than ``divergence_distance`` from the expert (divergence).

Early termination never pays: the core charges a terminated episode, for every step it
skipped, the distance between its state held where it ended and the expert's state then
(``StitchedSim(penalize_termination=True)``, the reward term ``"termination_penalty"``), so
returns here include it. Beside the return, :func:`action_agreement` and
:func:`agreement_on_expert_states` measure how often a policy takes the expert's action on
the expert's states, and ``EpisodeResult`` keeps the expert's episode length and a game's own
score.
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
    "action_agreement",
    "agreement_on_expert_states",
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
        expert_length: steps the expert's demonstration had left from ``start`` (within the
            same ``max_steps``): ``length`` below it means a termination cut the episode short.
        score: the game's own points over the episode (``GamePort.points``: balls met in
            Pong and Breakout, hits in Assault and Carnival, punches in Boxing); NaN without.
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
    expert_length: int = -1
    score: float = float("nan")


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
        distances, collided, points = [], False, None
        while max_steps is None or steps < max_steps:
            action, _ = policy.predict(obs, deterministic=deterministic)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            steps += 1
            if "points" in info:
                points = (points or 0.0) + float(info["points"])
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
                expert_length=_expert_length(env.unwrapped.sim.demos, episode, start, max_steps),
                score=float("nan") if points is None else points,
            )
        )
    return results


def _expert_length(demos: Any, episode: int, start: int, max_steps: int | None) -> int:
    """Steps the demonstration ``episode`` has after ``start``, at most ``max_steps``."""
    left = int(demos.lengths[int(episode)]) - 1 - int(start)
    return left if max_steps is None else min(left, int(max_steps))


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
            expert_length=_expert_length(demos, episode[b], start[b], max_steps),
        )
        for b in range(batch)
    ]


def summarise(results: Sequence[EpisodeResult]) -> dict[str, float]:
    """Means over episodes: ``return`` (and ``return_std``), ``length`` and the expert's
    ``expert_length`` over the same starts, ``termination_rate``, ``episodes``; ``ade``,
    ``fde``, ``collision_rate``, ``divergence_rate`` for driving; ``score`` for a game with
    one (the game's points per episode)."""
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
    if all(r.expert_length >= 0 for r in results):
        out["expert_length"] = float(np.mean([r.expert_length for r in results]))
    scores = np.array([r.score for r in results], np.float64)
    if np.isfinite(scores).all():
        out["score"] = float(scores.mean())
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


def action_agreement(
    policy: Any,
    observations: np.ndarray,
    expert_actions: np.ndarray,
    *,
    action_map: np.ndarray | None = None,
    tolerance: float = 0.1,
    chunk: int = 4096,
) -> float:
    """The share of the expert's states on which ``policy`` (deterministic) takes the expert's
    action: ``observations`` ``[P, ...]`` and ``expert_actions`` ``[P]`` int (discrete) or
    ``[P, A]`` normalised to [-1, 1] (continuous), as :func:`~emdp_drive.baselines.bc.
    expert_pairs` gives them. Discrete: the same index, after ``action_map`` ``[D]`` int64 takes
    the expert's set to the agent's (a game's ``demo_to_agent``); continuous: every component
    within ``tolerance`` (normalised units, 0.1 = 5 % of the range)."""
    observations = np.asarray(observations)
    expert = np.asarray(expert_actions)
    if len(observations) != len(expert) or len(expert) == 0:
        raise ConfigError(
            f"action_agreement: {len(observations)} observations for {len(expert)} expert "
            "actions; expected the same number, at least one"
        )
    if action_map is not None:
        expert = np.asarray(action_map, np.int64)[expert.astype(np.int64)]
    matched = 0
    for first in range(0, len(expert), int(chunk)):
        action, _ = policy.predict(observations[first : first + chunk], deterministic=True)
        action = np.asarray(action)
        want = expert[first : first + chunk]
        if want.ndim == 1:
            matched += int(np.sum(action.reshape(len(want)).astype(np.int64) == want))
        else:
            close = np.abs(action.reshape(want.shape) - want) <= float(tolerance)
            matched += int(np.sum(close.all(axis=1)))
    return matched / len(expert)


def agreement_on_expert_states(
    policy: Any,
    task: Any,
    pins: Sequence[tuple[int, int]],
    *,
    max_steps: int | None = None,
    tolerance: float = 0.1,
) -> float:
    """:func:`action_agreement` on the expert's states for any driving policy, stateful ones
    included: every slot of ``task`` (a :class:`~emdp_drive.envs.task.DrivingTask` with
    ``num_slots == len(pins)``) is reset at the expert's state ``s_r,e[t]`` for each step t of
    its pinned episode (up to ``max_steps``), so a policy that reads the simulator or keeps a
    history (bound with ``for_task``) sees the expert's state and the logged past; its action is
    compared with the one the inverse kernel takes from ``s_r,e[t]`` to ``s_r,e[t+1]``
    (normalised, every component within ``tolerance``; discrete tasks: the nearest
    meta-action). Returns the share of (slot, step) pairs that agree."""
    pins = list(pins)
    if task.num_slots != len(pins) or not pins:
        raise ConfigError(
            f"agreement_on_expert_states: the task has {task.num_slots} slots for {len(pins)} "
            "pins; build it with num_slots=len(pins) (at least one)"
        )
    if hasattr(policy, "for_task"):
        policy = policy.for_task(task)
    demos = task.demos
    episode = np.array([p[0] for p in pins], np.int64)
    start = np.array([p[1] for p in pins], np.int64)
    last = demos.lengths[episode] - 2  # the last step with a following state
    steps = int((last - start).max()) + 1
    if max_steps is not None:
        steps = min(steps, int(max_steps))
    matched = counted = 0
    for k in range(steps):
        step = np.minimum(start + k, last)
        active = start + k <= last
        task.reset(None, episode=episode, start=step)
        action, _ = policy.predict(task.observe(), deterministic=True)
        inverse = task.kernel.inverse(
            demos.responsive[episode, step], demos.responsive[episode, step + 1], match="heading"
        )
        want = task.kernel.normalise_action(inverse.action)
        action = np.asarray(action)
        if task.action_kind == "discrete":
            gaps = np.linalg.norm(want[:, None, :] - task.meta_actions[None], axis=-1)
            agree = action.reshape(-1).astype(np.int64) == np.argmin(gaps, axis=1)
        else:
            agree = (np.abs(action.reshape(want.shape) - want) <= float(tolerance)).all(axis=1)
        matched += int(np.sum(agree & active))
        counted += int(np.sum(active))
    return matched / counted
