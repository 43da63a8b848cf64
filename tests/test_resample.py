"""`DrivingLog.resample`: interpolation, heading unwrapping across ±pi, validity, and agreement with
a slow per-vehicle reference on random logs and on a real SUMO recording."""

from __future__ import annotations

import _real_logs
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emdp_drive.errors import ConfigError
from emdp_drive.log_replay import DrivingLog


def _log(heading, valid=None, dt=0.1, x=None, t0=0.0) -> DrivingLog:
    heading = np.asarray(heading, np.float64).reshape(len(heading), -1)
    steps, vehicles = heading.shape
    x = np.arange(steps, dtype=np.float64)[:, None] * np.ones(vehicles) if x is None else x
    return DrivingLog.create(
        x=x,
        y=2.0 * x,
        heading=heading,
        speed=np.broadcast_to(np.arange(steps, dtype=np.float64)[:, None], heading.shape),
        length=np.full(vehicles, 4.5),
        width=np.full(vehicles, 1.8),
        valid=np.ones(heading.shape, bool) if valid is None else np.asarray(valid),
        dt=dt,
        t0=t0,
    )


def _angle_error(a, b):
    return np.abs((np.asarray(a, np.float64) - b + np.pi) % (2 * np.pi) - np.pi)


def reference_resample(log: DrivingLog, dt: float) -> dict[str, np.ndarray]:
    """Slow reference: per vehicle and new step, find the logged steps around the new time and
    interpolate; heading along the shorter arc; valid only between two valid steps or exactly
    on one."""
    end = (log.num_steps - 1) * log.dt
    count = int(np.floor(end / dt + 1e-9)) + 1
    out = {name: np.zeros((count, log.num_vehicles)) for name in ("x", "y", "heading", "speed")}
    out["valid"] = np.zeros((count, log.num_vehicles), bool)
    for k in range(count):
        position = k * dt / log.dt
        lower = min(int(np.floor(position + 1e-9)), log.num_steps - 1)
        frac = position - lower
        exact = abs(frac) < 1e-9
        upper = min(lower + 1, log.num_steps - 1)
        for n in range(log.num_vehicles):
            if exact:
                if not log.valid[lower, n]:
                    continue
                weights = (1.0, 0.0)
            elif log.valid[lower, n] and log.valid[upper, n]:
                weights = (1.0 - frac, frac)
            else:
                continue
            out["valid"][k, n] = True
            for name in ("x", "y", "speed"):
                values = getattr(log, name)
                out[name][k, n] = weights[0] * values[lower, n] + weights[1] * values[upper, n]
            start = float(log.heading[lower, n])
            turn = _angle_error(float(log.heading[upper, n]), start) * np.sign(
                np.sin(float(log.heading[upper, n]) - start)
            )
            out["heading"][k, n] = start + weights[1] * turn
    return out


def _assert_matches_reference(log: DrivingLog, dt: float) -> DrivingLog:
    fast = log.resample(dt)
    slow = reference_resample(log, dt)
    np.testing.assert_array_equal(fast.valid, slow["valid"])
    valid = fast.valid
    for name in ("x", "y", "speed"):
        np.testing.assert_allclose(
            getattr(fast, name)[valid], slow[name][valid], rtol=1e-5, atol=1e-4
        )
    assert _angle_error(fast.heading[valid], slow["heading"][valid]).max(initial=0.0) < 1e-5
    return fast


def test_positions_are_interpolated_linearly():
    log = _log(np.zeros(5))
    half = log.resample(0.05)
    assert half.num_steps == 9 and half.dt == 0.05
    np.testing.assert_allclose(half.x[:, 0], np.arange(9) * 0.5)
    np.testing.assert_allclose(half.y[:, 0], np.arange(9) * 1.0)
    np.testing.assert_allclose(half.speed[:, 0], np.arange(9) * 0.5)
    third = log.resample(0.1 / 3)
    np.testing.assert_allclose(third.x[:, 0], np.arange(13) / 3, atol=1e-9)


def test_heading_is_unwrapped_across_plus_minus_pi():
    # 3.0 -> 3.1 -> -3.1 (crossing +pi, a left turn of 0.083 rad) -> -3.0
    log = _log([3.0, 3.1, -3.1, -3.0])
    half = log.resample(0.05)
    expected = np.array([3.0, 3.05, 3.1, np.pi, 3.1 + 2 * (np.pi - 3.1), -3.05, -3.0])
    assert _angle_error(half.heading[:, 0], expected).max() < 1e-6
    # the midpoint of 3.1 and -3.1 is pi, never 0 (what a naive interpolation would give)
    assert _angle_error(half.heading[3, 0], 0.0) > 3.0
    assert np.all((half.heading >= -np.pi) & (half.heading < np.pi))


def test_heading_unwrap_is_not_confused_by_invalid_gaps():
    heading = np.array([3.1, 3.1, 0.0, -3.1, 3.1, -3.1])
    valid = np.array([1, 1, 0, 1, 1, 1], bool)
    _assert_matches_reference(_log(heading, valid=valid[:, None]), 0.05)


def test_validity_is_respected():
    valid = np.array([[1, 1], [1, 0], [1, 1], [0, 1], [1, 1]], bool)
    log = _log(np.zeros((5, 2)), valid=valid)
    half = log.resample(0.05)
    # vehicle 1: no step between 0.0 and 0.2 s since it is missing at 0.1 s
    assert half.valid[:, 1].tolist() == [True, False, False, False, True, True, True, True, True]
    assert half.valid[:, 0].tolist() == [True] * 5 + [False, False, False, True]
    coarse = log.resample(0.2)  # lands exactly on steps 0, 2, 4
    np.testing.assert_array_equal(coarse.valid, valid[::2])
    np.testing.assert_allclose(coarse.x[coarse.valid], log.x[::2][valid[::2]])


def test_same_dt_is_the_identity_and_t0_is_kept():
    log = _log(np.linspace(-3.0, 3.0, 7), t0=12.5)
    same = log.resample(log.dt)
    for name in ("x", "y", "speed", "valid"):
        np.testing.assert_array_equal(getattr(same, name), getattr(log, name))
    assert _angle_error(same.heading, log.heading).max() < 1e-6
    assert same.t0 == 12.5 and same.metadata["resampled_from_dt"] == log.dt
    assert log.resample(0.25).duration <= log.duration


def test_rejects_a_bad_step():
    log = _log(np.zeros(3))
    for bad in (0.0, -0.1, float("nan"), float("inf")):
        with pytest.raises(ConfigError, match="dt"):
            log.resample(bad)


@settings(max_examples=40, deadline=None)
@given(
    data=st.data(),
    steps=st.integers(2, 12),
    vehicles=st.integers(1, 4),
    new_dt=st.sampled_from([0.03, 0.05, 0.07, 0.1, 0.15, 0.2, 0.35]),
)
def test_matches_the_slow_reference_on_random_logs(data, steps, vehicles, new_dt):
    heading = data.draw(
        st.lists(
            st.floats(-np.pi, np.pi - 1e-6), min_size=steps * vehicles, max_size=steps * vehicles
        )
    )
    valid = data.draw(st.lists(st.booleans(), min_size=steps * vehicles, max_size=steps * vehicles))
    valid = np.array(valid).reshape(steps, vehicles)
    valid[0, 0] = True
    x = np.cumsum(np.array(heading).reshape(steps, vehicles), axis=0)
    log = _log(np.array(heading).reshape(steps, vehicles), valid=valid, x=x)
    _assert_matches_reference(log, new_dt)


def test_real_sumo_log_up_and_down_again():
    log = _real_logs.sumo_log("onramp")
    fine = _assert_matches_reference(log, 0.05)
    back = fine.resample(0.1)
    np.testing.assert_array_equal(back.valid, log.valid)
    np.testing.assert_allclose(back.x[log.valid], log.x[log.valid], atol=1e-6)
    assert _angle_error(back.heading[log.valid], log.heading[log.valid]).max() < 1e-5
    assert back.road is log.road
