"""Scenario regression testing: run a policy closed loop on logged scenarios and check thresholds.

A *scenario* is a window ``[start, end]`` [s] of a saved :class:`~emdp_drive.log_replay.DrivingLog`
with one vehicle as the ego; a *suite* is a TOML file listing scenarios and their thresholds
(:func:`load_suite`). :func:`evaluate` runs the eMDP on every scenario -- the ego driven by the
policy through the kinematic bicycle, every other vehicle replayed from the log -- batched over
B slots of one :class:`~emdp_drive.envs.task.DrivingTask`, computes :mod:`emdp_drive.evaluation.metrics` on the
rollouts and returns a :class:`Report` whose ``passed`` gates CI.

Policies (see :func:`as_actor`): a callable ``observation [B, F] -> action [B, A]``, an SB3
model (``.predict``), a planner (a function of :class:`PlannerInput` wrapped with
:func:`planner`), or one of the reference policies :class:`ExpertReplay`,
:class:`ConstantVelocity` and :class:`RandomPolicy`.

Suite file layout (paths are relative to the suite file; times are in the log's clock,
``DrivingLog.times``)::

    [suite]
    name = "basic"
    [suite.thresholds]          # defaults for every scenario
    max_ade = 1.0

    [[scenario]]
    name = "cut_in"
    log = "cut_in.npz"
    ego = "ego"                 # vehicle id (or column); default: the log's ego
    start = 0.0                 # [s], default: the log's start
    end = 20.0                  # [s], default: the log's end
    [scenario.thresholds]       # overrides of the defaults, names of metrics.Thresholds
    min_ttc = 0.5
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from .._progress import progress_bar
from ..ego_kernel import BicycleParams, KinematicBicycle
from ..envs.reactive import ReactiveReplay
from ..envs.task import DrivingTask
from ..errors import ConfigError
from ..layout import build_kernel, kernel_name_for
from ..log_replay import DrivingLog
from ..observation import ObservationConfig
from .metrics import Metrics, Rollout, Thresholds, compute_metrics
from .policies import Actor, EvalContext, _Sb3Policy, as_actor
from .report import Report, ScenarioResult
from .suite import Scenario, Suite, _as_scenarios

__all__ = ["evaluate"]


@dataclass(frozen=True, slots=True)
class _RunSettings:
    """Options shared by every batch of one evaluate call (picklable for Ray workers)."""

    action: str
    observation: ObservationConfig | None
    steps_per_action: int
    kernel_params: Any
    meta_actions: np.ndarray | None
    ttc_horizon: float
    terminate_on_collision: bool
    keep_rollouts: bool
    features: tuple[Any, ...] = ()
    reactive: ReactiveReplay | None = None
    kernel_name: str | None = None
    """The registered kernel ``kernel_params`` belong to (None: the bicycle, or the one
    registered with their class)."""


def _run_batch(
    actor: Actor, scenarios: Sequence[Scenario], indices: Sequence[int], settings: _RunSettings
) -> list[ScenarioResult]:
    """Run one batch of scenarios closed loop in a single B-slot DrivingTask."""
    sub_logs = [s.sub_log() for s in scenarios]
    batch = len(sub_logs)
    if settings.kernel_params is not None:  # the registered kernel: the layout's, or yours
        name = settings.kernel_name or kernel_name_for(settings.kernel_params)
        kernel = build_kernel(name, settings.kernel_params, sub_logs[0].dt)
    else:  # the batch shares one rounded ego length (_batches)
        half = _ego_length(scenarios[0]) / 2
        kernel = KinematicBicycle(BicycleParams(lf=half, lr=half, dt=sub_logs[0].dt))
    task = DrivingTask(
        sub_logs,
        ego=None,
        kernel=kernel,
        terminations=None if settings.terminate_on_collision else (),
        action=settings.action,
        meta_actions=settings.meta_actions,
        steps_per_action=1,  # the loop below holds actions itself
        observation=settings.observation,
        num_slots=batch,
        features=settings.features,
        reactive=settings.reactive,
    )
    actor = _bound(actor, task)
    _check_fits(actor, task, scenarios)
    demos = task.demos
    # each window holds its ego throughout, so log b gave exactly episode b
    episodes = np.arange(batch)
    assert np.array_equal(demos.episode_info["log_index"], episodes)
    task.reset(None, episode=episodes, start=0)
    sim = task.sim
    lengths = demos.lengths[episodes]
    steps = int(lengths.max())
    ego = np.zeros((batch, steps, 4))
    valid = np.zeros((batch, steps), bool)
    ego[:, 0] = sim.responsive
    valid[:, 0] = True
    done = np.zeros(batch, bool)
    reason = np.array(["end"] * batch, dtype=object)
    context_index = np.asarray(indices, np.int64)
    flag_names = [term.name for term in sim.termination_terms]
    # with reactive replay the others are recorded as the env showed them (displaced poses)
    shown: dict[str, np.ndarray] | None = None
    if settings.reactive is not None:
        shown = {
            k: np.zeros((batch, steps) + v.shape[1:], v.dtype) for k, v in sim.unresponsive.items()
        }
        for k, v in sim.unresponsive.items():
            shown[k][:, 0] = v
    action = None
    for t in range(steps - 1):
        if done.all():
            break
        active = ~done
        if action is None or t % settings.steps_per_action == 0:
            context = EvalContext(task, context_index, np.full(batch, t, np.int64))
            action = actor(context)
        _, terminated, truncated, terms = task.step(task.physical_action(action))
        ego[active, t + 1] = sim.responsive[active]
        valid[:, t + 1] = active
        if shown is not None:
            for k, v in sim.unresponsive.items():
                shown[k][active, t + 1] = v[active]
        for name in flag_names:
            reason[np.asarray(terms[name], bool) & active] = name
        ended = terminated | truncated
        done |= ended & active
        if ended.any() and not done.all():
            # DrivingTask.step steps every slot: restart the ended ones in place; the states of
            # done slots are no longer recorded (valid stays False), they only keep it running
            task.reset(ended, episode=episodes[ended], start=0)

    grid = np.arange(steps)
    # after a rollout ends its ego holds its last state (finite padding, the same for any batch)
    last = np.where(valid, grid[None, :], 0).max(axis=1)
    ego = ego[np.arange(batch)[:, None], np.minimum(grid[None, :], last[:, None])]
    expert_valid = grid[None, :] < lengths[:, None]
    clamped = np.minimum(grid[None, :], lengths[:, None] - 1)
    expert = demos.responsive[episodes[:, None], clamped]
    flat = demos.gather_unresponsive(np.repeat(episodes, steps), clamped.ravel())
    others = {k: v.reshape((batch, steps) + v.shape[1:]) for k, v in flat.items()}
    if shown is not None:  # where a rollout ran, what it saw; after it ended, the log
        for k in others:
            others[k] = np.where(
                valid.reshape(valid.shape + (1,) * (others[k].ndim - 2)), shown[k], others[k]
            )
    info = demos.episode_info
    rollout = Rollout(
        ego=ego,
        expert=expert,
        others={k: others[k] for k in ("x", "y", "heading", "speed", "length", "width", "valid")},
        valid=valid,
        expert_valid=expert_valid,
        dt=sub_logs[0].dt,
        ego_length=info["ego_length"][episodes],
        ego_width=info["ego_width"][episodes],
    )
    roads = [log.road for log in sub_logs]
    metrics: Metrics = compute_metrics(rollout, roads=roads, ttc_horizon=settings.ttc_horizon)
    out = []
    for b, scenario in enumerate(scenarios):  # per-scenario bookkeeping, outside the step
        row = metrics.row(b)
        checks = tuple(scenario.thresholds.check(row))
        out.append(
            ScenarioResult(
                name=scenario.name,
                ego_id=scenario.ego_id,
                metrics=row,
                checks=checks,
                passed=all(c.passed for c in checks),
                termination=str(reason[b]),
                steps=int(valid[b].sum()) - 1,
                rollout=rollout.select([b]) if settings.keep_rollouts else None,
                road=roads[b],
                log_path=scenario.log_path,
                agent_type=sub_logs[b].agent_type,
                log_start=float(sub_logs[b].t0),
                source=str(sub_logs[b].metadata.get("source") or ""),
            )
        )
    return out


def _bound(actor: Actor, task: DrivingTask) -> Actor:
    """An SB3-like policy with a ``for_task`` method (the training recipe's
    ``DecisionPolicy``, a ``HistoryPolicy``) bound to this batch's task."""
    model = getattr(actor, "model", None)
    if isinstance(actor, _Sb3Policy) and callable(getattr(model, "for_task", None)):
        return replace(actor, model=model.for_task(task))
    return actor


WHEELBASE_STEP = 0.25
"""[m] without a saved kernel, each scenario's bicycle has lf = lr = half its ego's median
length rounded to this step, so scenarios of similar cars share a batch and a scenario's
result never depends on the batch it ran in."""


def _ego_length(scenario: Scenario) -> float:
    """The scenario ego's median box length [m], rounded to :data:`WHEELBASE_STEP`."""
    first, stop = scenario.window()
    length = float(np.median(scenario.log.length[first:stop, scenario.ego_column()]))
    return max(round(length / WHEELBASE_STEP), 1) * WHEELBASE_STEP


def _batches(
    scenarios: Sequence[Scenario], batch_size: int, by_length: bool = True
) -> list[list[int]]:
    """Scenario indices grouped so one DrivingTask can run them: same dt and, without a saved
    kernel (``by_length``), the same rounded ego length (:func:`_ego_length`: the default
    kernel's wheelbase); at most ``batch_size`` each. Grouping does not change results: slots
    never interact."""
    groups: dict[tuple[float, float], list[int]] = {}
    for index, scenario in enumerate(scenarios):
        length = _ego_length(scenario) if by_length else 0.0
        groups.setdefault((round(scenario.log.dt, 9), length), []).append(index)
    out = []
    for members in groups.values():
        out.extend(members[i : i + batch_size] for i in range(0, len(members), batch_size))
    return out


def _ray_run(
    actor: Actor,
    scenarios: Sequence[Scenario],
    batches: Sequence[Sequence[int]],
    settings: _RunSettings,
    bar: Any,
) -> dict[int, list[ScenarioResult]]:
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "evaluate: executor='ray' needs the 'ray' package; install it or use executor='local'"
        ) from None
    if not ray.is_initialized():
        ray.init(include_dashboard=False, log_to_driver=False)
    remote = ray.remote(_run_batch)
    actor_ref = ray.put(actor)
    pending = {
        remote.remote(actor_ref, [scenarios[i] for i in batch], list(batch), settings): k
        for k, batch in enumerate(batches)
    }
    out: dict[int, list[ScenarioResult]] = {}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            k = pending.pop(ref)
            out[k] = ray.get(ref)
            bar.update(len(batches[k]))
    return out


def evaluate(
    policy: Any,
    scenarios: Suite | str | os.PathLike[str] | Scenario | DrivingLog | Iterable[Any],
    *,
    thresholds: Thresholds | None = None,
    batch_size: int = 16,
    executor: str = "local",
    action: str | None = None,
    observation: ObservationConfig | None = None,
    steps_per_action: int | None = None,
    kernel_params: Any = None,
    meta_actions: np.ndarray | None = None,
    ttc_horizon: float = 3.0,
    terminate_on_collision: bool = False,
    keep_rollouts: bool = True,
    progress: bool = False,
    features: Sequence[Any] | None = None,
    reactive: ReactiveReplay | None = None,
    egos: Any = "interest",
    start: float | None = None,
    end: float | None = None,
    kernel_name: str | None = None,
) -> Report:
    """Run ``policy`` closed loop on every scenario and check each one's thresholds.

    Args:
        policy: anything :func:`as_actor` accepts.
        scenarios: a :class:`Suite`, a suite file (``.toml``), Scenario(s), or logs: a
            :class:`DrivingLog`, a file of any readable format, a folder, a glob or a list of
            them; each log gives one scenario per ego (``egos``), over the ego's longest
            presence (the whole log when the ego is there throughout).
        thresholds: replaces every scenario's thresholds when given (the limits for bare logs;
            default :class:`Thresholds`, i.e. only "no collision").
        batch_size: B, slots per DrivingTask; scenarios are run in batches of at most B.
        executor: ``"local"`` or ``"ray"`` (batches fan out as Ray tasks; same results).
        action, observation, steps_per_action, meta_actions: the task layout the policy was
            trained on (see :class:`DrivingTask`). Default: the policy's ``task_layout`` (a
            model read by :func:`emdp_drive.layout.load_policy` carries the one it was saved
            with), else continuous actions, the default observation, 1 step per action. An
            option that contradicts the policy's layout raises :class:`ConfigError`.
        kernel_params: the ego kernel's parameters (a ``dt`` field is set to the log's): of
            the kernel ``kernel_name`` (:mod:`emdp_drive.registry`), by default the one
            registered with their class; default: the layout's, else a bicycle with lf = lr =
            half the ego length and the other :class:`BicycleParams` defaults.
        kernel_name: the registered kernel of ``kernel_params``; default: the layout's.
        ttc_horizon: look-ahead of the time-to-collision [s].
        terminate_on_collision: end a rollout at its first collision (App. D, as in
            training). Default False: a collision is counted and the rollout runs on, so every
            policy is scored over the same steps (an episode a collision ends has fewer steps
            to drift over, which would flatter the ADE of policies that collide).
        keep_rollouts: keep each scenario's :class:`Rollout` in the result (for plots).
        progress: show a tqdm progress bar over scenarios.
        features: observation features after the built-in groups
            (:mod:`emdp_drive.features`); default: the ones of the policy's saved layout
            (built-in ones, e.g. ``EgoHistory``, are rebuilt from it), else none.
        reactive: :class:`~emdp_drive.envs.reactive.ReactiveReplay` to run the scenarios with
            reactive replay (the others' displaced poses are what the metrics see); None: the
            pure eMDP.
        egos: which road users of each log are scored (:mod:`emdp_drive.egos`): ``"interest"``
            (default: the dataset's own agents of interest; a simulated log's ego),
            ``"moving"``, ``"all"``, ids, ``{log: ids}`` or a predicate. Suites name their
            egos themselves.
        start, end: with logs, score each ego only between these times [s, the log's clock,
            inclusive] (its longest presence there); None: from the log's first / to its last
            step. Suites and scenarios set their own window.
    """
    actor = as_actor(policy)
    saved = getattr(policy, "task_layout", None)
    if features is None:
        features = (
            () if saved is None else saved.build_features(f"{getattr(policy, 'path', 'policy')}")
        )
    layout = _resolve_layout(
        getattr(policy, "task_layout", None),
        action=action,
        observation=observation,
        steps_per_action=steps_per_action,
        kernel_params=kernel_params,
        kernel_name=kernel_name,
        meta_actions=meta_actions,
    )
    action = layout["action"]
    steps_per_action = layout["steps_per_action"]
    scenario_list, suite_name = _as_scenarios(scenarios, thresholds, egos, start=start, end=end)
    if int(batch_size) < 1:
        raise ConfigError(f"evaluate: 'batch_size' must be >= 1, got {batch_size}")
    if executor not in ("local", "ray"):
        raise ConfigError(f"evaluate: 'executor' must be 'local' or 'ray', got {executor!r}")
    if int(steps_per_action) < 1:
        raise ConfigError(f"evaluate: 'steps_per_action' must be >= 1, got {steps_per_action}")
    size = int(batch_size) if actor.max_batch is None else min(int(batch_size), actor.max_batch)
    batches = _batches(scenario_list, size, by_length=layout["kernel_params"] is None)
    settings = _RunSettings(
        action=action,
        observation=layout["observation"],
        steps_per_action=int(steps_per_action),
        kernel_params=layout["kernel_params"],
        meta_actions=layout["meta_actions"],
        ttc_horizon=float(ttc_horizon),
        terminate_on_collision=bool(terminate_on_collision),
        keep_rollouts=bool(keep_rollouts),
        features=tuple(features),
        reactive=reactive,
        kernel_name=layout["kernel_name"],
    )
    bar = progress_bar(
        progress, total=len(scenario_list), desc=f"eval {actor.name}", unit="scenario"
    )
    try:
        if executor == "ray":
            by_batch = _ray_run(actor, scenario_list, batches, settings, bar)
        else:
            by_batch = {}
            for k, batch in enumerate(batches):
                by_batch[k] = _run_batch(actor, [scenario_list[i] for i in batch], batch, settings)
                bar.update(len(batch))
    finally:
        bar.close()
    results: list[ScenarioResult | None] = [None] * len(scenario_list)
    for k, batch in enumerate(batches):
        for index, result in zip(batch, by_batch[k], strict=True):
            results[index] = result
    return Report(
        policy=actor.name, results=tuple(r for r in results if r is not None), suite=suite_name
    )


def _resolve_layout(saved: Any, **given: Any) -> dict[str, Any]:
    """The task options of one evaluate call: each given one, else the policy's saved layout's,
    else the default; ConfigError when a given one contradicts the saved layout."""
    defaults: dict[str, Any] = {
        "action": "continuous",
        "observation": None,
        "steps_per_action": 1,
        "kernel_params": None,
        "kernel_name": None,
        "meta_actions": None,
    }
    if saved is None:
        return {k: (defaults[k] if v is None else v) for k, v in given.items()}
    stored = saved.evaluate_kwargs()
    out = {}
    for key, value in given.items():
        if value is None:
            out[key] = stored[key]
            continue
        if not _same_option(key, value, stored[key]):
            raise ConfigError(
                f"evaluate: {key}={_show(value)} contradicts the policy's saved task layout "
                f"({key}={_show(stored[key])}; the model was trained with {saved.describe()}); "
                f"leave '{key}' out to use the saved layout"
            )
        out[key] = value
    return out


def _same_option(key: str, value: Any, stored: Any) -> bool:
    if key == "observation":
        return bool(value.resolved(bool(stored.lane_features)) == stored)
    if key == "kernel_params":
        if type(value) is not type(stored):
            return False
        if "dt" in {f.name for f in fields(stored)}:
            value = replace(value, dt=stored.dt)
        return bool(value == stored)
    if key == "meta_actions":
        return stored is not None and np.array_equal(np.asarray(value), stored)
    return bool(value == stored)


def _show(value: Any) -> str:
    return repr(value.tolist() if isinstance(value, np.ndarray) else value)


def _expected_observation_shape(model: Any) -> tuple[int, ...] | None:
    inner = getattr(model, "model", None)
    for candidate in (model, inner):
        if candidate is None:
            continue
        space = getattr(candidate, "observation_space", None)
        shape = getattr(space, "shape", None)
        if shape:
            return tuple(int(n) for n in shape)
        shape = getattr(candidate, "observation_shape", None)
        if shape:
            return tuple(int(n) for n in shape)
    return None


def _check_fits(actor: Any, task: DrivingTask, scenarios: Sequence[Scenario]) -> None:
    """ConfigError (not a crash deep in the model) when a model's input does not match the
    task's observation, naming the sizes and the remedy."""
    model = getattr(actor, "model", None)
    if model is None:
        return
    expected = _expected_observation_shape(model)
    got = task.single_observation_space.shape
    if expected is not None and expected != got:
        layout = getattr(model, "task_layout", None)
        hint = (
            "the model file carries no task layout (saved before layouts were stored): pass "
            "the observation=, action= and kernel_params= it was trained with, or re-save it "
            "with emdp_drive.baselines.training.save_model"
            if layout is None
            else f"its saved layout ({layout.describe()}) does not fit these logs"
        )
        raise ConfigError(
            f"evaluate: the policy {actor.name!r} reads observations of shape {expected}, the "
            f"task of scenario {scenarios[0].name!r} gives {got} ({task.observation_config}); "
            + hint
        )
