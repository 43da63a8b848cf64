"""The replay gap: the same policy, metric and scenario in the eMDP and in live SUMO, and the
return gap against Lemma 5.2's bound.

The eMDP replays the other vehicles as logged; live SUMO (:mod:`emdp_drive.evaluation.live_sumo`) lets
them react. :func:`replay_gap` runs every policy on every scenario in each *simulator* of
:data:`SIMULATORS` (a name -> ``run(policy, scenarios, **options) -> Report``; another row such
as a reactive replay is one more entry) and compares each one with the eMDP:

* metrics per row: ADE [m], collision (0/1), min TTC [s], min gap [m], progress;
* the discounted return of the eMDP's reward on the rollout: ``V = sum_{t>=1} gamma^(t-1)
  r_t`` with ``r_t = -||p_ego(t) - p_expert(t)||`` (position log distance, Eq. 5, whose
  Lipschitz constant ``L_R`` is 1), a run that ended early (collision) charged, for every
  skipped step, the distance from its ego held where it ended to the expert at that step, as
  the eMDP's ``termination_penalty`` does (its default ``"held"`` rule);
* Lemma 5.2's bound ``gamma L_R K_bar / ((1 - gamma)(1 - gamma L_bar))`` with ``K_bar`` the
  kernel-vs-log one-step divergence of the scenario's window
  (:func:`emdp_drive.evaluation.diagnostics.one_step_divergence`).

The bound is the paper's guarantee for the eMDP's *ego* model; the gap measured here also
holds what the bound's ``K_bar`` estimate does not see: the other drivers' reactions. Where
the measured gap exceeds the bound, the replay is the larger error (``docs/replay_gap.md``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from .diagnostics import one_step_divergence, value_error_bound
from .live_sumo import evaluate_live
from .metrics import Rollout
from .report import Report
from .runner import Scenario, evaluate

__all__ = [
    "GAP_METRICS",
    "SIMULATORS",
    "GapRow",
    "GapTable",
    "discounted_return",
    "replay_gap",
]

GAP_METRICS = ("ade", "collided", "min_ttc", "min_gap", "progress")
"""The metrics compared between simulators (names of :class:`emdp_drive.evaluation.metrics.Metrics`)."""


def _run_emdp(
    policy: Any, scenarios: Sequence[Scenario], workers: int = 2, **options: Any
) -> Report:
    """:func:`~emdp_drive.evaluation.evaluate`, also taking what the live runner takes: a
    saved model's path (loaded here) or ``"idm"`` (bound to these scenarios)."""
    if isinstance(policy, (str, os.PathLike)) and Path(policy).suffix in (".zip", ".pt"):
        from ..layout import load_policy

        policy = load_policy(policy, options.pop("algo", None))
    elif policy == "idm":
        from ..baselines.reference import IDMPolicy
        from ..envs.task import DrivingTask

        policy = IDMPolicy(
            DrivingTask([s.sub_log() for s in scenarios], observation=options.get("observation"))
        )
    options.pop("algo", None)
    return evaluate(policy, scenarios, **options)


def _run_reactive(
    policy: Any, scenarios: Sequence[Scenario], workers: int = 2, **options: Any
) -> Report:
    """The eMDP with reactive replay (:class:`~emdp_drive.envs.reactive.ReactiveReplay`, its
    defaults unless ``reactive=`` is given): the replayed vehicles brake for an intruding ego
    along their logged paths."""
    from ..envs.reactive import ReactiveReplay

    options.setdefault("reactive", ReactiveReplay())
    return _run_emdp(policy, scenarios, workers=workers, **options)


SIMULATORS: dict[str, Callable[..., Report]] = {
    "emdp": _run_emdp,
    "sumo": evaluate_live,
    "reactive": _run_reactive,
}
"""Simulator name -> ``run(policy, scenarios, workers=..., **evaluate options)``; ``emdp`` is
the reference every other row is compared with; ``reactive`` is the eMDP with reactive replay
(``docs/replay_gap.md``)."""


def discounted_return(rollout: Rollout, gamma: float) -> np.ndarray:
    """``[B]`` discounted return of the position log distance along each rollout (module
    docstring); a rollout that ended before the scenario did is charged, for each skipped step,
    the distance between its last simulated ego position (held) and the expert's then."""
    if not 0.0 < gamma < 1.0:
        raise ConfigError(f"discounted_return: 'gamma' must be in (0, 1), got {gamma}")
    distance = np.linalg.norm(rollout.ego[..., :2] - rollout.expert[..., :2], axis=-1)  # [B, T]
    reward = -distance[:, 1:]
    simulated = rollout.valid[:, 1:]
    scenario = rollout.expert_valid[:, 1:]
    steps = reward.shape[1]
    last = np.where(
        simulated.any(axis=1), simulated.shape[1] - 1 - np.argmax(simulated[:, ::-1], axis=1), 0
    )
    held = rollout.ego[np.arange(reward.shape[0]), last + 1, :2]  # [B, 2] where it ended
    held_reward = -np.linalg.norm(held[:, None, :] - rollout.expert[:, 1:, :2], axis=-1)
    charged = np.where(simulated, reward, held_reward)
    weights = gamma ** np.arange(steps)
    return np.sum(np.where(scenario, charged, 0.0) * weights, axis=1)


@dataclass(frozen=True, slots=True)
class GapRow:
    """One policy on one scenario in one simulator.

    Attributes:
        simulator: a :data:`SIMULATORS` name.
        policy: the policy's label.
        scenario: the scenario's name.
        family: the SUMO scenario it came from (``metadata['scenario']``).
        metrics: :data:`GAP_METRICS` by name (NaN when the run failed).
        value: the discounted return (NaN when the run failed).
        termination: how the run ended (``"end"``, ``"collision"``, ``"error: ..."``).
    """

    simulator: str
    policy: str
    scenario: str
    family: str
    metrics: dict[str, float]
    value: float
    termination: str


@dataclass(frozen=True)
class GapTable:
    """Every :class:`GapRow` plus each scenario's Lemma 5.2 bound.

    Attributes:
        rows: in (policy, simulator, scenario) order.
        bounds: scenario -> (K_bar [m], bound).
        gamma, transition_lipschitz: the bound's settings.
        simulators: the simulators run, ``emdp`` first.
        notes: lines for the reader, e.g. which policies drove the same path in a scenario
            (their rows are then equal by construction).
    """

    rows: tuple[GapRow, ...]
    bounds: dict[str, tuple[float, float]]
    gamma: float
    transition_lipschitz: float
    simulators: tuple[str, ...] = ("emdp", "sumo")
    notes: list[str] = field(default_factory=list)

    def row(self, simulator: str, policy: str, scenario: str) -> GapRow:
        for r in self.rows:
            if (r.simulator, r.policy, r.scenario) == (simulator, policy, scenario):
                return r
        raise KeyError(f"no row ({simulator}, {policy}, {scenario})")

    def summary(self) -> list[dict[str, Any]]:
        """Per (family, policy, simulator) over the family's scenarios: the mean of ADE,
        collision and progress, the smallest min TTC and min gap, the mean value, the mean
        |V_sim - V_emdp| (emdp rows: 0) and the mean bound; failed runs are left out and
        counted in ``failed``."""
        out = []
        families = list(dict.fromkeys(r.family for r in self.rows))
        policies = list(dict.fromkeys(r.policy for r in self.rows))
        for family in families:
            for policy in policies:
                for simulator in self.simulators:
                    rows = [
                        r
                        for r in self.rows
                        if (r.family, r.policy, r.simulator) == (family, policy, simulator)
                    ]
                    if not rows:
                        continue
                    gaps = [abs(r.value - self.row("emdp", policy, r.scenario).value) for r in rows]
                    entry: dict[str, Any] = {
                        "family": family,
                        "policy": policy,
                        "simulator": simulator,
                        "scenarios": len(rows),
                        "failed": sum(r.termination.startswith("error") for r in rows),
                    }
                    for name in GAP_METRICS:
                        values = [r.metrics[name] for r in rows]
                        # min TTC and min gap: the worst scenario (a mean of inf says nothing)
                        entry[name] = _worst(values) if name in _WORST else _mean(values)
                    entry["value"] = _mean([r.value for r in rows])
                    entry["return_gap"] = _mean(gaps)
                    entry["bound"] = _mean([self.bounds[r.scenario][1] for r in rows])
                    entry["k_bar"] = _mean([self.bounds[r.scenario][0] for r in rows])
                    out.append(entry)
        return out

    def by_policy(self) -> list[dict[str, Any]]:
        """Per (policy, simulator) over every scenario: mean ADE, collision rate, mean and
        largest |V_sim - V_emdp|, the mean bound and in how many scenarios the gap exceeded
        the bound; failed runs are left out and counted."""
        out = []
        for policy in dict.fromkeys(r.policy for r in self.rows):
            for simulator in self.simulators:
                rows = [r for r in self.rows if (r.policy, r.simulator) == (policy, simulator)]
                done = [r for r in rows if not r.termination.startswith("error")]
                gaps = [abs(r.value - self.row("emdp", policy, r.scenario).value) for r in done]
                out.append(
                    {
                        "policy": policy,
                        "simulator": simulator,
                        "scenarios": len(rows),
                        "failed": len(rows) - len(done),
                        "ade": _mean([r.metrics["ade"] for r in done]),
                        "collided": _mean([r.metrics["collided"] for r in done]),
                        "return_gap": _mean(gaps),
                        "max_return_gap": max(gaps, default=float("nan")),
                        "bound": _mean([self.bounds[r.scenario][1] for r in done]),
                        "above_bound": sum(
                            g > self.bounds[r.scenario][1] for g, r in zip(gaps, done, strict=True)
                        ),
                    }
                )
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (non-finite numbers as null)."""

        def clean(value: float) -> float | None:
            return float(value) if math.isfinite(value) else None

        return {
            "gamma": self.gamma,
            "reward_lipschitz": 1.0,
            "transition_lipschitz": self.transition_lipschitz,
            "simulators": list(self.simulators),
            "by_policy": [
                {k: clean(v) if isinstance(v, float) else v for k, v in entry.items()}
                for entry in self.by_policy()
            ],
            "summary": [
                {k: clean(v) if isinstance(v, float) else v for k, v in entry.items()}
                for entry in self.summary()
            ],
            "rows": [
                {
                    "simulator": r.simulator,
                    "policy": r.policy,
                    "scenario": r.scenario,
                    "family": r.family,
                    "termination": r.termination,
                    "value": clean(r.value),
                    "metrics": {k: clean(v) for k, v in r.metrics.items()},
                }
                for r in self.rows
            ],
            "bounds": {
                name: {"k_bar": clean(k), "bound": clean(b)} for name, (k, b) in self.bounds.items()
            },
            "notes": list(self.notes),
        }

    def markdown_by_policy(self) -> str:
        """:meth:`by_policy` as a markdown table."""
        lines = [
            "| policy | simulator | scenarios | ADE [m] | collision rate | mean \\|V - V_eMDP\\| "
            "| max \\|V - V_eMDP\\| | mean Lemma 5.2 bound | gap > bound |",
            "|" + "---|" * 9,
        ]
        for e in self.by_policy():
            other = e["simulator"] != "emdp"
            failed = f" ({e['failed']} failed)" if e["failed"] else ""
            lines.append(
                f"| {e['policy']} | {e['simulator']} | {e['scenarios']}{failed} | "
                f"{_fmt(e['ade'])} | {_fmt(e['collided'])} | "
                f"{_fmt(e['return_gap']) if other else '-'} | "
                f"{_fmt(e['max_return_gap']) if other else '-'} | {_fmt(e['bound'])} | "
                f"{e['above_bound'] if other else '-'} |"
            )
        return "\n".join(lines)

    def markdown(self) -> str:
        """The summary as a markdown table (one line per family, policy and simulator)."""
        header = (
            "| family | policy | simulator | ADE [m] | collision rate | worst min TTC [s] | "
            "worst min gap [m] | progress | return V | \\|V - V_eMDP\\| | Lemma 5.2 bound |"
        )
        lines = [header, "|" + "---|" * 11]
        for e in self.summary():
            failed = f" ({e['failed']} failed)" if e["failed"] else ""
            gap = "-" if e["simulator"] == "emdp" else _fmt(e["return_gap"])
            lines.append(
                f"| {e['family']} | {e['policy']} | {e['simulator']}{failed} | {_fmt(e['ade'])} | "
                f"{_fmt(e['collided'])} | {_fmt(e['min_ttc'])} | {_fmt(e['min_gap'])} | "
                f"{_fmt(e['progress'])} | {_fmt(e['value'])} | {gap} | {_fmt(e['bound'])} |"
            )
        return "\n".join(lines)


_WORST = ("min_ttc", "min_gap")


def _worst(values: Sequence[float]) -> float:
    finite = [v for v in values if not math.isnan(v)]
    return float(min(finite)) if finite else float("nan")


def _mean(values: Sequence[float]) -> float:
    finite = [v for v in values if not math.isnan(v)]
    if not finite:
        return float("nan")
    return float(np.mean(finite))  # inf (no conflict in any run) stays inf


def _fmt(value: float) -> str:
    if math.isnan(value):
        return "n/a"
    if math.isinf(value):
        return "inf"
    return f"{value:.3g}"


def replay_gap(
    policies: Mapping[str, Any],
    scenarios: Sequence[Scenario],
    *,
    simulators: Sequence[str] = ("emdp", "sumo"),
    gamma: float = 0.95,
    transition_lipschitz: float = 1.0,
    workers: int = 2,
    terminate_on_collision: bool = True,
    **options: Any,
) -> GapTable:
    """Run every policy (label -> anything :func:`~emdp_drive.evaluation.evaluate` accepts; for
    ``sumo`` also what :func:`~emdp_drive.evaluation.live_sumo.evaluate_live` accepts) on every scenario
    in every simulator; ``options`` go to both runners (``action=``, ``observation=``...)."""
    names = list(dict.fromkeys(["emdp", *simulators]))
    unknown = [s for s in names if s not in SIMULATORS]
    if unknown:
        raise ConfigError(
            f"replay_gap: unknown simulator(s) {unknown}; use names of SIMULATORS "
            f"({', '.join(SIMULATORS)})"
        )
    if not scenarios:
        raise ConfigError("replay_gap: no scenarios")
    bounds = {}
    for scenario in scenarios:
        k_bar = one_step_divergence(scenario.sub_log()).k_bar
        bounds[scenario.name] = (k_bar, value_error_bound(gamma, 1.0, k_bar, transition_lipschitz))
    rows = []
    paths: dict[
        tuple[str, str], dict[str, np.ndarray]
    ] = {}  # (simulator, scenario) -> label -> ego
    for label, policy in policies.items():
        for simulator in names:
            report = SIMULATORS[simulator](
                policy,
                list(scenarios),
                workers=workers,
                terminate_on_collision=terminate_on_collision,
                **options,
            )
            for scenario, result in zip(scenarios, report.results, strict=True):
                if result.rollout is not None:
                    paths.setdefault((simulator, scenario.name), {})[label] = result.rollout.ego
                value = (
                    float(discounted_return(result.rollout, gamma)[0])
                    if result.rollout is not None
                    else float("nan")
                )
                rows.append(
                    GapRow(
                        simulator=simulator,
                        policy=label,
                        scenario=scenario.name,
                        family=str(scenario.log.metadata.get("scenario", scenario.name)),
                        metrics={k: float(result.metrics[k]) for k in GAP_METRICS},
                        value=value,
                        termination=result.termination,
                    )
                )
    return GapTable(
        rows=tuple(rows),
        bounds=bounds,
        gamma=gamma,
        transition_lipschitz=transition_lipschitz,
        simulators=tuple(names),
        notes=_same_path_notes(paths),
    )


def _same_path_notes(paths: Mapping[tuple[str, str], Mapping[str, np.ndarray]]) -> list[str]:
    """A line for each scenario and simulator in which two policies drove the same path (poses
    within 1 mm), so identical rows read as what they are, not as a bug. The usual case: the
    default IDM (``desired_speed="hold"``) is constant velocity until a leader in its lane
    makes it brake, and an ego entering at its insertion speed, behind the traffic it will
    never catch, meets none."""
    notes = []
    for (simulator, scenario), by_label in paths.items():
        labels = list(by_label)
        for i, first in enumerate(labels):
            same = [
                other
                for other in labels[i + 1 :]
                if by_label[other].shape == by_label[first].shape
                and np.allclose(by_label[other], by_label[first], rtol=0.0, atol=1e-3)
            ]
            if same:
                names = ", ".join(repr(label) for label in [first, *same])
                hint = (
                    " (IDM keeps its speed unless a leader makes it brake: none did; see "
                    "docs/replay_gap.md, identical rows)"
                    if any("idm" in label.lower() for label in [first, *same])
                    else ""
                )
                notes.append(f"{scenario} ({simulator}): {names} drove the same path{hint}")
    return notes
