"""What a new user hits in the first hour (issue 30): paths accepted everywhere, fallbacks that
say so, progress bars whose totals are the real step counts."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive.baselines import training
from emdp_drive.evaluation import diagnostics
from emdp_drive.sources import summary
from emdp_drive.synthetic import lane_change_log


@pytest.fixture(scope="module")
def log_file(tmp_path_factory):
    log = lane_change_log(seed=0, duration=8.0)
    return log, str(log.save(tmp_path_factory.mktemp("first_hour") / "log.npz"))


def test_functions_that_take_a_log_take_its_path(log_file):
    log, path = log_file
    assert training.longest_present(path, 2, 5) == training.longest_present(log, 2, 5)
    assert summary.summarize(path) == summary.summarize(log)
    assert summary.ego_candidates(path) == summary.ego_candidates(log)
    np.testing.assert_array_equal(summary.longest_presence(path), summary.longest_presence(log))
    from_path = diagnostics.one_step_divergence(path)
    np.testing.assert_allclose(from_path.distances, diagnostics.one_step_divergence(log).distances)
    from emdp_drive import egos
    from emdp_drive.evaluation.suite import log_scenarios

    np.testing.assert_array_equal(egos.moving_mask(path), egos.moving_mask(log))
    np.testing.assert_array_equal(egos.interest_columns(path), egos.interest_columns(log))
    assert egos.ego_columns(path, "moving") == egos.ego_columns(log, "moving")
    assert egos.selection_summary([path], "all") == egos.selection_summary([log], "all")
    by_path, by_log = log_scenarios(path, "moving"), log_scenarios([log], "moving")
    assert [(s.ego, s.start, s.end) for s in by_path] == [(s.ego, s.start, s.end) for s in by_log]
    assert [s.name for s in log_scenarios([path])] == ["log"]
    from emdp_drive.errors import ConfigError
    from emdp_drive.evaluation import Scenario

    scenario = Scenario("by_path", path, ego=0)
    assert scenario.log.num_steps == log.num_steps and str(scenario.log_path) == path
    assert scenario.window() == Scenario("by_log", log, ego=0).window()
    with pytest.raises(ConfigError, match="'log' must be a DrivingLog or a path"):
        Scenario("bad", 3)


def test_progress_bar_total_is_the_steps_ppo_really_trains(log_file, monkeypatch):
    """``--total-steps 256`` with 256 steps x 4 envs trained 1,024 steps behind a 0/256 bar."""
    from emdp_drive import _progress

    totals = []
    real = _progress.progress_bar
    monkeypatch.setattr(
        _progress, "progress_bar", lambda on, **kw: totals.append(kw["total"]) or real(False)
    )
    _, path = log_file
    model = training.make_ppo(training.driving_vec_env(path, 4), n_steps=16, batch_size=64)
    assert training.steps_trained(model, 100) == 128
    model.learn(100, callback=[training.ProgressBar()])
    assert totals == [128] and model.num_timesteps == 128


def test_the_first_compilation_is_announced_once(monkeypatch, capsys):
    """The notice asks numba's own index (wherever numba keeps its cache: NUMBA_CACHE_DIR,
    next to the modules or the user's cache folder) about the step the task runs."""
    from emdp_drive import _compile_notice as warmup
    from emdp_drive.envs import _fused

    asked = []
    cached = {"value": False}

    def is_cached(dispatcher):
        asked.append(dispatcher)
        return cached["value"]

    monkeypatch.setattr(warmup, "is_cached", is_cached)
    monkeypatch.setattr(warmup, "ANNOUNCED", [])
    step = (_fused.fused_step_parallel, _fused.fused_reset, _fused.fused_observe)
    warmup.announce_compilation(*step)
    warmup.announce_compilation(*step)
    err = capsys.readouterr().err
    assert err.count("compiling the batched step once") == 1 and "emdp-drive compile" in err
    assert asked == [_fused.fused_step_parallel]  # the kernel the task runs
    cached["value"], asked[:] = True, []
    monkeypatch.setattr(warmup, "ANNOUNCED", [])
    warmup.announce_compilation(_fused.fused_step, _fused.fused_reset, _fused.fused_observe)
    assert capsys.readouterr().err == ""  # an up-to-date cache: nothing to wait for
    assert asked == [_fused.fused_step, _fused.fused_reset, _fused.fused_observe]


def test_the_recipe_shows_one_bar_over_every_checkpoint_chunk(log_file, monkeypatch):
    """Before: the demo showed five bars, one per checkpoint chunk, each restarting at 0/8000
    and ending at 8192 steps, with no overall ETA."""
    from emdp_drive import _progress
    from emdp_drive.baselines.recipe import (
        DrivingRecipe,
        ValidationScorer,
        planned_timesteps,
        train_driving_ppo,
    )

    bars = []

    class Bar:
        def __init__(self, **kwargs):
            self.total, self.n, self.closed, self.postfix = kwargs["total"], 0, False, {}
            bars.append(self)

        def update(self, n):
            self.n += n

        def set_postfix(self, values):
            self.postfix = dict(values)

        def close(self):
            self.closed = True

    monkeypatch.setattr(_progress, "progress_bar", lambda on, **kw: Bar(**kw))
    assert planned_timesteps(40_000, 8_000, 4_096) == 5 * 8_192
    log, _ = log_file
    # chunks of 300 steps, rollouts of 16 x 16 = 256: every chunk trains 512
    recipe = DrivingRecipe(steps=900, num_envs=16, n_steps=16, checkpoints=3, eval_window=20)
    trained = train_driving_ppo(
        [log], ValidationScorer([log], "all", {}, 20), ego="all", recipe=recipe, progress=True
    )
    (bar,) = bars
    assert bar.total == planned_timesteps(900, 300, 256) == 1024
    assert bar.n == bar.total == trained.model.num_timesteps and bar.closed
    assert bar.postfix["val_ade"].endswith(" m")


def test_train_on_logs_reports_the_steps_really_trained(log_file, tmp_path):
    """``emdp-drive train --steps 5000`` trains 8,192 (whole rollouts); the facts say so."""
    from emdp_drive.baselines.presets import train_on_logs

    log, _ = log_file
    path, facts = train_on_logs([log], [log], tmp_path / "m.zip", steps=300)
    assert path.is_file()
    assert facts["steps_trained"] == facts["validation_curve"][-1][0] >= 300
