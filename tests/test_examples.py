"""The examples run end to end with tiny budgets and their models load back."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
import torch

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
torch.set_num_threads(1)


def _load(name: str):
    sys.path.insert(0, str(EXAMPLES))
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up while the file executes
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_driving_examples(tmp_path):
    ppo_path = _load("train_ppo_driving").main(
        [
            "--total-steps",
            "512",
            "--duration",
            "12",
            "--out",
            str(tmp_path / "ppo"),
            "--no-progress",
            "--window",
            "10",
            "--no-lane-features",  # evaluate.py's default is on: the saved layout must win
            "--capture-video",
        ]
    )
    assert (tmp_path / "ppo" / "progress.csv").read_text().count("\n") >= 1
    assert (tmp_path / "ppo" / "episode.gif").stat().st_size > 0
    bc_path = _load("train_bc").main(
        ["--duration", "12", "--epochs", "2", "--out", str(tmp_path / "bc"), "--no-progress"]
    )
    losses = (tmp_path / "bc" / "losses.csv").read_text().splitlines()
    assert losses[0] == "epoch,loss" and len(losses) == 3
    rows = _load("evaluate").main(
        [
            "--log",
            str(tmp_path / "ppo" / "train_log.npz"),
            "--models",
            str(ppo_path),
            str(bc_path),
            "--window",
            "20",
            "--limit",
            "5",
        ]
    )
    assert {"model.zip", "bc.pt", "expert-replay"} <= set(rows)
    assert rows["expert-replay"]["return"] > rows["random"]["return"]


@pytest.mark.slow
def test_game_examples(tmp_path):
    from stable_baselines3 import PPO

    path = _load("train_ppo_game").main(
        [
            "--obs",
            "objects",
            "--num-demos",
            "2",
            "--max-len",
            "30",
            "--total-steps",
            "512",
            "--out",
            str(tmp_path / "game"),
            "--no-progress",
        ]
    )
    assert PPO.load(path, device="cpu").action_space.n == 5
    bc = _load("train_bc").main(
        [
            "--task",
            "pong",
            "--num-demos",
            "2",
            "--max-len",
            "30",
            "--epochs",
            "1",
            "--out",
            str(tmp_path / "bc"),
            "--no-progress",
        ]
    )
    assert bc.exists()


def test_evaluate_example_help_and_a_model_that_does_not_fit(tmp_path, capsys):
    """``--models a.zip b.pt`` is documented in ``--help``; a model without a saved layout whose
    input does not fit exits 2 with the reason, no traceback."""
    import subprocess

    from emdp_drive.envs import EgoReplayEnv
    from stable_baselines3 import PPO

    from emdp_drive.observation import ObservationConfig
    from emdp_drive.synthetic import lane_change_log

    with pytest.raises(SystemExit) as exit_info:
        _load("evaluate").main(["--help"])
    assert exit_info.value.code == 0
    assert "space- (or comma-) separated" in capsys.readouterr().out
    log = lane_change_log(seed=0, duration=6.0)
    log.save(tmp_path / "log.npz")
    env = EgoReplayEnv(log, observation=ObservationConfig(num_neighbors=2))
    PPO("MlpPolicy", env, n_steps=16, batch_size=16, device="cpu").save(tmp_path / "old.zip")
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "evaluate.py"), "--log", str(tmp_path / "log.npz")]
        + ["--models", str(tmp_path / "old.zip"), "--limit", "2"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2, done.stderr
    assert "reads observations of shape" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.slow
def test_driving_recipe_example(tmp_path):
    ade = _load("train_driving_recipe").main(
        ["--steps", "4096", "--num-envs", "16", "--checkpoints", "1", "--duration", "20"]
        + ["--out", str(tmp_path)]
    )
    assert set(ade) == {"ppo (selected)", "ppo (last)", "bc", "idm", "constant velocity"}
    assert all(0 < value < 50 for value in ade.values()), ade
    assert ade["ppo (selected)"] < ade["constant velocity"], ade  # it starts at IDM
    assert (tmp_path / "model.zip").stat().st_size > 0
    assert "| idm |" in (tmp_path / "heldout.md").read_text()


def test_every_run_gets_its_own_folder(tmp_path):
    run_folder = _load("_common").run_folder
    assert run_folder(tmp_path / "run") == tmp_path / "run"  # new
    (tmp_path / "run").mkdir()
    assert run_folder(tmp_path / "run") == tmp_path / "run"  # empty: used as it is
    (tmp_path / "run" / "model.zip").write_bytes(b"x")
    assert run_folder(tmp_path / "run") == tmp_path / "run-2"
    (tmp_path / "run-2").mkdir()
    (tmp_path / "run-2" / "model.zip").write_bytes(b"x")
    assert run_folder(tmp_path / "run") == tmp_path / "run-3"
