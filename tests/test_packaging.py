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


def _modules_after(statement: str) -> set[str]:
    """The emdp_drive / heavy modules a fresh interpreter holds after ``statement``."""
    import subprocess
    import sys

    code = (
        f"{statement}\nimport sys\n"
        "print(' '.join(m for m in sys.modules if m.startswith(('emdp_drive', 'stable_baselines3',"
        " 'numba', 'torch'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_import_loads_neither_the_driving_env_nor_sb3():
    loaded = _modules_after(
        "import emdp_drive, gymnasium; gymnasium.spec('emdp_drive/EgoReplay-v0')"
    )
    assert "emdp_drive.envs.task" not in loaded
    assert not {"stable_baselines3", "numba", "torch"} & loaded
    games = _modules_after("import emdp_drive.games; emdp_drive.games.make_game('pong')")
    assert not {"emdp_drive.envs.task", "emdp_drive.envs._fused", "emdp_drive.evaluation"} & games


def test_public_names_resolve_lazily():
    import emdp_drive
    import emdp_drive.envs
    import emdp_drive.evaluation

    for package in (emdp_drive, emdp_drive.envs, emdp_drive.evaluation):
        for name in package.__all__:
            assert getattr(package, name) is not None, (package.__name__, name)
    try:
        emdp_drive.evaluation.no_such_name  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:
        raise AssertionError("an unknown name must raise AttributeError")
