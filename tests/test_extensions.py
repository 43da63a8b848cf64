"""Terms and observation features of a user's own: they keep the compiled step and give the
numbers the NumPy path gives; a user log format plugs into detection. (The one-file exercises
themselves run in docs/extending.md.)"""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive import registry
from emdp_drive.baselines.bc import driving_expert_pairs
from emdp_drive.envs import DrivingTask, EgoReplayVecEnv, _fused
from emdp_drive.envs.compiled_terms import COMPILED_TERMS
from emdp_drive.errors import ConfigError
from emdp_drive.shaping import CollisionTermination, ProximityCost, state_log_distance
from emdp_drive.sources import detect
from emdp_drive.synthetic import lane_change_log

needs_numba = pytest.mark.skipif(not _fused.AVAILABLE, reason="needs numba (the 'fast' extra)")


class NearestGapCost:
    """Reads the replayed vehicles: -0.01 / max(distance to the nearest valid one, 1)."""

    name = "nearest_gap"

    def __call__(self, transition):
        others = transition.unresponsive
        dx = others["x"] - transition.responsive[:, :1]
        dy = others["y"] - transition.responsive[:, 1:2]
        dist = np.where(others["valid"], np.hypot(dx, dy), np.inf).min(axis=1)
        return -0.01 / np.maximum(dist, 1.0)


class TooSlow:
    """Ends an episode when the ego drops below ``speed`` [m/s]."""

    name = "too_slow"

    def __init__(self, speed: float) -> None:
        self.speed = speed

    def __call__(self, transition):
        return transition.responsive[:, 3] < self.speed


class GapAhead:
    """Two columns: the nearest replayed vehicle's distance and bearing, from the others."""

    name = "gap_ahead"
    size = 2

    def __call__(self, inputs):
        others = inputs.others
        dx = others["x"] - inputs.ego[:, :1]
        dy = others["y"] - inputs.ego[:, 1:2]
        dist = np.where(others["valid"], np.hypot(dx, dy), 1e3)
        nearest = dist.argmin(axis=1)
        rows = np.arange(len(nearest))
        bearing = np.arctan2(dy[rows, nearest], dx[rows, nearest]) - inputs.ego[:, 2]
        return np.stack([np.minimum(dist[rows, nearest], 100.0) / 50.0, np.sin(bearing)], -1)


class PositionOnly:
    """-||(x, y) - expert (x, y)|| [m]: a second log distance the compiled step has no slot for."""

    name = "xy"

    def __call__(self, transition):
        delta = transition.responsive[:, :2] - transition.expert[:, :2]
        return -np.hypot(delta[:, 0], delta[:, 1])


class StepCount:
    name = "step_count"
    size = 1

    def __call__(self, inputs):
        return inputs.step / 100.0  # [B] is accepted for a one-column feature


@pytest.fixture(scope="module")
def logs():
    return [lane_change_log(seed=s, duration=10.0, vehicles_per_lane=3 + s) for s in range(2)]


def _make(logs, backend, steps_per_action=1):
    return EgoReplayVecEnv(
        logs,
        num_envs=16,
        ego="all",
        seed=3,
        backend=backend,
        reward_terms=(state_log_distance(), NearestGapCost(), ProximityCost()),
        terminations=(CollisionTermination(), TooSlow(speed=23.5)),
        features=(GapAhead(), StepCount()),
        steps_per_action=steps_per_action,
        info_terms=True,
    )


@needs_numba
@pytest.mark.parametrize("steps_per_action", [1, 3])
def test_user_terms_and_features_keep_the_compiled_step_with_numpy_numbers(logs, steps_per_action):
    envs = {b: _make(logs, b, steps_per_action) for b in ("numpy", "numba")}
    assert envs["numba"].task.backend == "numba"
    size = envs["numpy"].task.observation_config.size + 3
    assert envs["numba"].observation_space.shape == (size,)
    first = {b: env.reset() for b, env in envs.items()}
    np.testing.assert_allclose(first["numpy"], first["numba"], atol=1e-5)
    rng = np.random.default_rng(0)
    ended = {"too_slow": 0, "done": 0}
    for _ in range(120):
        # expert actions with hard braking now and then, so TooSlow fires
        expert = envs["numpy"].expert_action()
        brake = rng.random(16) < 0.5
        action = np.where(brake[:, None], [-1.0, 0.0], expert).astype(np.float32)
        out = {b: env.step(action) for b, env in envs.items()}
        (obs_a, rew_a, done_a, info_a), (obs_b, rew_b, done_b, info_b) = out["numpy"], out["numba"]
        np.testing.assert_array_equal(done_a, done_b)
        np.testing.assert_allclose(rew_a, rew_b, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(obs_a, obs_b, atol=1e-5)
        for a, b in zip(info_a, info_b, strict=True):
            assert a.keys() == b.keys()
            for key in ("nearest_gap", "too_slow", "collision"):
                if key in a:
                    np.testing.assert_allclose(a[key], b[key], atol=1e-9)
            ended["too_slow"] += bool(a.get("too_slow", False))
        ended["done"] += int(done_a.sum())
    assert ended["too_slow"] > 0 and ended["done"] > ended["too_slow"]  # both kinds of end


@needs_numba
def test_a_second_distance_runs_beside_the_compiled_one(logs):
    tasks = {
        b: DrivingTask(
            logs,
            num_slots=8,
            seed=0,
            backend=b,
            reward_terms=(state_log_distance(), PositionOnly()),
        )
        for b in ("numpy", "numba")
    }
    for task in tasks.values():
        task.reset()
    action = np.tile([[0.4, -0.1]], (8, 1))
    for _ in range(30):
        results = {b: t.step(t.physical_action(action)) for b, t in tasks.items()}
        np.testing.assert_allclose(results["numpy"][0], results["numba"][0], atol=1e-6)
        np.testing.assert_allclose(results["numpy"][3]["xy"], results["numba"][3]["xy"], atol=1e-9)
        assert (results["numba"][3]["xy"] <= 0).all()
        for b, task in tasks.items():  # the same seed: the same new starts
            _, terminated, truncated, _ = results[b]
            task.reset(terminated | truncated)


def test_compiled_terms_are_listed_in_one_table():
    kinds = {entry.kind for entry in COMPILED_TERMS.values()}
    assert kinds == {"reward", "termination"}
    roles = [entry.role for entry in COMPILED_TERMS.values()]
    assert len(roles) == len(set(roles))


def test_bc_pairs_carry_the_user_features(logs):
    task = DrivingTask(logs[:1], features=(StepCount(),), backend="numpy")
    observations, actions = driving_expert_pairs(task)
    assert observations.shape[1] == task.observation_size
    steps = np.concatenate([np.arange(n - 1) for n in task.demos.lengths])
    np.testing.assert_allclose(observations[:, -1], steps / 100.0, rtol=1e-6)
    assert len(actions) == len(observations)


@pytest.mark.parametrize(
    ("features", "message"),
    [
        (StepCount(), "tuple of observation features"),
        ((object(),), "lacks the ObservationFeature contract"),
        ((StepCount(), StepCount()), "used twice"),
        ((type("Zero", (), {"name": "z", "size": 0, "__call__": lambda s, i: 0})(),), "size 0"),
        (
            (type("Ego", (), {"name": "ego", "size": 1, "__call__": lambda s, i: 0})(),),
            "used twice",
        ),
    ],
)
def test_bad_features_are_refused_by_name(logs, features, message):
    with pytest.raises(ConfigError, match=message):
        DrivingTask(logs, features=features)


@pytest.mark.parametrize("backend", ["numpy", "numba"] if _fused.AVAILABLE else ["numpy"])
def test_a_feature_returning_nan_or_the_wrong_shape_is_named(logs, backend):
    class Broken:
        name = "broken"
        size = 2

        def __init__(self, value):
            self.value = value

        def __call__(self, inputs):
            return self.value(len(inputs.ego))

    for value, message in (
        (lambda b: np.full((b, 2), np.nan), "'broken' returned NaN"),
        (lambda b: np.zeros((b, 3)), r"'broken' returned shape \(\d+, 3\)"),
    ):
        task = DrivingTask(logs, features=(Broken(value),), backend=backend, num_slots=2)
        with pytest.raises(ConfigError, match=message):
            task.reset()
            task.observe()


def test_register_format_reads_by_content(tmp_path):
    calls = []

    def reader(path, **options):
        calls.append(path)
        return lane_change_log(seed=0, duration=3.0)

    detect.register_format("test-format", reader, lambda path, head: head.startswith(b"TESTLOG"))
    try:
        path = tmp_path / "drive.bin"
        path.write_bytes(b"TESTLOG\n")
        assert detect.detect_format(path) == "test-format"
        log = detect.read_any(path)
        assert calls == [path] and log.num_steps == lane_change_log(seed=0, duration=3.0).num_steps
        other = tmp_path / "other.bin"
        other.write_bytes(b"nothing we know\n")
        with pytest.raises(Exception, match="other.bin"):
            detect.detect_format(other)
        with pytest.raises(ConfigError, match="'csv' is built in"):
            detect.register_format("csv", reader, lambda p, h: False)
        with pytest.raises(ConfigError, match="callables"):
            detect.register_format("x", "not callable", lambda p, h: False)  # type: ignore[arg-type]
    finally:
        registry.FORMATS.unregister("test-format")
    assert "test-format" not in registry.FORMATS


@needs_numba
def test_a_user_termination_ends_the_slot_on_the_compiled_step(logs):
    task = DrivingTask(logs, num_slots=4, seed=0, terminations=(TooSlow(speed=1e3),))
    assert task.backend == "numba"
    task.reset()
    _, terminated, _, terms = task.step(task.physical_action(np.zeros((4, 2))))
    assert terminated.all() and terms["too_slow"].all()
    assert task.sim.needs_reset.all()
    with pytest.raises(ConfigError, match="reset"):
        task.step(task.physical_action(np.zeros((4, 2))))
