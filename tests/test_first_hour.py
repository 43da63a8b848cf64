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
