"""``benchmarks/ab_pair.py`` times two checkouts in worker processes of their own: each worker
must import the checkout it was given, not whichever emdp_drive the parent runs, and the table
must come out. ``scan_counts.time_locality`` pins the slots' starts it claims to pin, and
``bench_step``'s expert policy keeps its egos on the logged path."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from emdp_drive.envs import _fused
from emdp_drive.synthetic import lane_change_log

pytestmark = pytest.mark.skipif(not _fused.AVAILABLE, reason="numba is not installed")

ROOT = Path(__file__).resolve().parents[1]


def test_each_worker_imports_the_checkout_it_was_given(tmp_path, capsys):
    from benchmarks import ab_pair

    # a second checkout: this one's package under another folder
    other = tmp_path / "other"
    other.mkdir()
    (other / "emdp_drive").symlink_to(ROOT / "emdp_drive", target_is_directory=True)
    worker = ab_pair.Worker(other, "32", None)
    try:
        assert Path(worker.package) == other / "emdp_drive"
        assert worker.time(0.05) > 0
    finally:
        worker.close()
    assert (
        ab_pair.main(
            ["--base", str(ROOT), "--cases", "32", "--rounds", "1", "--seconds", "0.05", "--null"]
        )
        == 0
    )
    row = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| 32 |")]
    assert len(row) == 1
    ratio = float(row[0].split("|")[4].split()[0])
    assert math.isfinite(ratio) and ratio > 0


def test_the_locality_modes_pin_the_starts_they_name(monkeypatch):
    from benchmarks import scan_counts

    log = lane_change_log(num_lanes=3, vehicles_per_lane=6, duration=60.0, seed=0)
    seen: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    original = scan_counts.DrivingTask.reset

    def spy(self, mask=None, **pin):  # the first reset of each task: every slot
        slots = original(self, mask, **pin)
        if mask is None:
            seen[mode] = (self.sim.episode.copy(), self.sim.start.copy())
        return slots

    monkeypatch.setattr(scan_counts.DrivingTask, "reset", spy)
    for mode in ("random starts", "one logged time", "one state"):
        assert scan_counts.time_locality(log, 0.02, mode) > 0
    episode, start = seen["one logged time"]
    assert (start == scan_counts.LOCALITY_START).all() and len(set(episode)) > 1
    episode, start = seen["one state"]
    assert (start == scan_counts.LOCALITY_START).all() and len(set(episode)) == 1
    episode, start = seen["random starts"]
    assert len(set(start)) > 1
    short = lane_change_log(num_lanes=3, vehicles_per_lane=6, duration=20.0, seed=0)
    with pytest.raises(SystemExit, match="no ego logged"):
        scan_counts.time_locality(short, 0.02, "one state")


def test_the_expert_policy_keeps_the_egos_on_the_logged_path():
    """``bench_step --policy expert`` must time egos that drive like the log (within a metre
    of the expert), where random actions take them far off within a few seconds."""
    from benchmarks import bench_step
    from emdp_drive.envs import DrivingTask

    log = lane_change_log(num_lanes=3, vehicles_per_lane=6, duration=30.0, seed=0)
    gaps = {}
    for policy in ("expert", "random"):
        task = DrivingTask(
            log, ego="all", num_slots=64, seed=0, backend="numba", **bench_step.TERMS
        )
        task.reset(start=np.zeros(64, np.int64))
        rng = np.random.default_rng(0)
        for _ in range(50):  # 5 s
            if policy == "expert":
                action = bench_step.tracking_actions(task, rng)
            else:
                action = rng.uniform(-1, 1, (64, 2)).astype(np.float32)
            task.step(task.physical_action(action))
        sim = task.sim
        expert = task.demos.responsive[sim.episode, sim.step_index]
        gaps[policy] = np.hypot(*(sim.responsive[:, :2] - expert[:, :2]).T)
    assert np.median(gaps["expert"]) < 1.0
    assert np.median(gaps["random"]) > 5.0
    rate = bench_step.time_batched(log, 64, "numba", 0.05, policy="expert")
    assert math.isfinite(rate) and rate > 0
