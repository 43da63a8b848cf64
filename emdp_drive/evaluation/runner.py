"""Scenario regression testing: scenarios, suites, and a policy run closed loop on them against
their thresholds.

A *scenario* (:class:`Scenario`) is a window ``[start, end]`` [s] of a saved
:class:`~emdp_drive.driving_log.DrivingLog` with one vehicle as the ego; a *suite*
(:class:`Suite`) is a TOML file listing scenarios and their thresholds (:func:`load_suite`; the
suites shipped with the package: :func:`packaged_suites`). Scenarios and their runner live in one
module because each needs the other: :meth:`Scenario.run` evaluates one scenario, and
:func:`evaluate` takes suites, suite files and logs as well as scenarios. :func:`evaluate` runs the eMDP on every scenario -- the ego driven by the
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

import difflib
import os
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._progress import progress_bar
from .._stream import exists, read_bounded
from ..driving_log import DrivingLog
from ..ego_kernel import BicycleParams, KinematicBicycle
from ..egos import EgoSpec, ego_columns
from ..envs.reactive import ReactiveReplay
from ..envs.task import DrivingTask
from ..errors import ConfigError, EmdpError, LogFormatError
from ..layout import build_kernel, kernel_name_for
from ..observation import ObservationConfig
from ..sources.collection import is_many, load_logs
from ..sources.detect import load_log
from .metrics import Metrics, Rollout, Thresholds, compute_metrics
from .policies import Actor, EvalContext, _Sb3Policy, as_actor
from .report import Report, ScenarioResult

__all__ = [
    "PACKAGED_SUITES",
    "SUITE_BYTES",
    "Scenario",
    "Suite",
    "evaluate",
    "load_suite",
    "log_scenarios",
    "packaged_suites",
    "suite_path",
]


_SCENARIO_KEYS = ("name", "log", "ego", "start", "end", "thresholds")


@dataclass(frozen=True, slots=True)
class Scenario:
    """One regression scenario: a window of a log with one ego and its thresholds.

    Attributes:
        name: unique name in its suite (report rows, pytest ids).
        log: the whole recording (a path is read with :func:`~emdp_drive.sources.detect.load_log`
            and becomes ``log_path`` too).
        ego: ego vehicle id (str) or column (int); None = the log's default ego (else column 0).
        start: window start [s] in the log's clock; None = the log's first step.
        end: window end [s] (inclusive); None = the log's last step.
        thresholds: pass/fail limits.
        log_path: the file the log came from (for reports), or None.
        source: where the scenario was defined (``suite.toml: scenario[2]``), for errors.
    """

    name: str
    log: DrivingLog | str | os.PathLike[str] = field(repr=False)
    ego: str | int | None = None
    start: float | None = None
    end: float | None = None
    thresholds: Thresholds = field(default_factory=Thresholds)
    log_path: Path | None = None
    source: str = ""

    def __post_init__(self) -> None:
        if isinstance(self.log, (str, os.PathLike)):
            path = Path(self.log)
            object.__setattr__(self, "log", load_log(path))
            if self.log_path is None:
                object.__setattr__(self, "log_path", path)
        elif not isinstance(self.log, DrivingLog):
            raise ConfigError(
                f"Scenario {self.name!r}: 'log' must be a DrivingLog or a path, got "
                f"{type(self.log).__name__}"
            )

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
                f"{where}: field 'ego' = {str(log.ids[column])!r} is absent at t = {log.times[gap]:g} s "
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


SUITE_BYTES = 16 << 20
"""Bytes a suite file may hold [B] (a suite of a thousand scenarios is a few hundred KB)."""


def _exists(path: Path) -> bool:
    """Whether anything is at ``path``; :class:`ConfigError` for a path that cannot be looked
    at (a name longer than the file system allows)."""
    try:
        return exists(path)
    except LogFormatError as exc:
        raise ConfigError(str(exc)) from None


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


PACKAGED_SUITES = Path(__file__).parent.parent / "suites"
"""Folder of the suites shipped with the package (``suites/NAME/suite.toml``)."""


def packaged_suites() -> list[str]:
    """Names of the suites shipped with the package (``"basic"``)."""
    return sorted(p.parent.name for p in PACKAGED_SUITES.glob("*/suite.toml"))


def suite_path(spec: str | os.PathLike[str]) -> Path:
    """``spec`` as a suite file: an existing path, else the name of a packaged suite
    (:func:`packaged_suites`), which works from any folder."""
    path = Path(spec)
    if not _exists(path) and str(spec) in packaged_suites():
        return PACKAGED_SUITES / str(spec) / "suite.toml"
    return path


def load_suite(path: str | os.PathLike[str]) -> Suite:
    """Read a scenario suite (TOML, layout in the module docstring) and load its logs.

    ``path`` is a suite file or the name of a packaged suite (``"basic"``). Every problem
    raises :class:`ConfigError` naming the file, the scenario and the key, with what to change.
    """
    path = suite_path(path)
    if not _exists(path):
        raise ConfigError(
            f"{path}: no such suite file; pass the path of a suite .toml or the name of a "
            f"packaged suite ({', '.join(packaged_suites())})"
        )
    try:  # a pipe, a device, a folder: named, never opened; a suite is small
        raw = read_bounded(path, SUITE_BYTES, "scenario suite (.toml)")
    except LogFormatError as exc:
        raise ConfigError(str(exc)) from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc}); fix the syntax there") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a UTF-8 text file; a suite is a TOML file") from None
    except RecursionError:  # tomllib recurses once per nested array or inline table
        raise ConfigError(
            f"{path}: arrays or inline tables nested too deeply for the TOML parser; a suite "
            "nests at most a few levels"
        ) from None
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
            if not _exists(log_path):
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


def log_scenarios(
    logs: Sequence[DrivingLog | str | os.PathLike[str]] | str | os.PathLike[str],
    egos: EgoSpec = "interest",
    *,
    thresholds: Thresholds | None = None,
    paths: Sequence[Path | None] | None = None,
    start: float | None = None,
    end: float | None = None,
) -> list[Scenario]:
    """One scenario per ego of every log (egos chosen per log, :mod:`emdp_drive.egos`), each
    over the ego's longest presence in its log (the whole log when it is there throughout;
    presences of a single step are skipped) within ``start``..``end`` [s, the log's clock;
    None: the log's first / last step]. A log with one ego gives a scenario named after its
    file; with several, ``file:ego_id``. ``logs``: :class:`DrivingLog` objects, or paths, a
    folder or a glob (:func:`~emdp_drive.sources.collection.load_logs`). ConfigError when no log
    has an ego there."""
    if isinstance(logs, (str, os.PathLike)):
        logs = load_logs(logs)
    if paths is None and not all(isinstance(log, DrivingLog) for log in logs):
        paths = [None if isinstance(log, DrivingLog) else Path(log) for log in logs]
    logs = [log if isinstance(log, DrivingLog) else load_log(log) for log in logs]
    for key, value in (("start", start), ("end", end)):
        if value is not None and not np.isfinite(float(value)):
            raise ConfigError(f"'{key}' must be a finite time [s], got {value!r}")
    if start is not None and end is not None and float(end) <= float(start):
        raise ConfigError(f"'end' = {end} s must be later than 'start' = {start} s")
    out: list[Scenario] = []
    names: dict[str, int] = {}
    for index, log in enumerate(logs):
        path = paths[index] if paths is not None else None
        if path is None and log.metadata.get("path"):
            path = Path(str(log.metadata["path"]))
        stem = path.stem if path is not None else f"log{index}"
        if path is not None and stem in names and log.metadata.get("scenario"):
            stem = f"{stem}-{log.metadata['scenario']}"  # several scenarios of one file
        columns = ego_columns(log, egos, index=index, count=len(logs))
        for column in columns:
            runs = _clipped(log, log.presence_intervals(column), start, end)
            if not runs:
                continue
            first, stop = max(runs, key=lambda run: run[1] - run[0])
            if stop - first < 2:
                continue
            name = stem if len(columns) == 1 else f"{stem}:{log.ids[column]}"
            if name in names:
                names[name] += 1
                name = f"{name}#{names[name]}"
            else:
                names[name] = 0
            times = log.times
            out.append(
                Scenario(
                    name=name,
                    log=log,
                    ego=str(log.ids[column]),
                    start=round(float(times[first]), 9),
                    end=round(float(times[stop - 1]), 9),
                    thresholds=thresholds or Thresholds(),
                    log_path=path,
                )
            )
    if not out:
        within = "" if start is None and end is None else f" between {_window_text(start, end)}"
        raise ConfigError(
            f"no scenario: egos={egos!r} picks no road user present for 2 steps{within} in the "
            f"{len(logs)} log(s) ({_presence_summary(logs, egos)}); try egos='all', another "
            "ego or a wider window"
        )
    return out


def _clipped(
    log: DrivingLog, runs: Sequence[tuple[int, int]], start: float | None, end: float | None
) -> list[tuple[int, int]]:
    """The presence runs ``[first, stop)`` [steps] cut to ``start``..``end`` [s, inclusive]."""
    if start is None and end is None:
        return list(runs)
    low = 0 if start is None else int(np.ceil((float(start) - log.t0) / log.dt - 1e-6))
    high = (
        log.num_steps if end is None else int(np.floor((float(end) - log.t0) / log.dt + 1e-6)) + 1
    )
    cut = [(max(a, low), min(b, high)) for a, b in runs]
    return [(a, b) for a, b in cut if b > a]


def _window_text(start: float | None, end: float | None) -> str:
    return f"{'the start' if start is None else f'{start:g} s'} and " + (
        "the end" if end is None else f"{end:g} s"
    )


def _presence_summary(logs: Sequence[DrivingLog], egos: EgoSpec) -> str:
    """Where the chosen egos are, for the error of an empty selection: the first log's."""
    log = logs[0]
    try:
        columns = ego_columns(log, egos, index=0, count=len(logs))
    except ConfigError:
        columns = []
    times = log.times
    span = f"the first log spans {log.t0:g}..{log.t0 + log.duration:g} s"
    shown = []
    for column in columns[:3]:
        runs = log.presence_intervals(column)
        text = ", ".join(f"{times[a]:g}..{times[b - 1]:g} s" for a, b in runs) or "never"
        shown.append(f"{str(log.ids[column])!r} is there {text}")
    return "; ".join([span, *shown])


def _as_scenarios(
    target: Any,
    thresholds: Thresholds | None,
    egos: EgoSpec = "interest",
    *,
    start: float | None = None,
    end: float | None = None,
) -> tuple[list[Scenario], str | None]:
    """Normalise the ``suite | logs`` argument of :func:`evaluate`: suites and scenarios as
    they are; logs, files of any readable format, folders and globs as :func:`log_scenarios`
    with ``egos``, ``start`` and ``end``."""
    windowed = start is not None or end is not None

    def no_window(what: str) -> None:
        if windowed:
            raise ConfigError(
                f"'start'/'end' apply to logs; {what} sets each scenario's own window (its "
                "'start'/'end' keys)"
            )

    if isinstance(target, Suite):
        no_window(f"suite {target.name!r}")
        return list(target.scenarios), target.name
    if (
        isinstance(target, (str, os.PathLike))
        and not is_many(target)
        and suite_path(target).suffix == ".toml"
    ):
        no_window(f"the suite {target}")
        suite = load_suite(target)
        return list(suite.scenarios), suite.name
    items = (
        [target] if isinstance(target, (Scenario, DrivingLog, str, os.PathLike)) else list(target)
    )
    if not items:
        raise ConfigError("evaluate: no scenarios; pass a suite, scenarios or logs")
    out: list[Scenario] = []
    logs: list[DrivingLog] = []
    for index, item in enumerate(items):
        if isinstance(item, Scenario):
            no_window(f"scenario {item.name!r}")
            out.append(item if thresholds is None else replace(item, thresholds=thresholds))
            continue
        if isinstance(item, (str, os.PathLike)):
            many = is_many(item)
            if many and (Path(item) / "suite.toml").is_file():
                no_window(f"the suite {Path(item) / 'suite.toml'}")
                out.extend(_as_scenarios(load_suite(Path(item) / "suite.toml"), thresholds)[0])
                continue
            if not many and not _exists(Path(item)):
                close = difflib.get_close_matches(str(item), packaged_suites(), n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise ConfigError(
                    f"{item}: no such file, folder or packaged suite; {hint}pass a suite .toml, "
                    f"a log file, a folder or a quoted glob of logs, or a packaged suite "
                    f"({', '.join(packaged_suites())})"
                )
            logs.extend(load_logs(item))
        elif isinstance(item, DrivingLog):
            logs.append(item)
        else:
            raise ConfigError(
                f"evaluate: item {index} is a {type(item).__name__}; pass Scenario, DrivingLog, a "
                "log file, a folder or glob of them, or a .toml suite"
            )
    if logs:
        out.extend(log_scenarios(logs, egos, thresholds=thresholds, start=start, end=end))
    return out, None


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
