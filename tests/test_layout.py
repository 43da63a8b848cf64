"""The task layout saved with every model and read back to evaluate it in its own task."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from emdp_drive.baselines import training as tr
from emdp_drive.baselines.bc import BCConfig, BehaviourCloning
from emdp_drive.cli import main
from emdp_drive.ego_kernel import BicycleParams
from emdp_drive.envs import EgoReplayEnv
from emdp_drive.errors import ConfigError
from emdp_drive.evaluation import evaluate, load_suite
from emdp_drive.layout import LAYOUT_MEMBER, SavedPolicy, TaskLayout, load_policy, read_layout
from emdp_drive.observation import ObservationConfig

pytest_plugins = ["pytester"]
torch.set_num_threads(1)

SUITE = Path(__file__).resolve().parents[1] / "emdp_drive" / "suites" / "basic" / "suite.toml"
LOG = SUITE.parent / "cut_in.npz"
NO_LANES = ObservationConfig(lane_features=False, num_neighbors=4)


@pytest.fixture(scope="module")
def saved_ppo(tmp_path_factory):
    """An (untrained) PPO on a narrow-steering, lane-less, 2-steps-per-action task."""
    folder = tmp_path_factory.mktemp("ppo")
    venv = tr.driving_vec_env(
        LOG,
        2,
        kernel=tr.highway_kernel(LOG, max_steer=0.1),
        observation=NO_LANES,
        steps_per_action=2,
    )
    model = tr.make_ppo(venv, n_steps=16, batch_size=16)
    return tr.save_model(model, folder / "ppo.zip")


def test_save_model_stores_the_layout_in_the_zip(saved_ppo):
    with zipfile.ZipFile(saved_ppo) as archive:
        data = json.loads(archive.read(LAYOUT_MEMBER))
    assert data["format"] == "emdp_drive.TaskLayout/2"
    assert data["kernel"]["name"] == "KinematicBicycle"
    assert data["kernel"]["params"]["max_steer"] == 0.1
    assert data["observation"]["lane_features"] is False
    assert data["steps_per_action"] == 2
    assert data["reward_terms"][0]["name"] == "log_distance"
    assert data["reward_terms"][0]["kind"] == "LogDistance"  # registered: rebuilt by name
    layout = read_layout(saved_ppo)
    assert layout.observation == NO_LANES and layout.kernel.max_steer == 0.1
    assert TaskLayout.from_dict(layout.to_dict()) == layout
    policy = load_policy(saved_ppo)
    assert policy.task_layout == layout
    assert policy.observation_space.shape == (layout.observation_size,)


def test_bc_save_stores_the_layout(tmp_path):
    env = EgoReplayEnv(LOG, observation=NO_LANES, kernel=tr.highway_kernel(LOG, 0.1))
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=1))
    path = bc.save(tmp_path / "bc.pt", layout=env)
    layout = read_layout(path)
    assert layout == TaskLayout.from_env(env)
    assert load_policy(path).task_layout == layout
    assert read_layout(bc.save(tmp_path / "old.pt")) is None  # no layout given
    assert BehaviourCloning.load(path).observation_shape == (layout.observation_size,)


def test_a_model_without_a_layout_loads_with_a_warning(tmp_path):
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", EgoReplayEnv(LOG), n_steps=16, batch_size=16, device="cpu")
    model.save(tmp_path / "plain.zip")  # SB3's own save: no layout member
    with pytest.warns(UserWarning, match="no task layout saved with this model"):
        assert load_policy(tmp_path / "plain.zip").task_layout is None


def test_an_algo_given_for_a_bc_policy_is_warned_about(tmp_path, recwarn):
    env = EgoReplayEnv(LOG, observation=NO_LANES)
    path = BehaviourCloning.for_env(env, BCConfig(epochs=1)).save(tmp_path / "bc.pt", layout=env)
    load_policy(path)  # no algo given: nothing to say
    assert not [w for w in recwarn if issubclass(w.category, UserWarning)]
    with pytest.warns(UserWarning, match="algo 'ppo' ignored: a .pt is a BC policy"):
        load_policy(path, "ppo")


class _SteerLeft:
    """A model that always steers fully left (a stand-in for a trained one)."""

    def __init__(self, size: int):
        self.observation_shape = (size,)

    def predict(self, observation, deterministic=True):
        action = np.zeros((len(observation), 2), np.float32)
        action[:, 1] = 1.0
        return action, None


def test_evaluate_builds_the_saved_task(monkeypatch):
    """The layout's ±0.1 rad steering is what the model's +1 means, not the default ±45°."""
    import emdp_drive.evaluation.runner as evaluation

    layout = TaskLayout(
        observation=NO_LANES,
        observation_size=NO_LANES.resolved(False).size,
        kernel=BicycleParams(max_steer=0.1),
        steps_per_action=2,
    )
    built = []

    class Spy(evaluation.DrivingTask):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            built.append(self)

    monkeypatch.setattr(evaluation, "DrivingTask", Spy)
    scenario = load_suite(SUITE)["cut_in"]
    model = _SteerLeft(layout.observation_size)
    saved = SavedPolicy(model, layout, Path("left.zip"))
    narrow = evaluate(saved, [scenario], terminate_on_collision=False).results[0]
    assert built[-1].kernel.params.max_steer == 0.1
    assert built[-1].observation_config == NO_LANES
    explicit = evaluate(
        model, [scenario], terminate_on_collision=False, **layout.evaluate_kwargs()
    ).results[0]
    assert narrow.metrics == explicit.metrics
    wide = evaluate(model, [scenario], observation=NO_LANES, terminate_on_collision=False).results[
        0
    ]
    assert built[-1].kernel.params.max_steer == pytest.approx(np.pi / 4)
    assert wide.metrics != narrow.metrics
    with pytest.raises(ConfigError, match="contradicts the policy's saved task layout"):
        evaluate(saved, [scenario], action="discrete")
    with pytest.raises(ConfigError, match=r"shape \(\d+,\)"):
        evaluate(_SteerLeft(7), [scenario])  # no layout, wrong size: a clear error


def test_cli_eval_uses_the_saved_layout(saved_ppo, tmp_path):
    code = main(
        ["eval", "--policy", str(saved_ppo), "--suite", "basic", "--report", str(tmp_path)]
        + ["--no-progress", "--no-clips"]
    )
    assert code in (0, 1)
    assert json.loads((tmp_path / "report.json").read_text())["policy"] == "ppo.zip"


def test_cli_eval_mismatches_exit_2_without_a_traceback(saved_ppo, tmp_path, capsys):
    """Before: a model trained with lane features crashed in SB3 (ValueError, exit 1)."""
    from stable_baselines3 import PPO

    other = EgoReplayEnv(LOG, observation=ObservationConfig(num_neighbors=2))
    model = PPO("MlpPolicy", other, n_steps=16, batch_size=16, device="cpu")
    model.save(tmp_path / "old.zip")  # plain SB3 save: no layout, a size the suite does not give
    for argv, message in (
        (["--policy", str(tmp_path / "old.zip")], "reads observations of shape"),
        (["--policy", str(saved_ppo), "--action", "discrete"], "contradicts"),
    ):
        code = main(["eval", *argv, "--suite", str(SUITE), "--report", str(tmp_path / "r")])
        err = capsys.readouterr().err
        assert code == 2, err
        assert message in err and "Traceback" not in err


def test_pytest_plugin_fixture_reads_the_layout(saved_ppo, pytester):
    pytester.makepyfile(
        test_model=(
            "def test_model(scenario, emdp_policy):\n"
            "    assert emdp_policy.task_layout.kernel.max_steer == 0.1\n"
            "    result = scenario.run(emdp_policy)\n"
            "    assert result.steps > 0\n"
        )
    )
    result = pytester.runpytest("--emdp-suite", "basic", "--emdp-policy", str(saved_ppo))
    result.assert_outcomes(passed=4)
    result = pytester.runpytest("--emdp-suite", "basic", "--emdp-policy", "missing.zip")
    assert result.ret != 0
    assert "no such model file" in result.stdout.str() + result.stderr.str()
