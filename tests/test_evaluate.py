"""Closed-loop scenario evaluation: the shipped suite, policies, batching, suite files, Ray."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from emdp_drive.envs import EgoReplayEnv
from emdp_drive.errors import ConfigError
from emdp_drive.evaluation import (
    ConstantVelocity,
    ExpertReplay,
    ObservationPolicy,
    RandomPolicy,
    Scenario,
    evaluate,
    load_suite,
    planner,
)
from emdp_drive.evaluation.metrics import Thresholds
from emdp_drive.synthetic import lane_change_log

SUITE = Path(__file__).resolve().parents[1] / "emdp_drive" / "suites" / "basic" / "suite.toml"


@pytest.fixture(scope="module")
def suite():
    return load_suite(SUITE)


@pytest.fixture(scope="module")
def synthetic_scenarios():
    log = lane_change_log(duration=12.0)
    return [
        Scenario("lane_change", log, ego="ego", start=0.0, end=8.0),
        Scenario("other_car", log, ego="veh3", start=1.0, end=6.0),
        Scenario("late_window", log, ego="ego", start=4.0, end=11.0),
    ]


def test_shipped_suite_is_small_and_has_the_four_scenarios(suite):
    assert [s.name for s in suite] == ["car_following", "cut_in", "merge", "stop_and_go"]
    total = sum(p.stat().st_size for p in SUITE.parent.glob("*.npz"))
    assert total < 300 * 1024
    assert all(s.log.road is not None for s in suite)


def test_expert_replay_passes_the_shipped_suite(suite):
    report = evaluate("expert", suite)
    assert report.passed, report.summary()
    for result in report.results:
        assert result.termination == "end"
        assert result.metrics["ade"] < 0.05  # the kernel tracks SUMO's ego to centimetres
        assert result.metrics["collided"] == 0.0


def test_constant_velocity_fails_cut_in_and_stop_and_go_by_collision(suite):
    ended = evaluate(ConstantVelocity(), suite, terminate_on_collision=True)
    runs_on = evaluate(ConstantVelocity(), suite)  # the default: counted, not ended
    expert = evaluate("expert", suite)
    for name in ("cut_in", "stop_and_go"):
        result = ended[name]
        assert not result.passed
        assert result.termination == "collision"
        assert result.metrics["collided"] == 1.0
        assert "allow_collision" in [c.name for c in result.failures]
        # the rollout stops at the collision: simulated steps = collision time / dt
        assert result.steps == round(result.metrics["collision_time"] / 0.1)
        assert result.rollout.valid[0].sum() == result.steps + 1
        # by default it runs on over the expert's whole window, the collision still counted
        full = runs_on[name]
        assert not full.passed and "allow_collision" in [c.name for c in full.failures]
        assert full.termination == "end" and full.steps == expert[name].steps > result.steps
        assert full.metrics["collided"] == 1.0
        assert full.metrics["collision_time"] == result.metrics["collision_time"]
    assert not ended.passed and not runs_on.passed


def test_batched_loop_matches_the_gymnasium_env_step_by_step(synthetic_scenarios):
    """Slow reference: the B = 1 gymnasium adapter driven by hand with the same actions."""
    scenario = synthetic_scenarios[1]
    result = evaluate(RandomPolicy(seed=4), synthetic_scenarios, batch_size=3).results[1]
    env = EgoReplayEnv(scenario.sub_log(), terminations=())
    env.reset(options={"episode": 0, "start": 0})
    policy = RandomPolicy(seed=4)
    keys = policy._keys(np.array([1]))
    from emdp_drive.core import counter_uniform

    states = [env.sim.responsive[0].copy()]
    for t in range(result.steps):
        counter = np.array([2 * t], np.uint64)
        action = np.array(
            [counter_uniform(keys, counter)[0], counter_uniform(keys, counter + np.uint64(1))[0]]
        )
        *_, info = env.step((action * 2 - 1).astype(np.float32))
        states.append(info["ego"])
    np.testing.assert_allclose(result.rollout.ego[0, : len(states)], np.array(states), atol=1e-9)


def test_results_do_not_depend_on_batch_size(synthetic_scenarios):
    one = evaluate(RandomPolicy(seed=1), synthetic_scenarios, batch_size=1)
    many = evaluate(RandomPolicy(seed=1), synthetic_scenarios, batch_size=8)
    for a, b in zip(one.results, many.results, strict=True):
        assert a.metrics == pytest.approx(b.metrics)
        np.testing.assert_array_equal(a.rollout.ego, b.rollout.ego)


def test_random_policy_is_seeded(synthetic_scenarios):
    first = evaluate(RandomPolicy(seed=3), synthetic_scenarios[:1])
    again = evaluate(RandomPolicy(seed=3), synthetic_scenarios[:1])
    other = evaluate(RandomPolicy(seed=4), synthetic_scenarios[:1])
    np.testing.assert_array_equal(first.results[0].rollout.ego, again.results[0].rollout.ego)
    assert not np.allclose(first.results[0].rollout.ego, other.results[0].rollout.ego)


def test_planner_sees_the_past_of_the_expert_only(synthetic_scenarios):
    seen = []

    @planner
    def hold_speed(state):
        seen.append(state)
        return np.zeros((state.ego.shape[0], 2))

    report = evaluate(hold_speed, synthetic_scenarios, batch_size=3, thresholds=Thresholds())
    reference = evaluate(ConstantVelocity(), synthetic_scenarios, batch_size=3)
    for a, b in zip(report.results, reference.results, strict=True):
        assert a.metrics == pytest.approx(b.metrics)
    for state in seen:
        np.testing.assert_array_equal(state.history_valid.sum(axis=1), state.step + 1)
        assert np.all(state.expert_history[~state.history_valid] == 0.0)
    later = seen[20]
    log = synthetic_scenarios[0].log
    column = log.index_of("ego")
    np.testing.assert_allclose(later.expert_history[0, 20, 0], log.x[20, column])
    assert later.others["x"].shape[0] == 3 and later.time[0] == pytest.approx(2.0)


def test_observation_callables_and_predict_objects_are_adapted(synthetic_scenarios):
    shapes = []

    def batched(obs):
        shapes.append(obs.shape)
        return np.zeros((obs.shape[0], 2), np.float32)

    def single(obs):
        shapes.append(obs.shape)
        return np.zeros(2, np.float32)

    class FakeModel:
        def predict(self, obs, deterministic=True):
            return np.zeros((obs.shape[0], 2), np.float32), None

    reference = evaluate(ConstantVelocity(), synthetic_scenarios).results
    for policy in (batched, ObservationPolicy(single, batched=False), FakeModel()):
        results = evaluate(policy, synthetic_scenarios).results
        for a, b in zip(results, reference, strict=True):
            assert a.metrics == pytest.approx(b.metrics)
    size = 5 + 8 * 8 + 10 + 4  # ego, 8 neighbours, leaders, lane (the synthetic logs have roads)
    assert (3, size) in shapes and (size,) in shapes


def test_discrete_tasks_and_reference_policy_errors(synthetic_scenarios):
    report = evaluate(ConstantVelocity(), synthetic_scenarios[:1], action="discrete")
    reference = evaluate(ConstantVelocity(), synthetic_scenarios[:1])
    assert report.results[0].metrics == pytest.approx(reference.results[0].metrics)
    with pytest.raises(ConfigError, match="continuous"):
        evaluate(ExpertReplay(), synthetic_scenarios[:1], action="discrete")
    with pytest.raises(ConfigError, match="unknown policy 'greedy'"):
        evaluate("greedy", synthetic_scenarios)
    with pytest.raises(ConfigError, match="executor"):
        evaluate("expert", synthetic_scenarios, executor="dask")


def test_bare_logs_become_whole_log_scenarios(tmp_path):
    log = lane_change_log(duration=5.0)
    path = log.save(tmp_path / "drive.npz")
    report = evaluate("expert", [path], thresholds=Thresholds(max_ade=0.1))
    assert [r.name for r in report.results] == ["drive"]
    assert report.results[0].steps == log.num_steps - 1
    assert report.passed


def write_suite(folder: Path, text: str) -> Path:
    lane_change_log(duration=6.0).save(folder / "drive.npz")
    path = folder / "suite.toml"
    path.write_text(text, encoding="utf-8")
    return path


GOOD = """
[suite]
name = "mine"
[suite.thresholds]
max_ade = 0.5

[[scenario]]
name = "a"
log = "drive.npz"
ego = "ego"
start = 1.0
end = 4.0
[scenario.thresholds]
max_ade = 0.2
min_ttc = 1.0
"""


def test_suite_file_defaults_and_overrides(tmp_path):
    suite = load_suite(write_suite(tmp_path, GOOD))
    scenario = suite["a"]
    assert suite.name == "mine"
    assert scenario.thresholds.max_ade == 0.2 and scenario.thresholds.min_ttc == 1.0
    assert scenario.window() == (10, 41)
    result = scenario.run("expert")
    assert result.passed and result.steps == 30


@pytest.mark.parametrize(
    "text, message",
    [
        ("[[scenario]\nlog = 1", "not valid TOML"),
        ("[suite]\nname = 'x'\n", "no scenarios; add \\[\\[scenario\\]\\]"),
        ("[[scenario]]\nname = 'a'\n", "scenario\\[0\\] \\('a'\\): missing key 'log'"),
        ("[[scenario]]\nlog = 'nope.npz'\n", "field 'log' = 'nope.npz': no such file"),
        ("[[scenario]]\nlog = 'drive.npz'\nspeed = 3\n", "unknown key 'speed'; allowed keys"),
        (
            "[[scenario]]\nlog = 'drive.npz'\n[scenario.thresholds]\nmax_speed = 3\n",
            "thresholds: unknown threshold 'max_speed'",
        ),
        (
            "[[scenario]]\nlog = 'drive.npz'\nend = 60.0\n",
            "field 'end' = 60.0 s lies outside the log",
        ),
        ("[[scenario]]\nlog = 'drive.npz'\nstart = 'soon'\n", "field 'start' must be a number"),
        (
            "[[scenario]]\nlog = 'drive.npz'\nego = 'ghost'\n",
            "field 'ego'.*unknown vehicle id 'ghost'",
        ),
        ("[[scenario]]\nlog = 'drive.npz'\nstart = 3.0\nend = 3.0\n", "make 'end' later"),
        (
            "[[scenario]]\nname = 'a'\nlog = 'drive.npz'\n[[scenario]]\nname = 'a'\nlog = 'drive.npz'\n",
            "duplicate scenario name 'a'",
        ),
        (
            "[suite]\nname = 'x'\ncolour = 'red'\n[[scenario]]\nlog = 'drive.npz'\n",
            "unknown key 'colour'",
        ),
    ],
)
def test_bad_suite_files_name_the_file_key_and_fix(tmp_path, text, message):
    path = write_suite(tmp_path, text)
    with pytest.raises(ConfigError, match=message) as info:
        load_suite(path)
    assert str(path) in str(info.value)


def test_missing_suite_and_absent_ego(tmp_path):
    with pytest.raises(ConfigError, match="no such suite file"):
        load_suite(tmp_path / "missing.toml")
    log = lane_change_log(duration=12.0, seed=0)
    late = next(c for c in range(1, log.num_vehicles) if not log.valid[:, c].all())
    window = Scenario("gap", log, ego=int(late))
    with pytest.raises(
        ConfigError,
        match="'veh[0-9]+' is absent at t = .* choose 'start'/'end' within its presence",
    ):
        window.window()


def test_ray_executor_gives_the_local_results(synthetic_scenarios):
    import ray

    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        remote = evaluate(RandomPolicy(seed=2), synthetic_scenarios, batch_size=2, executor="ray")
    finally:
        ray.shutdown()
    local = evaluate(RandomPolicy(seed=2), synthetic_scenarios, batch_size=2)
    assert [r.name for r in remote.results] == [r.name for r in local.results]
    for a, b in zip(remote.results, local.results, strict=True):
        assert a.metrics == pytest.approx(b.metrics)
        np.testing.assert_array_equal(a.rollout.ego, b.rollout.ego)


@pytest.mark.parametrize("key", ["start", "end"])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_non_finite_suite_times_are_config_errors(tmp_path, key, value):
    """Before: ``start = nan`` raised a raw ValueError deep in the window computation."""
    path = write_suite(tmp_path, f"[[scenario]]\nlog = 'drive.npz'\n{key} = {value}\n")
    with pytest.raises(ConfigError, match=rf"field '{key}' must be a finite number") as info:
        load_suite(path)
    assert str(path) in str(info.value)


def test_an_unknown_ego_names_its_field_once(tmp_path):
    path = write_suite(tmp_path, "[[scenario]]\nlog = 'drive.npz'\nego = 'ghost'\n")
    with pytest.raises(ConfigError) as info:
        load_suite(path)
    assert str(info.value).count("field 'ego'") == 1  # before: "field 'ego': field 'ego':"
