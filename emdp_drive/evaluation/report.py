"""Results of an evaluation: one :class:`ScenarioResult` per scenario and the :class:`Report`
that gates CI."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..road import RoadGeometry
from .metrics import Check, Rollout

OFF_ROAD_MARGIN = 0.5
"""[m] how far a box corner may get outside every lane before a rollout counts as off road in
:meth:`Report.totals` (lanes without widths in the data get a default width)."""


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
            (:attr:`~emdp_drive.driving_log.DrivingLog.agent_type`), for plots and clips; None
            means all vehicles.
        log_start: the scenario's first step in the log's clock [s] (rollout step k is at
            ``log_start + k * dt``).
        source: where the log was recorded (its ``metadata['source']``: ``"sumo"``,
            ``"ngsim"``...), or ``""``; shown in plots and clips.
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
    source: str = ""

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
            "summary": {k: clean(v) if k != "episodes" else v for k, v in self.totals().items()},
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

    def totals(self) -> dict[str, Any]:
        """Over every scored ego: mean ``ade`` and ``fde`` [m], ``collision_rate`` (share of
        episodes whose ego collided), ``off_road_rate`` (share whose box got more than
        :data:`OFF_ROAD_MARGIN` outside every lane) and ``episodes`` (the count)."""
        rows = [r.metrics for r in self.results]
        if not rows:
            nan = float("nan")
            return {
                "ade": nan,
                "fde": nan,
                "collision_rate": nan,
                "off_road_rate": nan,
                "episodes": 0,
            }

        def column(name: str) -> np.ndarray:
            return np.array([row.get(name, np.nan) for row in rows], np.float64)

        return {
            "ade": float(np.mean(column("ade"))),
            "fde": float(np.mean(column("fde"))),
            "collision_rate": float(np.mean(column("collided") > 0.5)),
            "off_road_rate": float(np.mean(column("max_off_road") > OFF_ROAD_MARGIN)),
            "episodes": len(rows),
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
        if total:
            t = self.totals()
            lines.append(
                f"over {t['episodes']} egos: ADE {t['ade']:.3f} m, FDE {t['fde']:.3f} m, "
                f"collisions {t['collision_rate']:.3f}, off road {t['off_road_rate']:.3f}"
            )
        return "\n".join(lines)
