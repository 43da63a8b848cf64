"""The replay-gap table (issue 18): the return it compares, its rows, and room for another
simulator row (the eMDP alone here; live SUMO rows are tested in test_live_sumo.py)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from emdp_drive.default_log import DEFAULT_LOG
from emdp_drive.errors import ConfigError
from emdp_drive.evaluation import Scenario
from emdp_drive.evaluation import replay_gap as gap_module
from emdp_drive.evaluation.diagnostics import one_step_divergence, value_error_bound
from emdp_drive.evaluation.metrics import Rollout
from emdp_drive.evaluation.replay_gap import SIMULATORS, discounted_return, replay_gap
from emdp_drive.log_replay import load_log


def _rollout(offsets: list[float], simulated: int) -> Rollout:
    steps = len(offsets)
    expert = np.zeros((1, steps, 4))
    expert[0, :, 0] = np.arange(steps) * 2.0
    ego = expert.copy()
    ego[0, :, 1] = offsets  # a lateral offset: the distance to the expert
    valid = np.zeros((1, steps), bool)
    valid[0, :simulated] = True
    others = {k: np.zeros((1, steps, 1)) for k in ("x", "y", "heading", "speed")}
    others.update(length=np.full((1, steps, 1), 5.0), width=np.full((1, steps, 1), 2.0))
    others["valid"] = np.zeros((1, steps, 1), bool)
    return Rollout(ego, expert, others, valid, np.ones((1, steps), bool), 0.1, [5.0], [2.0])


def test_discounted_return_by_hand():
    gamma = 0.9
    full = discounted_return(_rollout([0.0, 1.0, 2.0, 3.0], simulated=4), gamma)
    assert full[0] == pytest.approx(-(1.0 + 2.0 * gamma + 3.0 * gamma**2))
    # ended after step 2 (a collision): the skipped step is charged the distance from the ego
    # held where it ended (x = 4, offset 2) to the expert, who drove on to x = 6
    ended = discounted_return(_rollout([0.0, 1.0, 2.0, 3.0], simulated=3), gamma)
    assert ended[0] == pytest.approx(-(1.0 + 2.0 * gamma + np.hypot(2.0, 2.0) * gamma**2))
    with pytest.raises(ConfigError, match="gamma"):
        discounted_return(_rollout([0.0, 1.0], 2), 1.0)


@pytest.fixture(scope="module")
def scenarios():
    log = load_log(DEFAULT_LOG)
    ego = log.ego if log.ego is not None else 0
    first, _ = log.presence_intervals(ego)[0]
    start = float(log.times[first])
    return [
        Scenario(name="a", log=log, start=start, end=start + 3.0),
        Scenario(name="b", log=log, start=start + 1.0, end=start + 4.0),
    ]


def test_the_table_compares_every_simulator_with_the_emdp(scenarios, monkeypatch):
    # another simulator is one more entry: here the eMDP again, so every gap is 0
    monkeypatch.setitem(SIMULATORS, "emdp-again", SIMULATORS["emdp"])
    table = replay_gap(
        {"expert": "expert", "cv": "constant-velocity"},
        scenarios,
        simulators=("emdp-again",),
        gamma=0.9,
    )
    assert len(table.rows) == 2 * 2 * 2  # policies x simulators x scenarios
    for entry in table.summary():
        assert entry["return_gap"] == 0.0
    assert table.row("emdp", "expert", "a").value > table.row("emdp", "cv", "a").value
    assert abs(table.row("emdp", "expert", "a").value) < 0.5  # expert replay: ~0
    k_bar = one_step_divergence(scenarios[0].sub_log()).k_bar
    assert table.bounds["a"] == pytest.approx((k_bar, value_error_bound(0.9, 1.0, k_bar, 1.0)))
    markdown = table.markdown()
    assert markdown.count("\n") == 1 + len(table.summary())
    assert "| expert | emdp-again |" in markdown
    json.dumps(table.to_dict(), allow_nan=False)


def test_unknown_simulator_is_named(scenarios):
    with pytest.raises(ConfigError, match=r"unknown simulator\(s\) \['carla'\]"):
        replay_gap({"expert": "expert"}, scenarios, simulators=("carla",))
    assert "sumo" in gap_module.SIMULATORS


def _gap_rows(capsys, *argv: str) -> tuple[dict[str, list[str]], str]:
    from emdp_drive.cli import main

    pytest.importorskip("emdp_drive.sources.sumo").find_sumo_binary()
    assert main(["gap", "--policy", "idm", "--policy", "constant-velocity", *argv]) == 0
    out = capsys.readouterr().out
    rows = {}
    for line in out.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 11 and cells[1] in ("idm", "constant-velocity"):
            rows[f"{cells[1]} {cells[2]}"] = cells[3:]
    return rows, out


def test_gap_rows_of_idm_and_constant_velocity_differ_where_they_drive_differently(capsys):
    """Issue 30: equal rows were right where IDM never brakes; on the grid it steers and brakes."""
    rows, out = _gap_rows(capsys, "--scenario", "grid", "--duration", "8")
    assert set(rows) == {f"{p} {s}" for p in ("idm", "constant-velocity") for s in ("emdp", "sumo")}
    assert rows["idm emdp"] != rows["constant-velocity emdp"]
    assert rows["idm sumo"] != rows["constant-velocity sumo"]
    assert "drove the same path" not in out


def test_gap_says_when_two_policies_drove_the_same_path(capsys):
    rows, out = _gap_rows(
        capsys, "--scenario", "highway", "--duration", "8", "--simulators", "emdp"
    )
    assert rows["idm emdp"] == rows["constant-velocity emdp"]
    assert "note: highway-s0 (emdp): 'idm', 'constant-velocity' drove the same path" in out
    assert "IDM keeps its speed unless a leader makes it brake" in out
    assert "see docs/replay_gap.md, identical rows" in out  # where it is explained
    docs = (Path(__file__).resolve().parents[1] / "docs" / "replay_gap.md").read_text()
    assert "**Identical rows are not a bug when a note says so.**" in docs
