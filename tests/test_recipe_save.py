"""The ego history as an observation feature, and a saved recipe model evaluated again from
its file: by ``run_episodes_batched``, ``evaluate`` and ``emdp-drive eval`` (issue 13)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.decisions import DecisionPolicy
from emdp_drive.baselines.history import HistoryTracker
from emdp_drive.baselines.recipe import (
    DrivingRecipe,
    SavedRecipePolicy,
    ValidationScorer,
    train_driving_ppo,
)
from emdp_drive.baselines.reference import IDMPolicy
from emdp_drive.cli import main
from emdp_drive.envs.task import DrivingTask
from emdp_drive.errors import ConfigError
from emdp_drive.evaluation import evaluate
from emdp_drive.features import (
    EgoHistory,
    FeatureInputs,
    Follower,
    feature_from_spec,
    feature_spec,
)
from emdp_drive.layout import TaskLayout, load_policy
from emdp_drive.synthetic import lane_change_log

torch.set_num_threads(1)

TRAIN = lane_change_log(seed=0, duration=20.0)
VALIDATION = lane_change_log(seed=1, duration=20.0)
HELD = lane_change_log(seed=2, duration=20.0)
TASK = {"kernel": tr.highway_kernel([TRAIN])}


def _pins(logs, window=50):
    probe = DrivingTask(logs, ego="all", num_slots=1, terminations=(), **TASK)
    return [(e, s) for e, n in enumerate(probe.demos.lengths) for s in range(0, int(n) - 1, window)]


def test_ego_history_feature_equals_the_recipe_tracker():
    """The feature columns are the tracker's features (the logged past at a reset, then the
    simulated ego's), on a rollout that leaves the expert."""
    pins = _pins([HELD])
    task = DrivingTask([HELD], ego="all", num_slots=len(pins), terminations=(), **TASK)
    featured = DrivingTask(
        [HELD], ego="all", num_slots=len(pins), terminations=(), features=(EgoHistory(),), **TASK
    )
    tracker = HistoryTracker(task, (0.5, 1.0, 2.0))
    episode = np.array([p[0] for p in pins])
    start = np.array([p[1] for p in pins])
    for t in (task, featured):
        t.reset(None, episode=episode, start=start)
    rng = np.random.default_rng(0)
    moved = 0.0
    for _ in range(30):
        tracker.update()
        expected = tracker.features()
        got = featured.observe()[:, -6:]
        np.testing.assert_array_equal(got, expected)
        np.testing.assert_array_equal(featured.observe()[:, :-6], task.observe())
        moved = max(moved, float(np.abs(got[:, 0]).max()))
        action = rng.uniform(-0.5, 0.5, (len(pins), 2)).astype(np.float32)
        action[:, 1] = 0.0
        active = task.sim.step_index < task.demos.lengths[task.sim.episode] - 1
        for t in (task, featured):
            t.step(t.physical_action(action), active=active)
    assert moved > 0.05  # the features did change along the way


def test_ego_history_binds_per_task_and_refuses_unbound_use():
    shared = EgoHistory((0.5, 2.0))
    a = DrivingTask([HELD], ego="all", num_slots=2, features=(shared,), **TASK)
    b = DrivingTask([HELD], ego="all", num_slots=3, features=(shared,), **TASK)
    assert a.features[0] is not shared and b.features[0] is not a.features[0]
    assert a.observation_size == a.observation_config.size + 4
    a.reset(None), b.reset(None)
    assert a.observe().shape == (2, a.observation_size) and b.observe().shape[0] == 3
    with pytest.raises(ConfigError, match="not bound"):
        shared(None)  # type: ignore[arg-type]
    for bad in ((), (0.0,), (-1.0,), "1", (True,)):
        with pytest.raises(ConfigError, match="lags"):
            EgoHistory(bad)  # type: ignore[arg-type]


def test_feature_specs_round_trip_and_name_user_features():
    for feature in (EgoHistory((0.3, 1.0)), Follower(max_range=60.0, lane_width=3.5)):
        again = feature_from_spec(json.loads(json.dumps(feature_spec(feature))))
        assert type(again) is type(feature) and repr(again) == repr(feature)

    class Mine:
        name, size = "mine", 1

        def __call__(self, inputs):
            return np.zeros(len(inputs.ego))

    with pytest.raises(ConfigError, match=r"'mine'.*not built in.*features="):
        feature_from_spec(feature_spec(Mine()), "m.zip")
    with pytest.raises(ConfigError, match="m.zip: malformed Follower"):
        feature_from_spec({"kind": "Follower", "name": "follower", "size": 3, "x": 1}, "m.zip")


def test_follower_finds_the_nearest_vehicle_behind_in_the_ego_lane():
    # ego at the origin heading +x at 20 m/s; others: behind in lane (gap 10 m), farther
    # behind in lane, behind in the next lane, ahead in lane
    ego = np.array([[0.0, 0.0, 0.0, 20.0], [0.0, 0.0, np.pi / 2, 10.0]])
    x = np.array([[-14.8, -40.0, -5.0, 20.0], [0.0, 0.0, 0.0, 0.0]])
    y = np.array([[0.3, 0.0, 3.5, 0.0], [-30.0, 0.0, 0.0, 0.0]])
    others = {
        "x": x,
        "y": y,
        "heading": np.zeros((2, 4)),
        "speed": np.array([[25.0, 30.0, 40.0, 10.0], [12.0, 0.0, 0.0, 0.0]]),
        "length": np.full((2, 4), 4.8),
        "width": np.full((2, 4), 1.8),
        "valid": np.array([[True, True, True, True], [True, False, False, False]]),
    }
    inputs = FeatureInputs(
        ego, np.full(2, 4.8), np.full(2, 1.8), np.zeros(2, np.int64), np.zeros(2, np.int64),
        np.zeros(2), lambda: others,
    )  # fmt: skip
    out = Follower()(inputs)
    np.testing.assert_allclose(out[0], [10.0 / 50.0, 5.0 / 30.0, 1.0], atol=1e-9)
    # slot 1 heads +y; its only vehicle is 30 m behind, heading +x: no speed along the ego's
    np.testing.assert_allclose(out[1], [(30.0 - 4.8) / 50.0, -10.0 / 30.0, 1.0], atol=1e-9)
    others["valid"][:] = False
    np.testing.assert_array_equal(Follower()(inputs), [[2.0, 0.0, 0.0], [2.0, 0.0, 0.0]])


def _bc():
    from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs

    env = tr.driving_env([TRAIN], ego="all", **TASK)
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=3, seed=0))
    bc.fit(*expert_pairs(env))
    return bc


@pytest.fixture(scope="module", params=["idm", "bc"])
def trained(request):
    recipe = DrivingRecipe(steps=2048, num_envs=16, checkpoints=1, eval_window=50)
    bc = _bc() if request.param == "bc" else None
    out = train_driving_ppo(
        [TRAIN],
        ValidationScorer([VALIDATION], "all", TASK, 50),
        ego="all",
        task_kwargs=TASK,
        recipe=recipe,
        reference=None if bc is None else (lambda task: bc),
    )
    with torch.no_grad():  # a residual large enough to move every rollout
        out.model.policy.action_net.weight.copy_(torch.tensor([[0.4, -0.3, 0.2, 0, 0, 0]] * 2))
    return out


def test_a_saved_recipe_model_acts_as_the_trained_policy(trained, tmp_path):
    path = trained.save(tmp_path / "recipe.zip")
    saved = load_policy(path)
    layout = saved.task_layout
    assert isinstance(saved.model, SavedRecipePolicy)
    assert [f["name"] for f in layout.features] == ["ego_history"]
    on = layout.policy["reference"]
    assert {k: v for k, v in layout.policy.items() if not k.startswith("reference")} == {
        "kind": "residual",
        "scale": [1.0, 0.0],
        "inputs": ["ego_history"],
    }
    from emdp_drive.baselines.bc import BehaviourCloning

    assert on == ("bc" if isinstance(trained.reference, BehaviourCloning) else "idm")
    assert TaskLayout.from_dict(layout.to_dict()) == layout
    pins = _pins([HELD])

    def run(policy, features=()):
        task = DrivingTask(
            [HELD], ego="all", num_slots=len(pins), terminations=(), features=features, **TASK
        )
        return ev.summarise(ev.run_episodes_batched(policy, task, pins, max_steps=50))

    in_process = run(trained.policy)
    assert run(saved, layout.build_features()) == in_process
    start = trained.reference if on == "bc" else IDMPolicy(DrivingTask([HELD], ego="all", **TASK))
    assert in_process != run(start)  # the residual acts

    # evaluate() from the file and in process, and emdp-drive eval: the same rollouts
    log_path = HELD.save(tmp_path / "held.npz")
    from_file = evaluate(saved, [log_path], keep_rollouts=False)
    here = evaluate(
        trained.policy, [log_path], keep_rollouts=False, kernel_params=TASK["kernel"].params
    )
    assert [r.metrics for r in from_file.results] == [r.metrics for r in here.results]
    code = main(
        ["eval", "--policy", str(path), "--suite", str(log_path), "--report", str(tmp_path / "r")]
        + ["--no-progress", "--no-clips"]
    )
    assert code in (0, 1)
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    ade = [s["metrics"]["ade"] for s in report["scenarios"]]
    assert ade == pytest.approx([r.metrics["ade"] for r in here.results], rel=1e-12)


def test_recipes_without_a_saved_form_say_so(trained, tmp_path):
    from dataclasses import replace

    from emdp_drive.baselines.recipe import recipe_layout

    task = DrivingTask([TRAIN], ego="all", **TASK)
    layout, problem = recipe_layout(task, replace(DrivingRecipe(), repeat=2), False)
    assert layout is None and "repeat > 1" in problem
    with pytest.raises(ConfigError, match="TrainedDriving.save: .*repeat > 1"):
        replace(trained, layout=None, layout_problem=problem).save(tmp_path / "x.zip")
    plain, _ = recipe_layout(task, DrivingRecipe(residual=False, features=("speed",)), False)
    assert plain.policy == {"kind": "plain", "inputs": ["speed", "ego_history"]}
    bad = replace(plain, policy={"kind": "residual", "reference": "mine", "inputs": []})
    with pytest.raises(ConfigError, match="x.zip: field 'policy.reference'"):
        SavedRecipePolicy(trained.model, bad, where="x.zip")
    with pytest.raises(ConfigError, match="policy.inputs' names 'nope'"):
        replace(plain, policy={"kind": "plain", "inputs": ["nope"]}).columns(["nope"])


def test_decision_policy_reads_task_features_by_name():
    task = DrivingTask([HELD], ego="all", num_slots=2, features=(Follower(),), **TASK)
    policy = DecisionPolicy(None, features=("speed", "follower"), task=task)
    base = task.observation_config.size
    assert policy.columns.tolist() == [0, base, base + 1, base + 2]
    with pytest.raises(ConfigError, match="task features"):
        DecisionPolicy(None, features=("nope",), task=task)


def test_an_idm_variant_reference_is_rebuilt_from_the_saved_layout(tmp_path):
    from emdp_drive.baselines.recipe import DrivingRecipe, IDMReference, recipe_layout
    from emdp_drive.baselines.reference import IDMPolicy
    from emdp_drive.envs.task import DrivingTask
    from emdp_drive.layout import TaskLayout
    from emdp_drive.synthetic import lane_change_log

    task = DrivingTask(lane_change_log(seed=0, duration=8.0), ego="all")
    layout, problem = recipe_layout(task, DrivingRecipe(), False, IDMReference("leader")(task))
    assert problem == ""
    assert layout.policy["reference_options"] == {"desired_speed": "leader"}
    again = TaskLayout.from_dict(layout.to_dict())
    assert again.policy["reference_options"] == {"desired_speed": "leader"}
    _, default_problem = recipe_layout(task, DrivingRecipe(), False, IDMPolicy(task))
    assert default_problem == ""
