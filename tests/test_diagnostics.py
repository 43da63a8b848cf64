"""eMDP fidelity diagnostics: Wasserstein-1 against independent solvers, Lemma 5.2, K_bar."""

from __future__ import annotations

import numpy as np
import pytest
from emdp_drive.cli.eval import main
from emdp_drive.evaluation.diagnostics import (
    one_step_divergence,
    value_error_bound,
    wasserstein_assignment,
    wasserstein_lp,
)
from scipy.stats import wasserstein_distance

from emdp_drive.errors import ConfigError
from emdp_drive.log_replay import DrivingLog


def straight_log(
    num_steps: int, num_vehicles: int, dt: float = 0.1, speed: float = 10.0
) -> DrivingLog:
    """Vehicles at constant speed along +x, 4 m apart sideways: exactly what the kernel makes."""
    t = np.arange(num_steps)[:, None] * dt
    zeros = np.zeros((num_steps, num_vehicles))
    return DrivingLog.create(
        x=speed * t + 10.0 * np.arange(num_vehicles), y=zeros + 4.0 * np.arange(num_vehicles),
        heading=zeros, speed=zeros + speed, length=np.full(num_vehicles, 4.5),
        width=np.full(num_vehicles, 1.8), valid=np.ones((num_steps, num_vehicles), bool), dt=dt,
    )  # fmt: skip


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_one_dimensional_closed_form_with_sorted_samples(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(0, 1, 12), rng.normal(0.7, 2, 12)
    closed_form = np.mean(np.abs(np.sort(a) - np.sort(b)))  # the 1-D optimal plan is monotone
    assert wasserstein_assignment(a, b) == pytest.approx(closed_form, rel=1e-9)
    assert wasserstein_lp(a, b) == pytest.approx(closed_form, rel=1e-6)


def test_unequal_sizes_match_scipy_in_one_dimension():
    rng = np.random.default_rng(7)
    a, b = rng.uniform(0, 3, 9), rng.uniform(1, 5, 14)
    assert wasserstein_lp(a, b) == pytest.approx(wasserstein_distance(a, b), rel=1e-6)


def test_lp_and_assignment_agree_in_two_dimensions():
    rng = np.random.default_rng(11)
    for _ in range(3):
        a, b = rng.normal(size=(10, 2)), rng.normal(1.0, 1.5, size=(10, 2))
        assert wasserstein_lp(a, b) == pytest.approx(wasserstein_assignment(a, b), rel=1e-6)


def test_translation_moves_every_sample_by_the_shift():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(8, 2))
    shift = np.array([3.0, -4.0])
    assert wasserstein_assignment(a, a + shift) == pytest.approx(5.0)
    assert wasserstein_lp(a, a + shift) == pytest.approx(5.0, rel=1e-6)
    assert wasserstein_lp(a, a) == pytest.approx(0.0, abs=1e-9)


def test_sample_errors():
    with pytest.raises(ConfigError, match="equal-size"):
        wasserstein_assignment(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ConfigError, match="dimensions differ"):
        wasserstein_lp(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ConfigError, match="NaN"):
        wasserstein_lp(np.array([np.nan]), np.array([1.0]))


def test_value_error_bound_formula_and_its_condition():
    # gamma L_R K / ((1 - gamma)(1 - gamma L)) = 0.5 * 2 * 0.1 / (0.5 * 0.5)
    assert value_error_bound(0.5, 2.0, 0.1, 1.0) == pytest.approx(0.4)
    # L_bar = 0 leaves gamma L_R K / (1 - gamma)
    assert value_error_bound(0.9, 1.0, 0.2, 0.0) == pytest.approx(0.9 * 0.2 / 0.1)
    with pytest.raises(ConfigError, match="gamma \\* L_bar = .* must be < 1"):
        value_error_bound(0.9, 1.0, 0.1, 1.2)
    with pytest.raises(ConfigError, match="'gamma' must be in \\(0, 1\\)"):
        value_error_bound(1.0, 1.0, 0.1, 0.5)
    with pytest.raises(ConfigError, match=">= 0"):
        value_error_bound(0.5, -1.0, 0.1, 0.5)


def test_kernel_made_log_has_zero_divergence_and_a_jump_shows_up():
    log = straight_log(num_steps=40, num_vehicles=3)
    exact = one_step_divergence(log)
    assert exact.distances.size == 39 * 3
    assert exact.k_bar == pytest.approx(0.0, abs=1e-9)
    jumped_y = log.y.copy()
    jumped_y[20:, 1] += 0.3  # vehicle 1 slides 0.3 m sideways in one step, heading unchanged
    jumped = DrivingLog.create(
        x=log.x, y=jumped_y, heading=log.heading, speed=log.speed, length=log.length,
        width=log.width, valid=log.valid, ids=log.ids, dt=log.dt,
    )  # fmt: skip
    result = one_step_divergence(jumped)
    assert result.k_bar == pytest.approx(0.3, abs=1e-6)
    assert np.count_nonzero(result.distances > 1e-6) == 1
    assert result.mean == pytest.approx(0.3 / result.distances.size, abs=1e-8)


def test_fidelity_command_prints_k_bar_and_the_bound(tmp_path, capsys):
    log = straight_log(num_steps=30, num_vehicles=2)
    y = log.y.copy()
    y[10:, 0] += 0.5
    path = DrivingLog.create(
        x=log.x, y=y, heading=log.heading, speed=log.speed, length=log.length, width=log.width,
        valid=log.valid, ids=log.ids, dt=log.dt,
    ).save(tmp_path / "log.npz")  # fmt: skip
    code = main(["fidelity", str(path), "--gamma", "0.9", "--transition-lipschitz", "0.5"])
    out = capsys.readouterr().out
    assert code == 0
    assert "K_bar (max) 0.5 m" in out
    expected = value_error_bound(0.9, 1.0, 0.5, 0.5)
    assert f"{expected:.6g}" in out
    code = main(["fidelity", str(path), "--gamma", "0.9", "--transition-lipschitz", "2"])
    assert code == 2
    assert "must be < 1" in capsys.readouterr().err
