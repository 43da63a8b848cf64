"""Closed-loop evaluation in live SUMO (issue 18): expert replay reproduces the log, the
traffic reacts to the ego (and the eMDP's does not), bad input names its file, a broken
SUMO run fails its scenario only and leaves no process behind."""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from emdp_drive.errors import ConfigError
from emdp_drive.evaluation import Scenario, evaluate
from emdp_drive.evaluation.live_sumo import evaluate_live, live_run_of
from emdp_drive.sources.sumo import record_sumo

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "emdp_drive" / "scenarios"

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="reads /proc and relies on PR_SET_PDEATHSIG"
)


def full_brake(observation: np.ndarray) -> np.ndarray:
    """Brake as hard as the kernel allows, wheels straight (module level: workers import it)."""
    return np.tile(np.array([[-1.0, 0.0]], np.float32), (observation.shape[0], 1))


@pytest.fixture(scope="module")
def highway_log():
    return record_sumo("highway", duration=25.0, seed=0)


def _window(log, start=10.0, end=20.0, name="highway") -> Scenario:
    return Scenario(name=name, log=log, ego="ego", start=start, end=end)


def test_expert_replay_in_live_sumo_reproduces_the_log_within_0_1_m(highway_log):
    scenario = _window(highway_log)
    result = evaluate_live("expert", [scenario], workers=1).results[0]
    assert result.termination == "end" and result.steps == 100  # 10 s at 0.1 s
    rollout = result.rollout
    ego_error = np.hypot(*(rollout.ego[0, :, :2] - rollout.expert[0, :, :2]).T)
    assert ego_error.max() < 0.1
    first, stop = scenario.window()
    log = highway_log
    count = log.num_vehicles  # the eMDP's layout: every log column, the ego's never valid
    logged_valid = log.valid[first:stop].copy()
    logged_valid[:, log.index_of("ego")] = False
    live_valid = rollout.others["valid"][0][:, :count]
    # the same vehicles exist at the same steps, and no vehicle unknown to the log appears
    np.testing.assert_array_equal(live_valid, logged_valid)
    assert not rollout.others["valid"][0][:, count:].any()
    dx = rollout.others["x"][0][:, :count] - log.x[first:stop]
    dy = rollout.others["y"][0][:, :count] - log.y[first:stop]
    assert np.hypot(dx, dy)[logged_valid].max() < 0.1
    assert logged_valid.sum() > 500  # a busy road, not an empty one
    # and the metrics agree with the eMDP's on the same window
    emdp = evaluate("expert", [scenario]).results[0]
    for name in ("ade", "fde", "collided", "min_gap", "progress"):
        assert result.metrics[name] == pytest.approx(emdp.metrics[name], abs=0.05), name


def _follower(log, first: int) -> int:
    """The column of the nearest vehicle behind the ego in its lane at step ``first``."""
    ego = log.index_of("ego")
    heading = log.heading[first, ego]
    dx = log.x[first] - log.x[first, ego]
    dy = log.y[first] - log.y[first, ego]
    along = dx * np.cos(heading) + dy * np.sin(heading)
    lateral = -dx * np.sin(heading) + dy * np.cos(heading)
    behind = log.valid[first] & (along < -1.0) & (along > -80.0) & (np.abs(lateral) < 1.0)
    behind[ego] = False
    assert behind.any(), "the test window needs a follower"
    return int(np.flatnonzero(behind)[np.argmax(along[behind])])


def test_an_intruding_ego_makes_its_follower_brake_in_live_sumo_not_in_the_replay(highway_log):
    scenario = _window(highway_log, start=11.0, end=21.0)  # car.3 follows 31 m behind
    first, stop = scenario.window()
    follower = _follower(highway_log, first)
    logged_speed = highway_log.speed[first:stop, follower].astype(np.float64)
    slot = follower  # the others keep the log's columns in both simulators

    live = evaluate_live(full_brake, [scenario], workers=1, terminate_on_collision=False)
    live_speed = live.results[0].rollout.others["speed"][0][:, slot]
    live_valid = live.results[0].rollout.others["valid"][0][:, slot]
    assert live_valid[:30].all()
    # SUMO's driver brakes for the ego braking in front of it: well below its logged speed
    assert np.max(logged_speed[live_valid] - live_speed[live_valid]) > 3.0
    assert live.results[0].metrics["collided"] == 0.0

    emdp = evaluate(full_brake, [scenario], terminate_on_collision=False)
    replay_speed = emdp.results[0].rollout.others["speed"][0][:, slot]
    # the eMDP replays it as logged, blind to the ego: same speeds, and it runs into the ego
    np.testing.assert_allclose(replay_speed, logged_speed, atol=1e-6)
    assert emdp.results[0].metrics["collided"] == 1.0


# -- bad input ------------------------------------------------------------------------------


def test_a_log_without_sumo_inputs_names_the_log_file(highway_log, tmp_path):
    log = dataclasses.replace(highway_log, metadata={**highway_log.metadata, "scenario": "nowhere"})
    path = log.save(tmp_path / "orphan.npz")
    with pytest.raises(ConfigError, match=r"orphan\.npz.*metadata\['scenario'\].*missing"):
        evaluate_live("expert", [path])
    bare = dataclasses.replace(highway_log, metadata={})
    with pytest.raises(ConfigError, match=r"metadata\['scenario'\] is missing"):
        evaluate_live("expert", [bare])


def test_a_missing_route_file_names_the_file(highway_log, tmp_path):
    folder = tmp_path / "highway"
    shutil.copytree(SCENARIOS / "highway", folder)
    (folder / "rou.xml").unlink()
    scenario = _window(highway_log)
    with pytest.raises(ConfigError, match=r"rou\.xml"):
        evaluate_live("expert", [scenario], sumo_scenario=folder / "scenario.sumocfg")


def test_another_network_names_the_net_file(highway_log, tmp_path):
    folder = tmp_path / "highway"
    shutil.copytree(SCENARIOS / "highway", folder)
    with open(folder / "net.xml", "a") as handle:
        handle.write("<!-- edited -->\n")
    with pytest.raises(ConfigError, match=r"net\.xml: not the network"):
        evaluate_live("expert", [_window(highway_log)], sumo_scenario=folder)


def test_a_resampled_log_is_refused_naming_dt(highway_log):
    log = dataclasses.replace(highway_log, metadata={**highway_log.metadata, "step_length": 0.05})
    with pytest.raises(ConfigError, match=r"'dt' = 0.1 s differs from the SUMO step"):
        live_run_of(_window(log))


def test_other_vehicles_or_seed_fail_that_scenario_with_the_reason(highway_log):
    other_seed = dataclasses.replace(highway_log, metadata={**highway_log.metadata, "seed": 5})
    renamed = dataclasses.replace(
        highway_log, ids=np.where(highway_log.ids == "ego", "someone", highway_log.ids)
    )
    report = evaluate_live(
        "expert",
        [
            _window(other_seed, name="other_seed"),
            Scenario(name="renamed", log=renamed, ego="someone", start=10.0, end=12.0),
            _window(highway_log, end=12.0, name="good"),
        ],
    )
    seed, ids, good = report.results
    assert not seed.passed and "does not reproduce the log" in seed.termination
    assert not ids.passed and "'someone' is not in the SUMO run" in ids.termination
    assert good.passed and good.termination == "end"


# -- faults ----------------------------------------------------------------------------------


def _children() -> list[int]:
    """Pids of this process's live children (Linux /proc), the resource tracker aside."""
    pids = []
    for task in Path(f"/proc/{os.getpid()}/task").iterdir():
        try:
            pids += [int(p) for p in (task / "children").read_text().split()]
        except OSError:
            continue
    out = []
    for pid in pids:
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
            state = Path(f"/proc/{pid}/stat").read_text().split(") ")[-1].split()[0]
        except OSError:
            continue
        if b"resource_tracker" not in cmdline and state != "Z":
            out.append(pid)
    return out


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        ("crash", "died (killed by SIGKILL) before it reported"),
        ("sumo-error", "TraCIException"),
    ],
)
def test_a_sumo_crash_fails_that_scenario_only_and_leaves_no_process(highway_log, fault, message):
    scenario = _window(highway_log, end=12.0)
    before = _children()
    report = evaluate_live("expert", [scenario, scenario], workers=2, _fault=fault)
    for result in report.results:
        assert not result.passed
        assert message in result.termination
        assert np.isnan(result.metrics["ade"])
    assert multiprocessing.active_children() == []
    assert _children() == before
    # the same scenarios without the fault pass
    assert evaluate_live("expert", [scenario], workers=1).passed


@pytest.mark.slow
def test_a_hanging_run_is_killed_at_its_timeout(highway_log):
    scenario = _window(highway_log, end=12.0)
    started = time.monotonic()
    report = evaluate_live("expert", [scenario], workers=1, timeout=8.0, _fault="hang")
    assert time.monotonic() - started < 60
    assert "exceeded timeout=8 s" in report.results[0].termination
    assert multiprocessing.active_children() == []


@pytest.mark.slow
def test_workers_die_with_a_killed_parent(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(
        textwrap.dedent(
            f"""
            import sys
            sys.path.insert(0, {str(ROOT)!r})
            from emdp_drive.evaluation import Scenario
            from emdp_drive.evaluation.live_sumo import evaluate_live
            from emdp_drive.sources.sumo import record_sumo

            if __name__ == "__main__":
                log = record_sumo("highway", duration=15.0, seed=0)
                scenario = Scenario(name="s", log=log, ego="ego", start=5.0, end=10.0)
                evaluate_live("expert", [scenario], workers=1, _fault="hang")
            """
        )
    )
    parent = subprocess.Popen([sys.executable, str(script)], cwd=tmp_path)
    try:
        worker = None
        deadline = time.monotonic() + 60
        while worker is None and time.monotonic() < deadline:
            time.sleep(0.5)
            for task in Path(f"/proc/{parent.pid}/task").iterdir():
                for pid in (task / "children").read_text().split():
                    cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
                    if b"spawn_main" in cmdline:
                        worker = int(pid)
        assert worker is not None, "the worker never started"
        time.sleep(3.0)  # let it reach the hang inside the SUMO loop
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while Path(f"/proc/{worker}").exists() and time.monotonic() < deadline:
            state = Path(f"/proc/{worker}/stat").read_text().split(") ")[-1].split()[0]
            if state == "Z":
                break
            time.sleep(0.2)
        alive = Path(f"/proc/{worker}").exists() and (
            Path(f"/proc/{worker}/stat").read_text().split(") ")[-1].split()[0] != "Z"
        )
        assert not alive, "the live SUMO worker outlived its killed parent"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()


# -- command line ----------------------------------------------------------------------------


def _suite(tmp_path: Path, log, end: float = 14.0) -> Path:
    log.save(tmp_path / "highway.npz")
    suite = tmp_path / "suite.toml"
    suite.write_text(
        textwrap.dedent(
            f"""
            [suite]
            name = "live"
            [suite.thresholds]
            max_ade = 1.0
            [[scenario]]
            name = "highway"
            log = "highway.npz"
            ego = "ego"
            start = 10.0
            end = {end}
            """
        )
    )
    return suite


@pytest.mark.slow
def test_cli_eval_simulator_sumo_writes_the_report_and_gates(highway_log, tmp_path, capsys):
    from emdp_drive.cli import main

    suite = _suite(tmp_path, highway_log)
    common = ["--suite", str(suite), "--simulator", "sumo", "--no-progress", "--no-clips"]
    assert main(["eval", "--policy", "expert", "--report", str(tmp_path / "a"), *common]) == 0
    data = json.loads((tmp_path / "a" / "report.json").read_text())
    assert data["passed"] and data["scenarios"][0]["steps"] == 40
    assert data["scenarios"][0]["metrics"]["ade"] < 0.1
    # constant velocity drifts from the accelerating expert: max_ade fails, exit 1
    code = main(["eval", "--policy", "constant-velocity", "--report", str(tmp_path / "b"), *common])
    assert code == 1
    assert "FAIL highway (max_ade" in capsys.readouterr().out


def test_cli_eval_simulator_sumo_bad_input_exits_2_naming_the_log(highway_log, tmp_path, capsys):
    from emdp_drive.cli import main

    orphan = dataclasses.replace(highway_log, metadata={})
    suite = _suite(tmp_path, orphan)
    code = main(
        ["eval", "--policy", "expert", "--suite", str(suite), "--simulator", "sumo",
         "--report", str(tmp_path / "out"), "--no-progress"]
    )  # fmt: skip
    assert code == 2
    assert "metadata['scenario'] is missing" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_gap_prints_both_simulators_and_writes_json(highway_log, tmp_path, capsys):
    from emdp_drive.cli import main

    window = highway_log.slice_steps(100, 141)  # 10..14 s; slicing keeps the SUMO metadata
    path = window.save(tmp_path / "window.npz")
    out = tmp_path / "gap.json"
    args = ["gap", "--policy", "expert", "--policy", "constant-velocity", str(path)]
    assert main([*args, "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert (
        "| highway | expert | sumo |" in text and "| highway | constant-velocity | emdp |" in text
    )
    data = json.loads(out.read_text())
    rows = {(r["simulator"], r["policy"]): r for r in data["rows"]}
    assert set(rows) == {
        (sim, pol) for sim in ("emdp", "sumo") for pol in ("expert", "constant-velocity")
    }
    assert rows[("sumo", "expert")]["metrics"]["ade"] < 0.1
    assert data["bounds"]["window"]["bound"] > 0
    assert main(["gap", "--policy", "expert"]) == 2  # nothing to run on
