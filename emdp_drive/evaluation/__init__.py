"""Scenario regression testing and eMDP fidelity.

- :mod:`.runner`: scenarios and TOML suites, and :func:`evaluate`, batched closed-loop rollouts
  in the eMDP (:mod:`.suite` names the scenarios and suites too); :mod:`.policies`: what can be
  evaluated (callables, SB3 models, planners, reference policies); :mod:`.report`: per-scenario
  results and the CI gate;
- :mod:`.metrics`: ADE/FDE, collisions, TTC, off-road, comfort; :mod:`.diagnostics`: how well
  the eMDP models the logs (one-step divergence, Lemma 5.2's value-error bound).

The public names below are imported on first use, so ``import emdp_drive.evaluation.metrics``
does not load the driving env.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_getattr

if TYPE_CHECKING:
    from .policies import (
        REFERENCE_POLICIES,
        Actor,
        ConstantVelocity,
        EvalContext,
        ExpertReplay,
        ObservationPolicy,
        PlannerInput,
        RandomPolicy,
        as_actor,
        planner,
    )
    from .report import Report, ScenarioResult
    from .runner import Scenario, Suite, evaluate, load_suite, packaged_suites, suite_path

_WHERE = {
    **dict.fromkeys(("Scenario", "Suite", "load_suite", "packaged_suites", "suite_path"), "runner"),
    "REFERENCE_POLICIES": "policies",
    "Actor": "policies",
    "ConstantVelocity": "policies",
    "EvalContext": "policies",
    "ExpertReplay": "policies",
    "ObservationPolicy": "policies",
    "PlannerInput": "policies",
    "RandomPolicy": "policies",
    "as_actor": "policies",
    "planner": "policies",
    **dict.fromkeys(("Report", "ScenarioResult"), "report"),
    "evaluate": "runner",
}

__all__ = [
    "REFERENCE_POLICIES",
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


__getattr__ = lazy_getattr(__name__, _WHERE)
