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
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..core import counter_uniform
from ..ego_kernel import BicycleParams, KinematicBicycle
from ..envs.task import DrivingTask
from ..errors import ConfigError, EmdpError
from ..log_replay import DrivingLog, load_log
from ..observation import ObservationConfig
from ..road import RoadGeometry
from .metrics import Check, Metrics, Rollout, Thresholds, compute_metrics

__all__ = [
    "Actor",
    "ConstantVelocity",
    "EvalContext",
    "ExpertReplay",
    "ObservationPolicy",
    "PlannerInput",
    "RandomPolicy",
    "Report",
    "Scenario",
    "ScenarioResult",
    "Suite",
    "as_actor",
    "evaluate",
    "load_suite",
    "packaged_suites",
    "planner",
    "suite_path",
]

_SCENARIO_KEYS = ("name", "log", "ego", "start", "end", "thresholds")


# --------------------------------------------------------------------------------------------
# Scenarios and suites
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Scenario:
    """One regression scenario: a window of a log with one ego and its thresholds.

    Attributes:
        name: unique name in its suite (report rows, pytest ids).
        log: the whole recording.
        ego: ego vehicle id (str) or column (int); None = the log's default ego (else column 0).
        start: window start [s] in the log's clock; None = the log's first step.
        end: window end [s] (inclusive); None = the log's last step.
        thresholds: pass/fail limits.
        log_path: the file the log came from (for reports), or None.
        source: where the scenario was defined (``suite.toml: scenario[2]``), for errors.
    """

    name: str
    log: DrivingLog
    ego: str | int | None = None
    start: float | None = None
    end: float | None = None
    thresholds: Thresholds = field(default_factory=Thresholds)
    log_path: Path | None = None
    source: str = ""

    def window(self) -> tuple[int, int]:
        """The log steps ``[first, stop)`` of the window; ConfigError if it is not usable."""
        where = self.source or f"scenario {self.name!r}"
        log = self.log
        first = 0 if self.start is None else round((self.start - log.t0) / log.dt)
        last = log.num_steps - 1 if self.end is None else round((self.end - log.t0) / log.dt)
        span = f"{log.t0:g}..{log.t0 + log.duration:g} s"
        if not 0 <= first < log.num_steps:
            raise ConfigError(
                f"{where}: field 'start' = {self.start} s lies outside the log ({span})"
            )
        if not 0 <= last < log.num_steps:
            raise ConfigError(f"{where}: field 'end' = {self.end} s lies outside the log ({span})")
        if last - first < 1:
            raise ConfigError(
                f"{where}: fields 'start'/'end' leave {last - first + 1} step(s); a scenario needs at "
                f"least 2 steps of {log.dt:g} s (make 'end' later than 'start')"
            )
        column = self.ego_column()
        present = log.valid[first : last + 1, column]
        if not present.all():
            gap = first + int(np.argmin(present))
            raise ConfigError(
                f"{where}: field 'ego' = {log.ids[column]!r} is absent at t = {log.times[gap]:g} s "
                f"inside the window; choose 'start'/'end' within its presence "
                f"({self._presence_text(column)})"
            )
        return first, last + 1

    def ego_column(self) -> int:
        """The log column of the ego."""
        where = self.source or f"scenario {self.name!r}"
        if self.ego is None:
            return 0 if self.log.ego is None else int(self.log.ego)
        try:
            return self.log.index_of(self.ego)
        except ConfigError as exc:  # its message starts with "field 'ego': "
            raise ConfigError(f"{where}: {exc}") from None

    def _presence_text(self, column: int) -> str:
        times = self.log.times
        runs = self.log.presence_intervals(column)
        return ", ".join(f"{times[a]:g}..{times[b - 1]:g} s" for a, b in runs) or "never"

    def sub_log(self) -> DrivingLog:
        """The window as a log of its own whose default ego is the scenario's ego."""
        first, stop = self.window()
        return replace(self.log.slice_steps(first, stop), ego=self.ego_column())

    @property
    def ego_id(self) -> str:
        """The ego's vehicle id."""
        return str(self.log.ids[self.ego_column()])

    def run(self, policy: Any, **options: Any) -> ScenarioResult:
        """Evaluate ``policy`` on this scenario alone (see :func:`evaluate` for ``options``)."""
        return evaluate(policy, [self], **options).results[0]


@dataclass(frozen=True, slots=True)
class Suite:
    """Scenarios read from a suite file.

    Attributes:
        name: the suite's name (``[suite] name``, else the file's folder name).
        scenarios: the scenarios, in file order.
        path: the suite file, or None when built in memory.
    """

    name: str
    scenarios: tuple[Scenario, ...]
    path: Path | None = None

    def __iter__(self):
        return iter(self.scenarios)

    def __len__(self) -> int:
        return len(self.scenarios)

    def __getitem__(self, name: str) -> Scenario:
        for scenario in self.scenarios:
            if scenario.name == name:
                return scenario
        raise KeyError(f"suite {self.name!r} has no scenario {name!r}")

    @classmethod
    def packaged(cls, name: str = "basic") -> Suite:
        """A suite shipped with the package, by name (:func:`packaged_suites`)."""
        if name not in packaged_suites():
            raise ConfigError(
                f"no packaged suite {name!r}; the packaged suites are {', '.join(packaged_suites())}"
            )
        return load_suite(name)


def _number(value: Any, where: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}: field {key!r} must be a number of seconds, got {value!r}")
    if not np.isfinite(float(value)):
        raise ConfigError(
            f"{where}: field {key!r} must be a finite number of seconds, got {value!r}; give a "
            "time in the log's clock or leave the key out"
        )
    return float(value)


def _threshold_table(table: Mapping[str, Any], label: str) -> dict[str, Any]:
    """``table`` with integers as floats (TOML integers are unbounded, NumPy's checks are not);
    ConfigError naming the key when one does not fit a float."""
    out = dict(table)
    for key, value in table.items():
        if isinstance(value, int) and not isinstance(value, bool):
            try:
                out[key] = float(value)
            except OverflowError:
                raise ConfigError(
                    f"{label}: field {key!r} = {value} is too large for a number"
                ) from None
    return out


PACKAGED_SUITES = Path(__file__).parent / "suites"
"""Folder of the suites shipped with the package (``suites/NAME/suite.toml``)."""


def packaged_suites() -> list[str]:
    """Names of the suites shipped with the package (``"basic"``)."""
    return sorted(p.parent.name for p in PACKAGED_SUITES.glob("*/suite.toml"))


def suite_path(spec: str | os.PathLike[str]) -> Path:
    """``spec`` as a suite file: an existing path, else the name of a packaged suite
    (:func:`packaged_suites`), which works from any folder."""
    path = Path(spec)
    if not path.exists() and str(spec) in packaged_suites():
        return PACKAGED_SUITES / str(spec) / "suite.toml"
    return path


def load_suite(path: str | os.PathLike[str]) -> Suite:
    """Read a scenario suite (TOML, layout in the module docstring) and load its logs.

    ``path`` is a suite file or the name of a packaged suite (``"basic"``). Every problem
    raises :class:`ConfigError` naming the file, the scenario and the key, with what to change.
    """
    path = suite_path(path)
    if not path.is_file():
        raise ConfigError(
            f"{path}: no such suite file; pass the path of a suite .toml or the name of a "
            f"packaged suite ({', '.join(packaged_suites())})"
        )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc}); fix the syntax there") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a UTF-8 text file; a suite is a TOML file") from None
    unknown = sorted(set(data) - {"suite", "scenario"})
    if unknown:
        raise ConfigError(
            f"{path}: unknown top-level key {unknown[0]!r}; a suite has a [suite] table and "
            "[[scenario]] tables"
        )
    header = data.get("suite", {})
    if not isinstance(header, dict):
        raise ConfigError(f"{path}: 'suite' must be a table ([suite])")
    bad = sorted(set(header) - {"name", "thresholds"})
    if bad:
        raise ConfigError(f"{path}: [suite] has unknown key {bad[0]!r}; allowed: name, thresholds")
    name = header.get("name", path.parent.name)
    if not isinstance(name, str):
        raise ConfigError(f"{path}: [suite] field 'name' must be a string")
    defaults_table = header.get("thresholds", {})
    if not isinstance(defaults_table, dict):
        raise ConfigError(f"{path}: [suite.thresholds] must be a table of threshold = number")
    defaults = Thresholds.from_mapping(
        _threshold_table(defaults_table, f"{path}: [suite.thresholds]"),
        f"{path}: [suite.thresholds]",
    )
    entries = data.get("scenario")
    if not entries:
        raise ConfigError(
            f'{path}: no scenarios; add [[scenario]] tables with at least log = "file.npz"'
        )
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise ConfigError(f"{path}: 'scenario' must be an array of tables ([[scenario]])")
    logs: dict[Path, DrivingLog] = {}
    scenarios: list[Scenario] = []
    names: set[str] = set()
    for index, entry in enumerate(entries):
        label = f"{path}: scenario[{index}]"
        if isinstance(entry.get("name"), str):
            label += f" ({entry['name']!r})"
        unknown = sorted(set(entry) - set(_SCENARIO_KEYS))
        if unknown:
            raise ConfigError(
                f"{label}: unknown key {unknown[0]!r}; allowed keys are {', '.join(_SCENARIO_KEYS)}"
            )
        if "log" not in entry:
            raise ConfigError(
                f"{label}: missing key 'log'; give the log file, e.g. log = \"run.npz\""
            )
        if not isinstance(entry["log"], str):
            raise ConfigError(f"{label}: field 'log' must be a path string")
        log_path = (path.parent / entry["log"]).resolve()
        if log_path not in logs:
            if not log_path.is_file():
                raise ConfigError(
                    f"{label}: field 'log' = {entry['log']!r}: no such file {log_path} (paths are "
                    "relative to the suite file)"
                )
            try:
                logs[log_path] = load_log(log_path)
            except EmdpError as exc:
                raise ConfigError(f"{label}: field 'log': {exc}") from None
        scenario_name = entry.get("name", Path(entry["log"]).stem)
        if not isinstance(scenario_name, str) or not scenario_name:
            raise ConfigError(f"{label}: field 'name' must be a non-empty string")
        if scenario_name in names:
            raise ConfigError(
                f"{label}: duplicate scenario name {scenario_name!r}; names must be unique"
            )
        names.add(scenario_name)
        ego = entry.get("ego")
        if ego is not None and (isinstance(ego, bool) or not isinstance(ego, (str, int))):
            raise ConfigError(
                f"{label}: field 'ego' must be a vehicle id string or a column number"
            )
        start = None if "start" not in entry else _number(entry["start"], label, "start")
        end = None if "end" not in entry else _number(entry["end"], label, "end")
        overrides = entry.get("thresholds", {})
        if not isinstance(overrides, dict):
            raise ConfigError(
                f"{label}: [scenario.thresholds] must be a table of threshold = number"
            )
        thresholds = defaults.merged(
            _threshold_table(overrides, f"{label}: thresholds"), f"{label}: thresholds"
        )
        scenario = Scenario(
            name=scenario_name,
            log=logs[log_path],
            ego=ego,
            start=start,
            end=end,
            thresholds=thresholds,
            log_path=log_path,
            source=label,
        )
        scenario.window()  # fail now, naming the file, rather than mid-evaluation
        scenarios.append(scenario)
    return Suite(name=name, scenarios=tuple(scenarios), path=path)


def _as_scenarios(target: Any, thresholds: Thresholds | None) -> tuple[list[Scenario], str | None]:
    """Normalise the ``suite | logs`` argument of :func:`evaluate`."""
    if isinstance(target, Suite):
        return list(target.scenarios), target.name
    if isinstance(target, (str, os.PathLike)) and suite_path(target).suffix == ".toml":
        suite = load_suite(target)
        return list(suite.scenarios), suite.name
    items = (
        [target] if isinstance(target, (Scenario, DrivingLog, str, os.PathLike)) else list(target)
    )
    if not items:
        raise ConfigError("evaluate: no scenarios; pass a suite, scenarios or logs")
    out = []
    for index, item in enumerate(items):
        if isinstance(item, Scenario):
            out.append(item if thresholds is None else replace(item, thresholds=thresholds))
            continue
        log_path = None
        if isinstance(item, (str, os.PathLike)):
            log_path = Path(item)
            item = load_log(item)
        if not isinstance(item, DrivingLog):
            raise ConfigError(
                f"evaluate: item {index} is a {type(item).__name__}; pass Scenario, DrivingLog or a "
                "path to a .npz log / .toml suite"
            )
        name = log_path.stem if log_path is not None else f"log{index}"
        out.append(
            Scenario(name=name, log=item, thresholds=thresholds or Thresholds(), log_path=log_path)
        )
    return out, None


# --------------------------------------------------------------------------------------------
# Policies
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class PlannerInput:
    """What a planner sees at one step, batched over B slots (the past only, never the future).

    Attributes:
        ego: ``[B, 4]`` simulated ego (x [m], y [m], heading [rad], speed [m/s]).
        ego_length: ``[B]`` [m]. ego_width: ``[B]`` [m].
        others: name -> ``[B, N]`` replayed vehicles now (x, y, heading, speed, length, width,
            valid).
        expert_history: ``[B, T, 4]`` the logged expert ego from the scenario start up to and
            including the current step; later entries are zero.
        history_valid: ``[B, T]`` bool, which entries of ``expert_history`` are filled.
        step: ``[B]`` steps since the scenario start.
        time: ``[B]`` seconds since the scenario start.
        dt: step [s].
        params: the ego kernel's parameters (to turn physical commands into normalised ones
            with :meth:`normalise`).
    """

    ego: np.ndarray
    ego_length: np.ndarray
    ego_width: np.ndarray
    others: Mapping[str, np.ndarray]
    expert_history: np.ndarray
    history_valid: np.ndarray
    step: np.ndarray
    time: np.ndarray
    dt: float
    params: BicycleParams

    def normalise(self, physical: np.ndarray) -> np.ndarray:
        """Physical (acceleration [m/s^2], steering [rad]) ``[B, 2]`` -> normalised [-1, 1]."""
        return KinematicBicycle(self.params).normalise_action(physical)


@dataclass(frozen=True, slots=True)
class EvalContext:
    """What an :class:`Actor` may read at a step.

    Attributes:
        task: the batched driving task (its ``sim`` holds the stitched state).
        scenario_index: ``[B]`` index of each slot's scenario in the evaluated list.
        step: ``[B]`` steps since each scenario's start.
    """

    task: DrivingTask
    scenario_index: np.ndarray
    step: np.ndarray

    def planner_input(self) -> PlannerInput:
        """The :class:`PlannerInput` of the current state (expert future masked out)."""
        sim = self.task.sim
        history = sim.demos.responsive[sim.episode]  # [B, T, 4]
        filled = np.arange(history.shape[1])[None, :] <= self.step[:, None]
        dt = self.task.kernel.params.dt
        return PlannerInput(
            ego=sim.responsive.copy(),
            ego_length=np.asarray(sim.episode_info["ego_length"], np.float64).copy(),
            ego_width=np.asarray(sim.episode_info["ego_width"], np.float64).copy(),
            others={k: v.copy() for k, v in sim.unresponsive.items()},
            expert_history=np.where(filled[..., None], history, 0.0),
            history_valid=filled,
            step=self.step.copy(),
            time=self.step * dt,
            dt=dt,
            params=self.task.kernel.params,
        )


@runtime_checkable
class Actor(Protocol):
    """A policy as :func:`evaluate` runs it: ``actor(context) -> action`` for every slot.

    The action is what :meth:`DrivingTask.physical_action` accepts: ``[B, 2]`` normalised
    (acceleration, steering) or ``[B]`` discrete indices. ``max_batch`` caps B (1 for policies
    that take one observation at a time).
    """

    name: str
    max_batch: int | None

    def __call__(self, context: EvalContext) -> np.ndarray: ...


@dataclass(frozen=True)
class ExpertReplay:
    """Track the logged expert from the simulated state (``DrivingTask.expert_action``)."""

    name: str = "expert"
    max_batch: int | None = None

    def __call__(self, context: EvalContext) -> np.ndarray:
        task = context.task
        if task.action_kind != "continuous":
            raise ConfigError(
                "ExpertReplay: needs action='continuous' (it outputs continuous actions)"
            )
        return np.array(task.expert_action(), np.float32)


@dataclass(frozen=True)
class ConstantVelocity:
    """Hold speed and heading: action 0 (the idle meta-action for discrete tasks)."""

    name: str = "constant-velocity"
    max_batch: int | None = None

    def __call__(self, context: EvalContext) -> np.ndarray:
        task = context.task
        if task.action_kind == "continuous":
            return np.zeros((task.num_slots, 2), np.float32)
        idle = np.flatnonzero(np.all(task.meta_actions == 0, axis=1))
        if idle.size == 0:
            raise ConfigError("ConstantVelocity: the meta-action set has no idle (0, 0) action")
        return np.full(task.num_slots, int(idle[0]), np.int64)


@dataclass(frozen=True)
class RandomPolicy:
    """Uniform random actions, a reproducible stream per (seed, scenario, step).

    Draws come from :func:`emdp_drive.core.counter_uniform` keyed by ``SeedSequence([seed,
    scenario index])``, so a scenario's actions do not depend on the batch it ran in.
    """

    seed: int = 0
    name: str = "random"
    max_batch: int | None = None

    def _keys(self, scenario_index: np.ndarray) -> np.ndarray:
        return np.array(
            [
                np.random.SeedSequence([self.seed, int(i)]).generate_state(1, np.uint64)[0]
                for i in scenario_index
            ],
            np.uint64,
        )

    def __call__(self, context: EvalContext) -> np.ndarray:
        task = context.task
        keys = self._keys(context.scenario_index)
        counter = context.step.astype(np.uint64) * np.uint64(2)
        first = counter_uniform(keys, counter)
        if task.action_kind == "discrete":
            return np.minimum(
                (first * len(task.meta_actions)).astype(np.int64), len(task.meta_actions) - 1
            )
        second = counter_uniform(keys, counter + np.uint64(1))
        return (np.stack([first, second], axis=-1) * 2.0 - 1.0).astype(np.float32)


@dataclass(frozen=True)
class ObservationPolicy:
    """A function of observations: ``fn(obs [B, F]) -> action [B, A]`` (or ``[F] -> [A]``
    with ``batched=False``, which evaluates one scenario per batch)."""

    fn: Callable[[np.ndarray], Any]
    batched: bool = True
    name: str = "callable"

    @property
    def max_batch(self) -> int | None:
        return None if self.batched else 1

    def __call__(self, context: EvalContext) -> np.ndarray:
        obs = context.task.observe().copy()
        if self.batched:
            return np.asarray(self.fn(obs))
        return np.asarray(self.fn(obs[0]))[None]


@dataclass(frozen=True)
class _Sb3Policy:
    """An SB3 model: ``model.predict(obs [B, F], deterministic=True)[0]``."""

    model: Any
    deterministic: bool = True
    name: str = "sb3"
    max_batch: int | None = None

    def __call__(self, context: EvalContext) -> np.ndarray:
        action, _ = self.model.predict(
            context.task.observe().copy(), deterministic=self.deterministic
        )
        return np.asarray(action)


@dataclass(frozen=True)
class _PlannerPolicy:
    fn: Callable[[PlannerInput], Any]
    name: str = "planner"
    max_batch: int | None = None

    def __call__(self, context: EvalContext) -> np.ndarray:
        return np.asarray(self.fn(context.planner_input()))


def planner(fn: Callable[[PlannerInput], Any]) -> _PlannerPolicy:
    """Mark ``fn(PlannerInput) -> normalised action [B, 2]`` as a planner (usable as a decorator)."""
    if not callable(fn):
        raise ConfigError(f"planner: expected a function of PlannerInput, got {type(fn).__name__}")
    return _PlannerPolicy(fn, name=getattr(fn, "__name__", "planner"))


REFERENCE_POLICIES: dict[str, Callable[[], Actor]] = {
    "expert": ExpertReplay,
    "constant-velocity": ConstantVelocity,
    "random": RandomPolicy,
}
"""The built-in reference policies by their CLI names."""


def as_actor(policy: Any) -> Actor:
    """Adapt ``policy`` to an :class:`Actor`.

    Accepts an Actor (including the reference policies and :func:`planner` results), a
    reference policy name (``"expert"``, ``"constant-velocity"``, ``"random"``), an object with
    ``.predict`` (SB3 models) or a callable of batched observations.
    """
    if isinstance(policy, str):
        if policy not in REFERENCE_POLICIES:
            raise ConfigError(
                f"unknown policy {policy!r}; use one of {', '.join(REFERENCE_POLICIES)} or pass a "
                "callable / SB3 model"
            )
        return REFERENCE_POLICIES[policy]()
    if isinstance(
        policy,
        (
            ExpertReplay,
            ConstantVelocity,
            RandomPolicy,
            ObservationPolicy,
            _Sb3Policy,
            _PlannerPolicy,
        ),
    ):
        return policy
    if callable(getattr(policy, "predict", None)):
        name = getattr(policy, "name", None)
        return _Sb3Policy(policy, name=name if isinstance(name, str) else type(policy).__name__)
    if callable(policy):
        return ObservationPolicy(policy, name=getattr(policy, "__name__", type(policy).__name__))
    raise ConfigError(
        f"policy of type {type(policy).__name__} is neither callable nor has .predict; pass a "
        "function obs -> action, an SB3 model, planner(fn) or a reference policy name"
    )


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ScenarioResult:
    """The outcome of one scenario.

    Attributes:
        name: the scenario's name.
        ego_id: the ego vehicle's id.
        metrics: every :class:`~emdp_drive.evaluation.metrics.Metrics` summary as a float.
        checks: the threshold checks.
        passed: every check passed.
        termination: ``"end"`` (the window's last step), ``"collision"`` or another term name.
        steps: simulated steps.
        rollout: the B = 1 rollout (for plots and clips), or None when not kept.
        road: the log's road geometry, or None.
        log_path: where the log came from, or None.
        agent_type: ``[N]`` the kind of each road user of the log
            (:attr:`~emdp_drive.log_replay.DrivingLog.agent_type`), for plots and clips; None
            means all vehicles.
        log_start: the scenario's first step in the log's clock [s] (rollout step k is at
            ``log_start + k * dt``).
    """

    name: str
    ego_id: str
    metrics: dict[str, float]
    checks: tuple[Check, ...]
    passed: bool
    termination: str
    steps: int
    rollout: Rollout | None = None
    road: RoadGeometry | None = None
    log_path: Path | None = None
    agent_type: np.ndarray | None = None
    log_start: float = 0.0

    @property
    def failures(self) -> tuple[Check, ...]:
        """The checks that failed."""
        return tuple(c for c in self.checks if not c.passed)

    def __repr__(self) -> str:
        # short on purpose: pytest prints it under a failed `assert result.passed`
        if self.passed:
            return f"<ScenarioResult {self.name}: PASS>"
        broken = ", ".join(
            f"{c.name} ({c.metric}={c.value:.3g}, limit {c.limit:.3g})" for c in self.failures
        )
        return f"<ScenarioResult {self.name}: FAIL {broken}; ended by {self.termination}>"


@dataclass(frozen=True, slots=True)
class Report:
    """All scenario results of one :func:`evaluate` call.

    Attributes:
        policy: the policy's name.
        results: one per scenario, in input order.
        suite: the suite's name, or None.
    """

    policy: str
    results: tuple[ScenarioResult, ...]
    suite: str | None = None

    @property
    def passed(self) -> bool:
        """Every scenario passed."""
        return all(r.passed for r in self.results)

    @property
    def failed(self) -> tuple[ScenarioResult, ...]:
        """The scenarios that failed."""
        return tuple(r for r in self.results if not r.passed)

    def __getitem__(self, name: str) -> ScenarioResult:
        for result in self.results:
            if result.name == name:
                return result
        raise KeyError(f"no scenario {name!r} in the report")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-friendly summary: every value a number, booleans and strings where named.

        Non-finite values are JSON ``null`` (strict JSON has no infinity). The convention:
        ``null`` stands for +inf, "never" or "nothing there": ``collision_time`` with no
        collision, ``min_ttc`` with no conflict within the horizon, ``min_gap`` with no other
        vehicle, and a check's ``limit`` that is not set. No metric is -inf; NaN (undefined)
        is null as well. ``json.dumps(report.to_dict(), allow_nan=False)`` never fails.
        """

        def clean(value: float) -> float | None:
            return float(value) if np.isfinite(value) else None

        return {
            "policy": self.policy,
            "suite": self.suite,
            "passed": self.passed,
            "scenarios": [
                {
                    "name": r.name,
                    "ego": r.ego_id,
                    "passed": r.passed,
                    "termination": r.termination,
                    "steps": r.steps,
                    "metrics": {k: clean(v) for k, v in r.metrics.items()},
                    "checks": [
                        {
                            "name": c.name,
                            "metric": c.metric,
                            "value": clean(c.value),
                            "limit": clean(c.limit),
                            "passed": c.passed,
                        }
                        for c in r.checks
                    ],
                }
                for r in self.results
            ],
        }

    def summary(self) -> str:
        """One line per scenario: PASS/FAIL and the failed checks."""
        lines = []
        for r in self.results:
            status = "PASS" if r.passed else "FAIL"
            detail = "; ".join(f"{c.name}: {c.value:.3g} vs {c.limit:.3g}" for c in r.failures)
            lines.append(f"{status} {r.name}" + (f" ({detail})" if detail else ""))
        total = len(self.results)
        lines.append(f"{total - len(self.failed)}/{total} scenarios passed ({self.policy})")
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _RunSettings:
    """Options shared by every batch of one evaluate call (picklable for Ray workers)."""

    action: str
    observation: ObservationConfig | None
    steps_per_action: int
    kernel_params: BicycleParams | None
    meta_actions: np.ndarray | None
    ttc_horizon: float
    terminate_on_collision: bool
    keep_rollouts: bool


def _run_batch(
    actor: Actor, scenarios: Sequence[Scenario], indices: Sequence[int], settings: _RunSettings
) -> list[ScenarioResult]:
    """Run one batch of scenarios closed loop in a single B-slot DrivingTask."""
    sub_logs = [s.sub_log() for s in scenarios]
    batch = len(sub_logs)
    kernel = None
    if settings.kernel_params is not None:
        kernel = KinematicBicycle(replace(settings.kernel_params, dt=sub_logs[0].dt))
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
    )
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
            )
        )
    return out


def _batches(scenarios: Sequence[Scenario], batch_size: int) -> list[list[int]]:
    """Scenario indices grouped so one DrivingTask can run them: same dt and ego length (the
    default kernel's wheelbase), at most ``batch_size`` each. Grouping does not change results:
    slots never interact."""
    groups: dict[tuple[float, float], list[int]] = {}
    for index, scenario in enumerate(scenarios):
        first, stop = scenario.window()
        column = scenario.ego_column()
        length = float(np.median(scenario.log.length[first:stop, column]))
        groups.setdefault((round(scenario.log.dt, 9), round(length, 3)), []).append(index)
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
    kernel_params: BicycleParams | None = None,
    meta_actions: np.ndarray | None = None,
    ttc_horizon: float = 3.0,
    terminate_on_collision: bool = True,
    keep_rollouts: bool = True,
    progress: bool = False,
) -> Report:
    """Run ``policy`` closed loop on every scenario and check each one's thresholds.

    Args:
        policy: anything :func:`as_actor` accepts.
        scenarios: a :class:`Suite`, a suite file (``.toml``), Scenario(s), or logs /
            ``.npz`` paths (each becomes one scenario: its default ego over the whole log).
        thresholds: replaces every scenario's thresholds when given (the limits for bare logs;
            default :class:`Thresholds`, i.e. only "no collision").
        batch_size: B, slots per DrivingTask; scenarios are run in batches of at most B.
        executor: ``"local"`` or ``"ray"`` (batches fan out as Ray tasks; same results).
        action, observation, steps_per_action, meta_actions: the task layout the policy was
            trained on (see :class:`DrivingTask`). Default: the policy's ``task_layout`` (a
            model read by :func:`emdp_drive.layout.load_policy` carries the one it was saved
            with), else continuous actions, the default observation, 1 step per action. An
            option that contradicts the policy's layout raises :class:`ConfigError`.
        kernel_params: the ego kernel (its dt is set to the log's); default: the layout's, else
            lf = lr = half the ego length and the other :class:`BicycleParams` defaults.
        ttc_horizon: look-ahead of the time-to-collision [s].
        terminate_on_collision: end a rollout at its first collision (App. D), as in training.
        keep_rollouts: keep each scenario's :class:`Rollout` in the result (for plots).
        progress: show a tqdm progress bar over scenarios.
    """
    actor = as_actor(policy)
    layout = _resolve_layout(
        getattr(policy, "task_layout", None),
        action=action,
        observation=observation,
        steps_per_action=steps_per_action,
        kernel_params=kernel_params,
        meta_actions=meta_actions,
    )
    action = layout["action"]
    steps_per_action = layout["steps_per_action"]
    scenario_list, suite_name = _as_scenarios(scenarios, thresholds)
    if int(batch_size) < 1:
        raise ConfigError(f"evaluate: 'batch_size' must be >= 1, got {batch_size}")
    if executor not in ("local", "ray"):
        raise ConfigError(f"evaluate: 'executor' must be 'local' or 'ray', got {executor!r}")
    if int(steps_per_action) < 1:
        raise ConfigError(f"evaluate: 'steps_per_action' must be >= 1, got {steps_per_action}")
    size = int(batch_size) if actor.max_batch is None else min(int(batch_size), actor.max_batch)
    batches = _batches(scenario_list, size)
    settings = _RunSettings(
        action=action,
        observation=layout["observation"],
        steps_per_action=int(steps_per_action),
        kernel_params=layout["kernel_params"],
        meta_actions=layout["meta_actions"],
        ttc_horizon=float(ttc_horizon),
        terminate_on_collision=bool(terminate_on_collision),
        keep_rollouts=bool(keep_rollouts),
    )
    bar = _progress_bar(progress, total=len(scenario_list), desc=f"eval {actor.name}")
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
        return bool(replace(value, dt=stored.dt) == stored)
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


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _progress_bar(enabled: bool, **kwargs: Any) -> Any:
    if not enabled:
        return _NoBar()
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return _NoBar()
    return tqdm(unit="scenario", **kwargs)
