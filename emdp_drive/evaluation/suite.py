"""Scenarios and suites: the TOML suite format (see :mod:`emdp_drive.evaluation.runner` for the
layout), its validation, and the suites shipped with the package."""

from __future__ import annotations

import difflib
import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._stream import exists, read_bounded
from ..egos import EgoSpec, ego_columns
from ..errors import ConfigError, EmdpError, LogFormatError
from ..log_replay import DrivingLog, load_log
from .metrics import Thresholds

if TYPE_CHECKING:
    from .report import ScenarioResult

_SCENARIO_KEYS = ("name", "log", "ego", "start", "end", "thresholds")


@dataclass(frozen=True, slots=True)
class Scenario:
    """One regression scenario: a window of a log with one ego and its thresholds.

    Attributes:
        name: unique name in its suite (report rows, pytest ids).
        log: the whole recording (a path is read with :func:`~emdp_drive.log_replay.load_log`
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
        from .runner import evaluate  # the runner imports this module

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
    from ..sources.collection import load_logs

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
    from ..sources.collection import is_many, load_logs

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
