"""Scenarios and suites, importable from here as before: they live in
:mod:`emdp_drive.evaluation.runner` with the runner that :meth:`Scenario.run` calls."""

from __future__ import annotations

from .runner import (
    PACKAGED_SUITES,
    SUITE_BYTES,
    Scenario,
    Suite,
    load_suite,
    log_scenarios,
    packaged_suites,
    suite_path,
)

__all__ = [
    "PACKAGED_SUITES",
    "SUITE_BYTES",
    "Scenario",
    "Suite",
    "load_suite",
    "log_scenarios",
    "packaged_suites",
    "suite_path",
]
