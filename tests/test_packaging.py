"""Extras users expect: video (moviepy, for gymnasium's RecordVideo) and TensorBoard, pinned."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import gymnasium as gym

import emdp_drive.default_log

ROOT = Path(__file__).resolve().parents[1]


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~\[; ]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def test_video_and_tensorboard_are_extras_and_pinned():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = project["optional-dependencies"]
    assert "moviepy" in {_name(r) for r in extras["video"]}
    assert "tensorboard" in {_name(r) for r in extras["train"]}
    everything = extras["all"][0]
    assert "video" in everything and "train" in everything
    pins = {
        _name(line): line
        for line in (ROOT / "constraints.txt").read_text().splitlines()
        if line and not line.startswith("#")
    }
    for extra, requirements in extras.items():
        for requirement in requirements:
            name = _name(requirement)
            if name != "emdp-drive" and "python_version" not in requirement:
                assert name in pins, f"extra [{extra}]: {name} has no pin in constraints.txt"


def test_record_video_writes_an_mp4(tmp_path):
    """Before: RecordVideo raised DependencyNotInstalled (moviepy) with `pip install .[all]`."""
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(
        gym.make("emdp_drive/EgoReplay-v0", render_mode="rgb_array"),
        str(tmp_path / "videos"),
        episode_trigger=lambda episode: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    for _ in range(20):
        *_, terminated, truncated, _ = env.step(env.unwrapped.expert_action())
        if terminated or truncated:
            break
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_sb3_logs_to_tensorboard(tmp_path):
    from emdp_drive.baselines import training as tr

    venv = tr.driving_vec_env(emdp_drive.default_log.DEFAULT_LOG, 2)
    model = tr.make_ppo(venv, n_steps=16, batch_size=16)
    tr.configure_csv_logger(model, tmp_path)
    model.learn(32)
    assert list(tmp_path.glob("events.out.tfevents.*"))
