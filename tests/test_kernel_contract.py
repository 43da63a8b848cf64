"""The kernel contract cannot give silently wrong answers: the compiled step runs a kernel only
when its exact class declares the compiled form, and continuous actions go through the kernel's
own ``scale_action``, as discrete ones do."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from _logs import straight_log

from emdp_drive.ego_kernel import BicycleParams, KinematicBicycle
from emdp_drive.envs import _fused
from emdp_drive.envs.task import DrivingTask


class Drifting(KinematicBicycle):
    """A bicycle that also drifts 1 m along +y every step (a changed ``forward``)."""

    def forward(self, state: np.ndarray, action: np.ndarray) -> np.ndarray:
        out = super().forward(state, action)
        out[..., 1] += 1.0
        return out


class DeclaredBicycle(KinematicBicycle):
    """A subclass that says its step is the compiled one."""

    def compiled_params(self) -> np.ndarray:
        return super().compiled_params()


class Squared(KinematicBicycle):
    """A non-linear action mapping: physical = sign(u) u^2 times the scale."""

    def scale_action(self, normalised: np.ndarray) -> np.ndarray:
        u = np.clip(np.asarray(normalised, np.float64), -1.0, 1.0)
        return super().scale_action(np.sign(u) * u * u)


@pytest.fixture
def log():
    return straight_log(num_steps=30)


def test_a_subclass_that_changes_forward_runs_its_own_step_loudly(log):
    kernel = Drifting(BicycleParams(dt=log.dt))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        task = DrivingTask(log, kernel=kernel, terminations=(), seed=0)
    assert task.backend == "numpy"
    if _fused.AVAILABLE:
        assert any("does not declare compiled_params" in str(w.message) for w in caught)
    task.reset(None, episode=np.zeros(1, np.int64), start=0)
    before = task.sim.responsive.copy()
    task.step(task.physical_action(np.zeros((1, 2), np.float32)))
    assert task.sim.responsive[0, 1] - before[0, 1] == pytest.approx(1.0, abs=1e-6)


def test_a_subclass_that_declares_the_compiled_form_gets_it(log):
    task = DrivingTask(log, kernel=DeclaredBicycle(BicycleParams(dt=log.dt)), terminations=())
    assert task.backend == "numba"


def test_continuous_actions_use_the_kernels_own_scaling_like_discrete_ones(log):
    kernel = Squared(BicycleParams(dt=log.dt))
    meta = np.array([[0.5, 0.5], [0.0, 0.0]], np.float32)
    continuous = DrivingTask(log, kernel=kernel, terminations=(), backend="numpy")
    discrete = DrivingTask(
        log, kernel=kernel, terminations=(), action="discrete", meta_actions=meta, backend="numpy"
    )
    physical = continuous.physical_action(np.array([[0.5, 0.5]], np.float32))
    np.testing.assert_allclose(physical, kernel.scale_action(np.array([[0.5, 0.5]])))
    np.testing.assert_allclose(physical, discrete.physical_action(np.array([0])))
    assert physical[0, 0] == pytest.approx(0.25 * kernel.params.action_scale[0])
