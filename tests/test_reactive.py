"""Reactive replay (``emdp_drive.envs.reactive``): an intruding ego makes its follower brake
along its logged path and the follower rejoins its log once the ego is gone; the NumPy and the
compiled paths agree; with it off the rollouts are today's, bit for bit; bad settings are named.

Regenerate the pure-replay golden (only when the pure eMDP is meant to change) with
``python tests/test_reactive.py --write-golden``."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from emdp_drive.envs import DrivingTask, _fused
from emdp_drive.envs.reactive import ReactiveReplay
from emdp_drive.errors import ConfigError
from emdp_drive.log_replay import DrivingLog
from emdp_drive.shaping import CollisionTermination, ProximityCost, position_log_distance

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_fused_scan import dense_mixed_log

needs_numba = pytest.mark.skipif(not _fused.AVAILABLE, reason="numba is not installed")
GOLDEN = Path(__file__).resolve().parent / "golden" / "driving" / "pure_replay.npz"
TERMS = dict(
    reward_terms=(
        position_log_distance(),
        ProximityCost(min_gap=3.0, time_headway=1.5, min_lateral_gap=0.8, weight=1.0),
    ),
    terminations=(CollisionTermination(),),
)


def one_lane_log(steps: int = 320, speed: float = 10.0) -> DrivingLog:
    """Three cars 12 m apart in one lane along +x at ``speed`` [m/s]: the ego (``lead``, in the
    middle), its follower (``follower``, behind) and a car ahead (``front``)."""
    t = np.arange(steps)[:, None] * 0.1
    x = speed * t + np.array([0.0, 12.0, 24.0])[None, :]
    zeros = np.zeros_like(x)
    return DrivingLog.create(
        x=x,
        y=zeros,
        heading=zeros,
        speed=zeros + speed,
        length=np.full(3, 4.5),
        width=np.full(3, 1.8),
        valid=np.ones(x.shape, bool),
        ids=["follower", "lead", "front"],
        dt=0.1,
    )


def brake_then_leave(t: int) -> np.ndarray:
    """The scripted ego: brake hard for 1.5 s, then steer out of the lane to the left and
    speed up, then drive straight on in the other lane."""
    if t < 15:
        return np.array([[-1.0, 0.0]])
    if t < 25:
        return np.array([[1.0, 0.6]])
    if t < 35:
        return np.array([[1.0, -0.6]])
    return np.array([[0.5, 0.0]])


def scripted_run(backend: str, reactive: ReactiveReplay | None, steps: int = 300):
    task = DrivingTask(
        one_lane_log(),
        ego="lead",
        backend=backend,
        reactive=reactive,
        reward_terms=(position_log_distance(),),
        terminations=(),
    )
    task.reset(episode=0, start=0)
    follower = []  # (x, speed) of the follower as the env shows it
    collided = []
    for t in range(steps):
        task.step(task.physical_action(brake_then_leave(t)))
        others = task.sim.unresponsive
        follower.append((float(others["x"][0, 0]), float(others["speed"][0, 0])))
        collided.append(bool(task.collided()[0]))
    return task, np.array(follower), np.array(collided)


BACKENDS = ["numpy", pytest.param("numba", marks=needs_numba)]


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_intruding_ego_makes_its_follower_brake_and_it_rejoins_the_log(backend):
    log = one_lane_log()
    logged_x = log.x[1:301, 0]
    _, pure, pure_hit = scripted_run(backend, None)
    task, reactive, hit = scripted_run(backend, ReactiveReplay())
    # pure replay: the follower drives on as logged and runs into the braking ego
    np.testing.assert_array_equal(pure[:, 0], logged_x)
    assert pure_hit.any()
    # reactive: it brakes (slower than the log, behind its logged position), never hits the ego
    assert not hit.any()
    assert pure[:, 1].min() == 10.0 and reactive[:, 1].min() < 5.0
    lag = logged_x - reactive[:, 0]
    assert lag.max() > 5.0 and np.all(lag >= -1e-9)
    # ... and once the ego has left its lane it catches up and is exactly on its log again
    peak = int(np.argmax(lag))
    back = peak + int(np.argmax(lag[peak:] <= 0))
    assert 35 < peak < back < 290 and np.all(lag[back:] == 0.0)
    np.testing.assert_array_equal(reactive[back:, 1], 10.0)
    assert np.all(task.reactive_state.column == -1)


def test_expert_replay_stays_pure_replay():
    """An ego that drives its log intrudes on no one: reactive replay changes nothing."""
    log = one_lane_log()
    task = DrivingTask(log, ego="lead", backend="numpy", reactive=ReactiveReplay())
    task.reset(episode=0, start=0)
    for t in range(100):
        task.step(task.physical_action(task.expert_action()))
        others = task.sim.unresponsive
        np.testing.assert_array_equal(others["x"][0, [0, 2]], log.x[t + 1, [0, 2]])
        np.testing.assert_array_equal(others["speed"][0, [0, 2]], log.speed[t + 1, [0, 2]])
        assert np.all(task.reactive_state.column == -1)


def test_reset_clears_a_slots_reactive_vehicles():
    task = DrivingTask(one_lane_log(), ego="lead", backend="numpy", reactive=ReactiveReplay())
    task.reset(episode=0, start=0)
    for t in range(10):
        task.step(task.physical_action(brake_then_leave(t)))
    assert (task.reactive_state.column >= 0).sum() == 1
    task.reset(episode=0, start=3)
    assert np.all(task.reactive_state.column == -1)
    np.testing.assert_array_equal(task.sim.unresponsive["x"][0], one_lane_log().x[3])


class FollowerSpeed:
    """A user feature: the speed [m/s] of column 0 (the follower) as the env shows it."""

    name = "follower_speed"
    size = 1

    def __call__(self, inputs):
        return inputs.others["speed"][:, :1].astype(np.float32)


@pytest.mark.parametrize("backend", BACKENDS)
def test_user_features_read_the_displaced_poses(backend):
    task = DrivingTask(
        one_lane_log(),
        ego="lead",
        backend=backend,
        reactive=ReactiveReplay(),
        features=(FollowerSpeed(),),
        terminations=(),
    )
    task.reset(episode=0, start=0)
    seen = []
    for t in range(20):
        task.step(task.physical_action(brake_then_leave(t)))
        seen.append(float(task.observe()[0, -1]))
    assert min(seen) < 7.0  # the follower braked, and the feature saw it
    assert seen[-1] == pytest.approx(float(task.sim.unresponsive["speed"][0, 0]), abs=1e-6)


def compare_backends(reactive, steps_per_action=1, slots=48, steps=50, threads=1, seed=0):
    """Step a NumPy and a compiled reactive task with the same random actions and autoreset;
    returns how many (slot, step) pairs had reactive vehicles."""
    rng = np.random.default_rng(seed)
    logs = [dense_mixed_log(seed)]
    kwargs = dict(ego="all", num_slots=slots, seed=3, reactive=reactive, **TERMS)
    numpy_task = DrivingTask(logs, backend="numpy", steps_per_action=steps_per_action, **kwargs)
    compiled = DrivingTask(
        logs, backend="numba", steps_per_action=steps_per_action, threads=threads, **kwargs
    )
    tasks = (numpy_task, compiled)
    for task in tasks:
        task.reset()
    reacting = 0
    for _ in range(steps):
        # mostly braking: the egos fall back into the traffic behind them
        actions = rng.uniform(-1, 0.3, (slots, 2)) * np.array([1.0, 0.3])
        out = [task.step(task.physical_action(actions)) for task in tasks]
        a, b = (task.reactive_state for task in tasks)
        np.testing.assert_array_equal(a.column, b.column)
        np.testing.assert_allclose(a.time, b.time, rtol=0, atol=1e-9)
        np.testing.assert_allclose(a.speed, b.speed, rtol=0, atol=1e-9)
        np.testing.assert_allclose(tasks[0].observe(), tasks[1].observe(), rtol=0, atol=1e-6)
        np.testing.assert_allclose(out[0][0], out[1][0], atol=1e-9)
        for k in (1, 2):
            np.testing.assert_array_equal(out[0][k], out[1][k])
        for name in ("proximity", "collision", "log_distance"):
            key = next(n for n in out[0][3] if n.startswith(name.split("_")[0]))
            np.testing.assert_allclose(out[0][3][key], out[1][3][key], atol=1e-9)
        np.testing.assert_array_equal(tasks[0].collided(), tasks[1].collided())
        for key in ("x", "y", "heading", "speed", "valid"):
            np.testing.assert_allclose(
                tasks[0].sim.unresponsive[key], tasks[1].sim.unresponsive[key], atol=1e-9
            )
        reacting += int((a.column >= 0).sum())
        done = out[0][1] | out[0][2]
        for task in tasks:
            task.reset(done)
    return reacting


@needs_numba
@pytest.mark.parametrize("steps_per_action", [1, 3])
def test_compiled_reactive_replay_equals_the_numpy_path(steps_per_action):
    reacting = compare_backends(ReactiveReplay(max_agents=3), steps_per_action)
    assert reacting > 50  # vehicles did react, often


@needs_numba
@pytest.mark.slow
def test_parallel_compiled_reactive_replay_equals_the_numpy_path():
    if _fused.threads() < 2:
        pytest.skip("NUMBA_NUM_THREADS < 2")
    assert compare_backends(ReactiveReplay(), slots=32, steps=30, threads=2, seed=1) > 20


@needs_numba
def test_compiled_reactive_replay_on_an_indexed_replay_equals_the_numpy_path():
    """A replay with the spatial index (>= INDEX_MIN_VEHICLES columns): slots with reactive
    vehicles scan their displaced row whole, the others go through the index."""
    vehicles = _fused.INDEX_MIN_VEHICLES + 4
    rng = np.random.default_rng(4)
    logs = [dense_mixed_log(4, vehicles=vehicles)]
    kwargs = dict(ego="all", num_slots=24, seed=1, reactive=ReactiveReplay(), **TERMS)
    tasks = [DrivingTask(logs, backend=b, **kwargs) for b in ("numpy", "numba")]
    assert tasks[1].spatial_index is not None
    reacting = 0
    for task in tasks:
        task.reset()
    for _ in range(30):
        actions = rng.uniform(-1, 0.2, (24, 2)) * np.array([1.0, 0.2])
        out = [task.step(task.physical_action(actions)) for task in tasks]
        np.testing.assert_allclose(tasks[0].observe(), tasks[1].observe(), rtol=0, atol=1e-6)
        np.testing.assert_allclose(out[0][0], out[1][0], atol=1e-9)
        np.testing.assert_array_equal(tasks[0].collided(), tasks[1].collided())
        reacting += int((tasks[1].reactive_state.column >= 0).sum())
        for task in tasks:
            task.reset(out[0][1] | out[0][2])
    assert reacting > 10


def pure_rollout(backend: str) -> dict[str, np.ndarray]:
    """A fixed autoreset rollout of the pure eMDP (no reactive argument): what the golden holds.
    The golden was written under the "last" termination penalty, so the rollout names it (the
    "held" default is checked against the NumPy path by the other tests here)."""
    rng = np.random.default_rng(11)
    task = DrivingTask(
        [dense_mixed_log(5)],
        ego="all",
        num_slots=16,
        seed=9,
        backend=backend,
        penalize_termination="last",
        **TERMS,
    )
    task.reset()
    obs, rewards, flags = [], [], []
    for _ in range(40):
        actions = rng.uniform(-1, 1, (16, 2))
        reward, terminated, truncated, _ = task.step(task.physical_action(actions))
        obs.append(task.observe().copy())
        rewards.append(reward)
        flags.append(np.stack([terminated, truncated, task.collided()]))
        task.reset(terminated | truncated)
    return {"obs": np.stack(obs), "reward": np.stack(rewards), "flags": np.stack(flags)}


@pytest.mark.parametrize("backend", BACKENDS)
def test_without_reactive_the_rollouts_are_todays_bit_for_bit(backend):
    golden = np.load(GOLDEN)
    rollout = pure_rollout(backend)
    for key, value in rollout.items():
        # the golden was written by the NumPy path; the compiled one matches it to 1e-6
        if backend == "numpy" or key == "flags":
            np.testing.assert_array_equal(value, golden[key], err_msg=key)
        else:
            np.testing.assert_allclose(value, golden[key], rtol=0, atol=1e-6, err_msg=key)
    if backend == "numba":
        np.testing.assert_array_equal(rollout["obs"], golden["obs_numba"])
        np.testing.assert_array_equal(rollout["reward"], golden["reward_numba"])


def full_brake(observation: np.ndarray) -> np.ndarray:
    """Brake as hard as the kernel allows, wheels straight."""
    return np.tile(np.array([[-1.0, 0.0]], np.float32), (observation.shape[0], 1))


@pytest.mark.slow
def test_an_intruding_ego_makes_a_sumo_follower_brake_in_reactive_replay_not_in_replay():
    """test_live_sumo's intrusion test in reactive replay: the braking ego's follower brakes."""
    from test_live_sumo import _follower

    from emdp_drive.evaluation import Scenario, evaluate
    from emdp_drive.sources.sumo import record_sumo

    log = record_sumo("highway", duration=25.0, seed=0)
    scenario = Scenario(name="highway", log=log, ego="ego", start=11.0, end=21.0)
    first, stop = scenario.window()
    follower = _follower(log, first)
    logged_speed = log.speed[first:stop, follower].astype(np.float64)
    runs = {
        name: evaluate(full_brake, [scenario], terminate_on_collision=False, reactive=reactive)
        for name, reactive in (("replay", None), ("reactive", ReactiveReplay()))
    }
    speed = {k: r.results[0].rollout.others["speed"][0][:, follower] for k, r in runs.items()}
    np.testing.assert_allclose(speed["replay"], logged_speed, atol=1e-6)
    assert runs["replay"].results[0].metrics["collided"] == 1.0
    assert np.max(logged_speed - speed["reactive"]) > 3.0
    assert runs["reactive"].results[0].metrics["collided"] == 0.0


def test_the_reactive_simulator_row_of_the_replay_gap():
    from emdp_drive.evaluation import Scenario
    from emdp_drive.evaluation.replay_gap import SIMULATORS, replay_gap

    assert "reactive" in SIMULATORS
    log = one_lane_log(steps=80)
    scenario = Scenario(name="lane", log=log, ego="lead", start=0.0, end=7.0)
    table = replay_gap(
        {"expert": "expert", "brake": full_brake},
        [scenario],
        simulators=("reactive",),
        gamma=0.9,
        terminate_on_collision=False,
    )
    # expert replay intrudes on no one: the reactive row is the eMDP's
    assert (
        table.row("reactive", "expert", "lane").metrics
        == table.row("emdp", "expert", "lane").metrics
    )
    # a braking ego is rear-ended in the replay, not with reactive replay
    assert table.row("emdp", "brake", "lane").metrics["collided"] == 1.0
    assert table.row("reactive", "brake", "lane").metrics["collided"] == 0.0
    assert (
        table.row("reactive", "brake", "lane").metrics["min_gap"]
        > table.row("emdp", "brake", "lane").metrics["min_gap"]
    )


def test_reactive_env_and_vector_envs_take_the_option():
    from emdp_drive.envs import EgoReplayEnv, make_vector_env

    env = EgoReplayEnv(one_lane_log(), ego="lead", reactive=ReactiveReplay(max_agents=2))
    env.reset(seed=0, options={"episode": 0, "start": 0})
    for _ in range(10):
        env.step(np.array([-1.0, 0.0], np.float32))
    assert env.task.reactive_state.column.shape == (1, 2)
    assert (env.task.reactive_state.column >= 0).any()
    vector = make_vector_env(3, one_lane_log(), ego="lead", reactive=ReactiveReplay())
    vector.reset(seed=0)
    assert vector.task.reactive_state.column.shape == (3, 8)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("max_agents", 0),
        ("max_agents", 2.5),
        ("min_gap", -1.0),
        ("time_headway", 0.0),
        ("comfort_decel", -2.0),
        ("max_decel", float("nan")),
        ("delta", "4"),
        ("catch_up_speed", 0.0),
        ("lookahead", float("inf")),
        ("intrusion", -0.5),
    ],
)
def test_bad_settings_are_named_by_field(field, value):
    with pytest.raises(ConfigError, match=f"ReactiveReplay: '{field}'"):
        ReactiveReplay(**{field: value})


def test_reactive_must_be_a_reactive_replay():
    with pytest.raises(ConfigError, match="'reactive' must be a ReactiveReplay"):
        DrivingTask(one_lane_log(), reactive={"max_agents": 4})  # type: ignore[arg-type]


def accelerating_pair_log(steps: int = 80) -> DrivingLog:
    """The logged ego (``lead``) speeds up from 10 m/s at 2 m/s^2 with its follower 10 m behind
    doing the same: an ego that holds 10 m/s is caught by the follower after about 2.3 s."""
    t = np.arange(steps)[:, None] * 0.1
    x = 10.0 * t + t**2 + np.array([0.0, 10.0])[None, :]
    speed = np.repeat(10.0 + 2.0 * t, 2, axis=1)
    zeros = np.zeros_like(x)
    return DrivingLog.create(
        x=x,
        y=zeros,
        heading=zeros,
        speed=speed,
        length=np.full(2, 4.5),
        width=np.full(2, 1.8),
        valid=np.ones(x.shape, bool),
        ids=["follower", "lead"],
        dt=0.1,
    )


def test_cli_eval_simulator_reactive_spares_a_slow_ego_its_rear_end_collision(tmp_path, capsys):
    import json
    import textwrap

    from emdp_drive.cli import main

    accelerating_pair_log().save(tmp_path / "pair.npz")
    suite = tmp_path / "suite.toml"
    suite.write_text(
        textwrap.dedent(
            """
            [suite]
            name = "pair"
            [[scenario]]
            name = "slow-ego"
            log = "pair.npz"
            ego = "lead"
            """
        )
    )
    common = ["--policy", "constant-velocity", "--suite", str(suite), "--no-progress", "--no-clips"]
    # pure replay: the logged follower drives into the ego that does not speed up (exit 1)
    assert main(["eval", *common, "--report", str(tmp_path / "pure")]) == 1
    pure = json.loads((tmp_path / "pure" / "report.json").read_text())["scenarios"][0]
    assert pure["metrics"]["collided"] == 1.0
    capsys.readouterr()
    # reactive replay: the follower brakes behind it, no collision, the scenario passes
    code = main(["eval", *common, "--simulator", "reactive", "--report", str(tmp_path / "re")])
    reactive = json.loads((tmp_path / "re" / "report.json").read_text())["scenarios"][0]
    assert reactive["metrics"]["collided"] == 0.0, capsys.readouterr().out
    assert code == 0


if __name__ == "__main__" and "--write-golden" in sys.argv:
    from emdp_drive._atomic import atomic_write_bytes

    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    numpy_run, numba_run = pure_rollout("numpy"), pure_rollout("numba")
    import io

    buffer = io.BytesIO()
    np.savez_compressed(
        buffer, **numpy_run, obs_numba=numba_run["obs"], reward_numba=numba_run["reward"]
    )
    atomic_write_bytes(GOLDEN, buffer.getvalue())
    print(f"wrote {GOLDEN}")
