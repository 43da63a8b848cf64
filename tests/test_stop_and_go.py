"""The shipped stop_and_go SUMO family: regenerable by scripts/make_scenarios.py, and its
traffic stops and goes (issue 13)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np

from emdp_drive.baselines import training as tr

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "emdp_drive" / "scenarios" / "stop_and_go"


def _without_header(text: str) -> str:
    """netconvert's leading comment holds the date and the temp paths it read."""
    return re.sub(r"<!--.*?-->", "", text, count=1, flags=re.S)


def test_the_shipped_files_are_what_make_scenarios_writes(tmp_path):
    spec = importlib.util.spec_from_file_location(
        "make_scenarios", ROOT / "scripts/make_scenarios.py"
    )
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    script.make_stop_and_go(tmp_path)
    assert (tmp_path / "rou.xml").read_text() == (SHIPPED / "rou.xml").read_text()
    assert _without_header((tmp_path / "net.xml").read_text()) == _without_header(
        (SHIPPED / "net.xml").read_text()
    )
    assert "stop_and_go" in script.BUILDERS


def test_its_queues_stop_and_go():
    (log,), source = tr.driving_logs("stop_and_go", [100], duration=30.0, warmup=60.0)
    assert source.startswith("SUMO"), source  # the eclipse-sumo wheel is a dependency
    speed = np.where(log.valid, log.speed, np.nan)  # [T, N]
    restarted = 0
    for column in range(speed.shape[1]):  # per vehicle, outside any hot path
        trace = speed[:, column][np.isfinite(speed[:, column])]
        slow = np.flatnonzero(trace < 3.0)
        if slow.size and (trace[slow[0] :] > 8.0).any():
            restarted += 1
    assert restarted >= 5, restarted  # several vehicles nearly stop, then drive on
    assert np.nanmax(speed) > 15.0  # and the road is not a standstill
