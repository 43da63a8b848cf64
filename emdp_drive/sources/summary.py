"""Facts about a :class:`~emdp_drive.driving_log.DrivingLog` for people: what ``emdp-drive info``
prints (vehicles, duration, step, lane changes, ego candidates)."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..driving_log import DrivingLog
from .detect import as_log

__all__ = ["LogSummary", "ego_candidates", "format_summary", "longest_presence", "summarize"]


@dataclass(frozen=True, slots=True)
class LogSummary:
    """A log in numbers.

    Attributes:
        source: ``metadata["source"]`` (``"sumo"``, ``"highway-env"``...) or ``"unknown"``.
        num_steps: T.
        num_vehicles: N.
        dt: step [s].
        t0: time of step 0 [s].
        duration: ``(T - 1) * dt`` [s].
        mean_vehicles_per_step: mean count of valid vehicles per step.
        ego: the log's default ego id, or None.
        lane_changes_total: lane changes of all vehicles as the source recorded them, or None
            when the source did not record lanes (tabular logs).
        lane_changes: ``{id: count}`` of the vehicles that changed lanes (None as above).
        ego_candidates: ids worth using as the ego, best first (see :func:`ego_candidates`).
        num_lanes: lanes in ``log.road`` (0 without road geometry).
        agent_types: ``{type: count}`` of the columns' :attr:`DrivingLog.agent_type`.
        cleaning: what :func:`~emdp_drive.sources.cleaning.clean_log` changed and flagged, per
            kind (``speed``, ``heading``, ``static``, ``broken``, ``overlaps``: ``agents``,
            ``steps``, ``ids``) plus ``changed_steps`` and the expert ``replay`` check; None
            when the log was not cleaned (simulated formats, ``clean=False``).
    """

    source: str
    num_steps: int
    num_vehicles: int
    dt: float
    t0: float
    duration: float
    mean_vehicles_per_step: float
    ego: str | None
    lane_changes_total: int | None
    lane_changes: dict[str, int] | None
    ego_candidates: list[str]
    num_lanes: int
    agent_types: dict[str, int] = field(default_factory=dict)
    cleaning: dict[str, Any] | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return asdict(self)


def longest_presence(log: DrivingLog | str | os.PathLike[str]) -> np.ndarray:
    """``[N]`` int64 length (steps) of each vehicle's longest run of consecutive valid steps of
    ``log`` (a :class:`DrivingLog` or a path :func:`~emdp_drive.sources.detect.load_log` reads)."""
    log = as_log(log)
    padded = np.zeros((log.num_steps + 2, log.num_vehicles), np.int8)
    padded[1:-1] = log.valid
    edges = np.diff(padded, axis=0)  # +1 where a run starts, -1 one past where it ends
    start_col, start_t = np.nonzero(edges.T == 1)
    _, stop_t = np.nonzero(edges.T == -1)  # same column order, runs paired in time order
    longest = np.zeros(log.num_vehicles, np.int64)
    np.maximum.at(longest, start_col, stop_t - start_t)
    return longest


def _lane_changes(log: DrivingLog) -> dict[str, int] | None:
    recorded = log.metadata.get("lane_changes")
    if not isinstance(recorded, dict):
        return None
    return {str(k): int(v) for k, v in recorded.items() if isinstance(v, (int, float)) and v > 0}


def ego_candidates(
    log: DrivingLog | str | os.PathLike[str], *, min_duration: float = 10.0, limit: int = 5
) -> list[str]:
    """Vehicles that make good egos: present for a run of at least ``min(min_duration [s],
    half the log)``, ranked by lane changes (when recorded), then by presence; the log's own
    ego comes first when it qualifies. At most ``limit`` ids. ``log`` may be a path."""
    log = as_log(log)
    longest = longest_presence(log)
    needed = max(2, int(np.ceil(min(min_duration, 0.5 * log.duration) / log.dt)))
    changes = _lane_changes(log) or {}
    change_count = np.array([changes.get(str(i), 0) for i in log.ids], np.int64)
    eligible = np.flatnonzero(longest >= needed)
    order = eligible[np.lexsort((-longest[eligible], -change_count[eligible]))]
    ranked = [str(log.ids[i]) for i in order]
    if log.ego is not None and str(log.ids[log.ego]) in ranked:
        ranked.remove(str(log.ids[log.ego]))
        ranked.insert(0, str(log.ids[log.ego]))
    return ranked[:limit]


def _type_counts(log: DrivingLog) -> dict[str, int]:
    kinds, counts = np.unique(np.asarray(log.agent_type), return_counts=True)
    return {str(kind): int(count) for kind, count in zip(kinds, counts, strict=True)}


def summarize(log: DrivingLog | str | os.PathLike[str], *, limit: int = 5) -> LogSummary:
    """The :class:`LogSummary` of ``log`` (a :class:`DrivingLog` or a path
    :func:`~emdp_drive.sources.detect.load_log` reads)."""
    log = as_log(log)
    changes = _lane_changes(log)
    return LogSummary(
        source=str(log.metadata.get("source", "unknown")),
        num_steps=log.num_steps,
        num_vehicles=log.num_vehicles,
        dt=float(log.dt),
        t0=float(log.t0),
        duration=float(log.duration),
        mean_vehicles_per_step=float(log.valid.sum(axis=1).mean()),
        ego=None if log.ego is None else str(log.ids[log.ego]),
        lane_changes_total=None if changes is None else int(sum(changes.values())),
        lane_changes=changes,
        ego_candidates=ego_candidates(log, limit=limit),
        num_lanes=0 if log.road is None else log.road.num_lanes,
        agent_types=_type_counts(log),
        cleaning=_cleaning(log),
    )


def _cleaning(log: DrivingLog) -> dict[str, Any] | None:
    """The cleaning report without its config (the thresholds are the defaults' or the
    caller's; the JSON stays short)."""
    report = log.metadata.get("cleaning")
    if not isinstance(report, dict):
        return None
    return {key: value for key, value in report.items() if key != "config"}


def format_summary(summary: LogSummary, name: str = "log") -> str:
    """Human-readable lines of a :class:`LogSummary`."""
    if summary.lane_changes is None:
        changes = "not recorded by this source"
    else:
        top = sorted(summary.lane_changes.items(), key=lambda kv: (-kv[1], kv[0]))[:5]
        listed = ", ".join(f"{k} x{v}" for k, v in top)
        changes = f"{summary.lane_changes_total} by {len(summary.lane_changes)} vehicles"
        changes += f" ({listed})" if listed else ""
    lines = [
        f"{name}: {summary.source} log",
        f"  vehicles:       {summary.num_vehicles} "
        f"({summary.mean_vehicles_per_step:.1f} present per step on average)",
        f"  duration:       {summary.duration:.2f} s ({summary.num_steps} steps from "
        f"t0 = {summary.t0:g} s)",
        f"  dt:             {summary.dt:g} s",
        f"  lane changes:   {changes}",
        f"  ego:            {summary.ego or 'none set'}",
        f"  ego candidates: {', '.join(summary.ego_candidates) or 'none'}",
        f"  road lanes:     {summary.num_lanes or 'none'}",
        "  agent types:    "
        + (", ".join(f"{k} x{v}" for k, v in sorted(summary.agent_types.items())) or "none"),
    ]
    lines.extend(_cleaning_lines(summary.cleaning))
    return "\n".join(lines)


def _cleaning_lines(report: dict[str, Any] | None) -> list[str]:
    if report is None:
        return ["  cleaning:       not cleaned"]

    def part(kind: str, verb: str) -> str:
        entry = report.get(kind) or {}
        agents, steps = int(entry.get("agents", 0)), int(entry.get("steps", 0))
        ids = ", ".join(entry.get("ids", [])[:3])
        return f"{agents} agents, {steps} steps {verb}" + (f" (e.g. {ids})" if ids else "")

    lines = [
        f"  cleaning:       {report.get('changed_steps', 0)} agent-steps changed",
        f"    speed:        {part('speed', 'repaired')}",
        f"    heading:      {part('heading', 'repaired')}",
        f"    static:       {part('static', 'frozen')}",
        f"    broken:       {part('broken', 'flagged')}",
        f"    overlaps:     {part('overlaps', 'overlapping')}",
    ]
    replay = report.get("replay") or {}
    if replay.get("checked"):
        before, after = replay.get("before", {}), replay.get("after", {})
        lines.append(
            f"    replay:       {after.get('passed', 0)}/{after.get('egos', 0)} vehicles within "
            f"{100 * float(replay.get('tolerance', 0)):g} cm per step "
            f"({before.get('passed', 0)} before cleaning)"
        )
    return lines
