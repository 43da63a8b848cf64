"""PPO learns the eMDP within a small budget, and saved models reload with the same actions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.reference import ConstantVelocityPolicy, RandomPolicy
from emdp_drive.baselines.toy import kernel_log
from emdp_drive.errors import ConfigError

torch.set_num_threads(1)


def _returns(policies, env, pins, max_steps=None):
    return {
        name: ev.summarise(ev.run_episodes(p, env, pins, max_steps=max_steps))["return"]
        for name, p in policies.items()
    }


@pytest.mark.slow
def test_ppo_beats_references_on_driving():
    log, _ = kernel_log(num_vehicles=8, num_steps=80, seed=0)
    env = tr.driving_env(log, ego="all", seed=0)
    venv = tr.driving_vec_env(log, 4, seed=0, ego="all", window=20)
    model = tr.make_ppo(venv, seed=0, n_steps=128, batch_size=128)
    model.learn(16_000)
    pins = ev.evaluation_pins(env)
    returns = _returns(
        {"ppo": model, "constant": ConstantVelocityPolicy(env), "random": RandomPolicy(env, 0)},
        env,
        pins,
    )
    # returns are negative distances summed over 79 steps: ppo must be at least 2x closer
    assert returns["ppo"] > 0.5 * returns["constant"], returns
    assert returns["ppo"] > 0.2 * returns["random"], returns


@pytest.mark.slow
def test_ppo_beats_references_on_pong():
    from emdp_drive.games import record_demonstrations

    recording = record_demonstrations("pong", n=10, max_len=100, seed=0)
    env = tr.game_env("pong", recording, seed=0, obs="objects")
    venv = tr.game_vec_env("pong", recording, 4, seed=0, obs="objects")
    model = tr.make_ppo(venv, seed=0)
    # under the "held" termination penalty a missed ball costs the rest of the rally, so PPO
    # needs 32k steps here to clear idle by a margin (16k: 4 % better, 32k: 53 %)
    model.learn(32_000)
    pins = ev.evaluation_pins(env)
    returns = _returns(
        {"ppo": model, "idle": ConstantVelocityPolicy(env), "random": RandomPolicy(env, 0)},
        env,
        pins,
    )
    assert returns["ppo"] > 0.8 * returns["idle"], returns
    assert returns["ppo"] > 0.6 * returns["random"], returns


def test_make_ppo_learn_leaves_no_folders_in_the_temp_dir(tmp_path, monkeypatch, capsys):
    """SB3's default logger makes an empty ``SB3-<date>`` folder in the temp dir at every
    ``learn()``; the recipe's chunked training calls it dozens of times per run."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    log, _ = kernel_log(num_vehicles=3, num_steps=30, seed=1)
    venv = tr.driving_vec_env(log, 2, seed=0, ego="all")
    for verbose in (0, 1):
        model = tr.make_ppo(venv, seed=0, n_steps=32, batch_size=32, n_epochs=1, verbose=verbose)
        model.learn(64)
        model.learn(64, reset_num_timesteps=False)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith("SB3-")] == []
    assert "total_timesteps" in capsys.readouterr().out  # verbose=1 still prints its table


def test_ppo_save_load_same_actions(tmp_path):
    from stable_baselines3 import PPO

    log, _ = kernel_log(num_vehicles=3, num_steps=30, seed=1)
    venv = tr.driving_vec_env(log, 2, seed=0, ego="all")
    model = tr.make_ppo(venv, seed=0, n_steps=32, batch_size=32, n_epochs=1)
    model.learn(64)
    path = tr.save_model(model, tmp_path / "ppo")
    assert path.name == "ppo.zip" and sorted(p.name for p in tmp_path.iterdir()) == ["ppo.zip"]
    loaded = PPO.load(path, device="cpu")
    obs = (
        np.random.default_rng(0)
        .normal(size=(16, venv.observation_space.shape[0]))
        .astype(np.float32)
    )
    np.testing.assert_allclose(
        loaded.predict(obs, deterministic=True)[0],
        model.predict(obs, deterministic=True)[0],
        atol=1e-6,
    )


def test_learning_curve_and_termination_penalty():
    from emdp_drive.shaping import DivergenceTermination

    log, _ = kernel_log(num_vehicles=3, num_steps=40, seed=2)
    env = tr.driving_env(
        log, ego="all", seed=0, terminations=(DivergenceTermination(max_distance=0.5),)
    )
    pins = ev.evaluation_pins(env)
    results = ev.run_episodes(RandomPolicy(env, 0), env, pins)
    assert all(r.terminated for r in results)
    # the penalty charges the terminal distance for every step left: worse than the raw sum
    env.reset(options={"episode": 0, "start": 0})
    total, raw = 0.0, 0.0
    while True:
        _obs, reward, terminated, truncated, info = env.step(np.array([1.0, 1.0], np.float32))
        total += reward
        raw += info["reward_terms"]["log_distance"]
        if terminated or truncated:
            break
    assert terminated and info["reward_terms"]["termination_penalty"] < 0 and total < raw
    venv = tr.driving_vec_env(log, 2, seed=0, ego="all")
    model = tr.make_ppo(venv, seed=0, n_steps=32, batch_size=32, n_epochs=1)
    curve = tr.LearningCurveCallback(lambda m: float(m.num_timesteps), every=64)
    model.learn(192, callback=curve)
    steps = [s for s, _ in curve.curve]
    assert steps[0] == 0 and steps[-1] == model.num_timesteps and steps == sorted(steps)


@pytest.mark.slow
def test_driving_recipe_improves_on_idm_on_held_out_sumo_logs():
    """The learnability guard of the driving defaults (issue 13): PPO's updates must improve
    on its start. The recipe (a linear residual on IDM's acceleration, reading the ego's recent
    motion) picks a later checkpoint than step 0 on the validation log, and on a held-out log
    it has a lower ADE than IDM (its start), constant velocity and BC, and collides no more
    often than constant velocity."""
    from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs
    from emdp_drive.baselines.recipe import DrivingRecipe, ValidationScorer, train_driving_ppo
    from emdp_drive.baselines.reference import IDMPolicy

    train, source = tr.driving_logs("highway_calm", [100, 101], duration=30.0)
    assert source.startswith("SUMO"), source  # the eclipse-sumo wheel is a dependency
    validation, _ = tr.driving_logs("highway_calm", [300], duration=30.0)
    held, _ = tr.driving_logs("highway_calm", [200, 201], duration=30.0)
    task = {"kernel": tr.highway_kernel(train)}
    egos = sorted({e for log in train for e in tr.longest_present(log, 10**6, 40)})

    def everyone(logs):
        return sorted({e for log in logs for e in tr.longest_present(log, 10**6, 20)})

    recipe = DrivingRecipe(steps=STEPS, num_envs=32, checkpoints=2)
    trained = train_driving_ppo(
        train,
        ValidationScorer(validation, everyone(validation), task),
        ego=egos,
        task_kwargs=task,
        recipe=recipe,
    )
    assert trained.curve[0][0] == 0 and len(trained.curve) == 3
    assert trained.model.num_timesteps >= recipe.steps
    assert trained.selected_step > 0, trained.curve
    env = tr.driving_env(train, ego=egos, **task)
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=10, seed=0))
    bc.fit(*expert_pairs(env))
    score = ValidationScorer(held, everyone(held), task)
    cv = score(ConstantVelocityPolicy(env))
    idm = score(IDMPolicy(env))
    ppo = score(trained.policy)
    assert ppo["ade"] < idm["ade"], (ppo, idm, trained.curve)
    assert ppo["ade"] < cv["ade"] and ppo["ade"] < score(bc)["ade"]
    assert ppo["collision_rate"] <= cv["collision_rate"]


STEPS = 98_304


@pytest.mark.slow
def test_demo_writes_a_report_that_compares_ppo_with_bc_cv_and_idm(tmp_path):
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "examples" / "demo.py"
    spec = importlib.util.spec_from_file_location("emdp_demo", path)
    assert spec is not None and spec.loader is not None
    demo = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(demo)
    args = ["--ppo-steps", "4096", "--duration", "20", "--game-steps", "2048"]
    assert demo.main([*args, "--out", str(tmp_path)]) == 0
    report = (tmp_path / "report.md").read_text()
    assert "## Pong" in report and "BC on Pong" in report
    for name in ("PPO (eMDP, selected)", "PPO (eMDP, last)", "BC", "IDM", "constant velocity"):
        assert f"| {name} |" in report
    assert "checkpoint at step" in report and "constant velocity's" in report
    for name in ("curve.png", "ppo.gif", "ppo.zip", "bc.pt"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.slow
def test_ppo_updates_improve_on_a_start_that_leaves_something_to_learn():
    """The learning guard of the recipe's machinery (issue 13): as a residual on IDM with a
    constant +0.1 (0.3 m/s^2) acceleration bias, PPO with twin envs (common random numbers)
    must remove most of the bias within 24k steps: its validation ADE falls far below the
    start's, and the selected checkpoint is a later one than step 0. (On unbiased IDM no
    variant measured so far improves; see docs/training.md.)"""
    from emdp_drive.baselines.recipe import DrivingRecipe, ValidationScorer, train_driving_ppo
    from emdp_drive.baselines.reference import IDMPolicy

    class BiasedIDM(IDMPolicy):
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            action, _ = super().predict(observation)
            action = np.array(action, np.float32)
            action[..., 0] = np.clip(action[..., 0] + 0.1, -1.0, 1.0)
            return action, None

    train, source = tr.driving_logs("highway_calm", [100], duration=30.0)
    assert source.startswith("SUMO"), source
    validation, _ = tr.driving_logs("highway_calm", [300], duration=30.0)
    task = {"kernel": tr.highway_kernel(train)}
    recipe = DrivingRecipe(  # an MLP on the whole observation, with an output bias
        steps=24_576,
        num_envs=32,
        checkpoints=2,
        twins=True,
        log_std=(-2.5, -5.0),
        features=None,
        history=None,
        net_arch=(64, 64),
        action_bias=True,
        scale=1.0,
        learning_rate=1e-4,  # measured at this rate (the recipe's linear default is 3e-4)
    )
    trained = train_driving_ppo(
        train,
        ValidationScorer(validation, tr.longest_present(validation[0], 10**6, 20), task),
        ego=tr.longest_present(train[0], 10**6, 40),
        task_kwargs=task,
        recipe=recipe,
        reference=BiasedIDM,
    )
    start, best = trained.curve[0][1], min(ade for _, ade in trained.curve[1:])
    assert trained.selected_step > 0, trained.curve
    assert best < 0.6 * start, trained.curve


def test_a_checkpoint_must_beat_the_start_by_the_validation_noise():
    """``DrivingRecipe.selection_z``: a paired test of the checkpoint's per-episode ADE against
    the start's over the same validation episodes."""
    from emdp_drive.baselines.recipe import DrivingRecipe, ValidationScorer, _beats_start

    rng = np.random.default_rng(0)
    start = rng.uniform(2, 6, 40)
    noise = start + rng.normal(0, 1.0, 40)
    noise -= noise.mean() - start.mean() + 0.05  # 0.05 m better on average: within the noise
    clear = start - 0.5 + rng.normal(0, 0.2, 40)
    assert _beats_start(noise, start, 0.0) and _beats_start(clear, start, 2.0)
    assert not _beats_start(noise, start, 2.0)
    assert DrivingRecipe.real().selection_z == 2.0 and DrivingRecipe().selection_z == 0.0
    with pytest.raises(ConfigError, match="selection_z"):
        DrivingRecipe(selection_z=-1.0)
    log, _ = kernel_log(num_vehicles=3, num_steps=40, seed=2)
    scorer = ValidationScorer([log], "all", window=15)
    summary, shares = scorer.scored(ConstantVelocityPolicy(scorer.task))
    assert shares.shape == (len(scorer.pins),)
    assert shares.mean() == pytest.approx(summary["ade"]) and summary == scorer(
        ConstantVelocityPolicy(scorer.task)
    )
