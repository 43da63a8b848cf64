"""``benchmarks/ab_pair.py`` times two checkouts in worker processes of their own: each worker
must import the checkout it was given, not whichever emdp_drive the parent runs, and the table
must come out. ``scan_counts.py --locality`` and ``bench_step.py --policy expert`` run and print
their rows; the egos of ``--policy expert`` (``DrivingTask.expert_action`` plus noise) keep on
the logged path. The scripts run as users run them: no test imports ``benchmarks/``."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_scan_counts import ROOT, run_benchmark, table_row

from emdp_drive.envs import DrivingTask, _fused
from emdp_drive.shaping import CollisionTermination, ProximityCost, position_log_distance
from emdp_drive.synthetic import lane_change_log

pytestmark = pytest.mark.skipif(not _fused.AVAILABLE, reason="numba is not installed")


def test_each_worker_imports_the_checkout_it_was_given(tmp_path):
    other = tmp_path / "other"  # a second checkout: this one's package under another folder
    other.mkdir()
    (other / "emdp_drive").symlink_to(ROOT / "emdp_drive", target_is_directory=True)
    worker = subprocess.Popen(
        [sys.executable, str(ROOT / "benchmarks" / "ab_pair.py"), "--worker", "--cases", "32"],
        cwd=other,
        env={**os.environ, "PYTHONPATH": str(other)},
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert worker.stdout is not None and worker.stdin is not None
        ready = worker.stdout.readline().strip()
        assert Path(ready.removeprefix("ready ")) == other / "emdp_drive", ready
        worker.stdin.write("0.05\n")
        worker.stdin.flush()
        assert float(worker.stdout.readline()) > 0
    finally:
        if worker.stdin is not None:
            worker.stdin.close()
        assert worker.wait(timeout=120) == 0
    done = run_benchmark(
        "ab_pair.py", "--base", str(other), "--cases", "32", "--rounds", "1", "--seconds", "0.05"
    )
    assert done.returncode == 0, done.stderr[-3000:]
    ratio = float(table_row(done.stdout, "32")[3].split()[0])
    assert math.isfinite(ratio) and ratio > 0


def test_the_locality_modes_run_and_need_an_ego_logged_from_the_start(tmp_path):
    done = run_benchmark("scan_counts.py", "--locality", "--sizes", "32", "--slots", "4")
    assert done.returncode == 0, done.stderr[-3000:]
    for mode in ("random starts", "one logged time", "one state"):
        rate = table_row(done.stdout, mode)[1]
        assert rate.endswith(" M") and float(rate.split()[0]) > 0
    short = lane_change_log(num_lanes=3, vehicles_per_lane=6, duration=20.0, seed=0)
    short.save(tmp_path / "short.npz")
    args = ("--locality", "--sizes", "32", "--slots", "4", "--city", str(tmp_path / "short.npz"))
    refused = run_benchmark("scan_counts.py", *args)
    assert refused.returncode != 0 and "no ego logged" in refused.stderr


def test_the_expert_policy_keeps_the_egos_on_the_logged_path():
    """What ``bench_step --policy expert`` times: egos that track the logged expert
    (``expert_action`` plus N(0, 0.1) noise) stay within a metre of it, where random actions take
    them far off within a few seconds; the benchmark prints its row."""
    log = lane_change_log(num_lanes=3, vehicles_per_lane=6, duration=30.0, seed=0)
    terms = dict(
        reward_terms=(position_log_distance(), ProximityCost()),
        terminations=(CollisionTermination(),),
    )
    gaps = {}
    for policy in ("expert", "random"):
        task = DrivingTask(log, ego="all", num_slots=64, seed=0, backend="numba", **terms)
        task.reset(start=np.zeros(64, np.int64))
        rng = np.random.default_rng(0)
        for _ in range(50):  # 5 s
            if policy == "expert":
                noise = rng.normal(0.0, 0.1, (64, 2))
                action = np.clip(task.expert_action() + noise, -1.0, 1.0).astype(np.float32)
            else:
                action = rng.uniform(-1, 1, (64, 2)).astype(np.float32)
            task.step(task.physical_action(action))
        sim = task.sim
        expert = task.demos.responsive[sim.episode, sim.step_index]
        gaps[policy] = np.hypot(*(sim.responsive[:, :2] - expert[:, :2]).T)
    assert np.median(gaps["expert"]) < 1.0
    assert np.median(gaps["random"]) > 5.0
    done = run_benchmark(
        "bench_step.py", "--sweep", "--sizes", "32", "--policy", "expert", "--quick",
        "--no-highway", "--repeats", "1", "--batch", "64", "--duration", "30",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    row = table_row(done.stdout, "33")
    assert row[2] == "expert" and float(row[3].replace(",", "")) > 0
