"""Scenario regression testing and eMDP fidelity.

- :mod:`.suite`: scenarios and TOML suites; :mod:`.policies`: what can be evaluated (callables,
  SB3 models, planners, reference policies); :mod:`.runner`: :func:`evaluate`, batched closed-loop
  rollouts in the eMDP; :mod:`.report`: per-scenario results and the CI gate;
- :mod:`.metrics`: ADE/FDE, collisions, TTC, off-road, comfort; :mod:`.diagnostics`: how well
  the eMDP models the logs (one-step divergence, Lemma 5.2's value-error bound).

The public names below are imported on first use, so ``import emdp_drive.evaluation.metrics``
does not load the driving env.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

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
    from .runner import evaluate
    from .suite import Scenario, Suite, load_suite, packaged_suites, suite_path

_WHERE = {
    **dict.fromkeys(("Scenario", "Suite", "load_suite", "packaged_suites", "suite_path"), "suite"),
    **dict.fromkeys(
        (
            "REFERENCE_POLICIES",
            "Actor",
            "ConstantVelocity",
            "EvalContext",
            "ExpertReplay",
            "ObservationPolicy",
            "PlannerInput",
            "RandomPolicy",
            "as_actor",
            "planner",
        ),
        "policies",
    ),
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


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'emdp_drive.evaluation' has no attribute {name!r}")
    return getattr(import_module(f".{module}", __name__), name)
