"""Training glue for Stable-Baselines3: env factories, PPO defaults, callbacks, atomic saves.

This is the edge of the library (DESIGN.md: training code is at the edge). It builds the
driving and game eMDPs as SB3 vector envs, PPO models with the defaults the examples and
benchmarks share, a tqdm progress bar that needs no ``rich``, a learning-curve callback (eMDP
return against processed frames, the paper's Fig. 2), and an atomic ``model.save``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from .._atomic import atomic_write
from ..driving_log import DrivingLog
from ..envs.gym_env import EgoReplayEnv
from ..errors import ConfigError
from ..layout import TaskLayout, add_layout_to_zip
from ..sources.detect import as_log

__all__ = [
    "LearningCurveCallback",
    "ProgressBar",
    "configure_csv_logger",
    "driving_env",
    "driving_logs",
    "driving_vec_env",
    "game_env",
    "game_vec_env",
    "highway_kernel",
    "init_actor_from_bc",
    "longest_present",
    "make_ppo",
    "save_model",
    "steps_trained",
    "zero_action_mean",
]


# -- data ------------------------------------------------------------------------------------------


def driving_logs(
    scenario: str, seeds: Sequence[int], duration: float = 60.0, warmup: float = 10.0
) -> tuple[list[DrivingLog], str]:
    """One log per seed: SUMO's ``scenario`` when :mod:`emdp_drive.sources.sumo` and a SUMO
    binary are available, else :func:`~emdp_drive.synthetic.lane_change_log`.

    The first ``warmup`` seconds (traffic still entering) are cut. Returns the logs and a line
    that says which source was used.
    """
    try:
        from ..sources.sumo import find_sumo_binary, record_sumo

        find_sumo_binary()
    except (ImportError, ConfigError) as exc:
        from ..synthetic import lane_change_log

        logs = [lane_change_log(seed=int(s), duration=duration) for s in seeds]
        return logs, f"synthetic lane_change_log (SUMO not available: {exc})"
    logs = []
    for seed in seeds:
        log = record_sumo(scenario, duration=duration + warmup, seed=int(seed))
        start = round(warmup / log.dt)
        logs.append(log.slice_steps(start, log.num_steps))
    return logs, f"SUMO scenario {scenario!r} (seeds {list(seeds)}, first {warmup:g} s cut)"


def highway_kernel(logs: Any, max_steer: float = 0.1) -> Any:
    """The default bicycle (lf = lr = half the median vehicle length, the logs' dt) with the
    steering range narrowed to ``max_steer`` [rad].

    At highway speed the default ±45° makes the policy's normalised steering absurdly sensitive:
    an output of 0.01 (π/4 · 0.01 rad) turns a 25 m/s car by ~0.04 rad/s, metres of drift in
    seconds, so PPO's first policies all drive off. ±0.1 rad covers lane changes and the
    curves of the shipped scenarios (the eMDP's action space need not be the expert's).
    """
    from ..ego_kernel import BicycleParams, KinematicBicycle
    from ..envs.task import _as_logs

    items = _as_logs(logs)
    lengths = np.concatenate([log.length[log.valid] for log in items])
    half = float(np.median(lengths)) / 2 if lengths.size else 2.5
    return KinematicBicycle(
        BicycleParams(lf=half, lr=half, dt=items[0].dt, max_steer=float(max_steer))
    )


def longest_present(
    log: DrivingLog | str | os.PathLike[str], count: int, min_steps: int = 20
) -> list[str]:
    """Ids of the ``count`` vehicles with the most valid steps (at least ``min_steps``), ties by
    column: the demonstrations of a log (a :class:`DrivingLog` or a path
    :func:`~emdp_drive.sources.detect.load_log` reads)."""
    log = as_log(log)
    steps = log.valid.sum(axis=0)
    order = sorted(range(log.num_vehicles), key=lambda c: (-int(steps[c]), c))
    chosen = [str(log.ids[c]) for c in order if steps[c] >= min_steps][: int(count)]
    if not chosen:
        raise ConfigError(f"longest_present: no vehicle has {min_steps} valid steps in the log")
    return chosen


# -- envs ------------------------------------------------------------------------------------------


def driving_env(logs: Any, *, seed: int = 0, **task_kwargs: Any) -> gym.Env:
    """An :class:`EgoReplayEnv` for training.

    Defaults differ from the env's in one place: ``terminations=()``, so episodes run to the
    log's end and evaluation counts collisions and divergence as metrics (pass
    ``terminations=`` to change it; terminated episodes are charged for the skipped steps).
    """
    task_kwargs.setdefault("terminations", ())
    return EgoReplayEnv(logs, seed=seed, **task_kwargs)


def _normalised(venv: Any, normalize_reward: bool, gamma: float) -> Any:
    if not normalize_reward:
        return venv
    from stable_baselines3.common.vec_env import VecNormalize

    # rewards only: the policy sees raw observations, so a saved model needs no statistics
    return VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=gamma)


def driving_vec_env(
    logs: Any,
    num_envs: int,
    *,
    seed: int = 0,
    normalize_reward: bool = True,
    gamma: float = 0.95,
    residual_on: Any = None,
    **task_kwargs: Any,
) -> Any:
    """``num_envs`` driving eMDPs as one SB3 VecEnv (with episode statistics).

    ``normalize_reward`` wraps it in ``VecNormalize(norm_obs=False)``: distances of hundreds
    of metres summed over long episodes make value targets PPO fits poorly; scaled rewards
    learn several times faster (``gamma`` is its return estimate's discount; γ-annealing
    updates it). Episode statistics stay in metres.

    ``residual_on``: a callable ``venv -> reference policy`` (e.g. ``IDMPolicy``); the agent
    then acts as a residual on that reference (:class:`~emdp_drive.baselines.residual.
    ResidualVecEnv`); evaluate the result with ``ResidualPolicy(model, reference)``.

    All envs step in one batched call of :class:`emdp_drive.envs.sb3.EgoReplayVecEnv`.
    """
    from stable_baselines3.common.vec_env import VecMonitor

    from ..envs.sb3 import EgoReplayVecEnv

    task_kwargs.setdefault("terminations", ())
    venv: Any = EgoReplayVecEnv(logs, int(num_envs), seed=seed, **task_kwargs)
    if residual_on is not None:
        from .residual import ResidualVecEnv

        venv = ResidualVecEnv(venv, residual_on(venv))
    return _normalised(VecMonitor(venv), normalize_reward, gamma)


def game_env(
    game: str, recording: Any = None, *, seed: int = 0, obs: str = "objects", **kwargs: Any
) -> gym.Env:
    """A :class:`~emdp_drive.games.env.GameEnv` (object observations by default)."""
    from ..games.env import GameEnv

    return GameEnv(game, recording, seed=seed, obs=obs, **kwargs)


def game_vec_env(
    game: str,
    recording: Any,
    num_envs: int,
    *,
    seed: int = 0,
    obs: str = "objects",
    normalize_reward: bool = True,
    gamma: float = 0.95,
    **kwargs: Any,
) -> Any:
    """``num_envs`` game eMDPs on the same demonstrations, stepped in one batched call of
    :class:`~emdp_drive.games.vec_env.GameVecEnv`; ``normalize_reward`` as in
    :func:`driving_vec_env`."""
    from stable_baselines3.common.vec_env import VecMonitor

    from ..games.vec_env import GameVecEnv

    venv = GameVecEnv(game, int(num_envs), recording, seed=seed, obs=obs, **kwargs)
    return _normalised(VecMonitor(venv), normalize_reward, gamma)


# -- models ----------------------------------------------------------------------------------------


def make_ppo(
    env: Any,
    *,
    seed: int = 0,
    frames: bool = False,
    torch_threads: int | None = 1,
    **overrides: Any,
) -> Any:
    """PPO with this project's defaults.

    Vector observations: an MLP (64, 64) and, for continuous actions, an initial action
    standard deviation of e^-1 ≈ 0.37 in the normalised [-1, 1] space (the default 1 saturates
    steering and makes early rollouts useless). Frames: ``CnnPolicy`` with the paper's
    :class:`~emdp_drive.games.cnn.PaperCNN` trunk (App. L). ``overrides`` go to ``PPO(...)``;
    ``policy_kwargs`` entries are merged; ``policy=`` replaces ``MlpPolicy`` (e.g. with
    :class:`~emdp_drive.baselines.decisions.AntitheticPolicy`).

    Speed: the defaults are the settings under which PPO is fast here: CPU, ``n_steps=256``
    per env and ``batch_size=256`` (few, large minibatches: SB3's own 2,048 and 64 make 4x
    more gradient steps per sample) and ``torch_threads=1``, which calls
    ``torch.set_num_threads(1)`` for the whole process (None leaves torch alone). The networks
    are small, so torch's threads only contend with the env and other jobs for the cores: on a
    shared 2-core machine one PPO update on 2,048 samples took 25 s with 2 torch threads
    (issue 30). README's PPO figure used ``n_steps=128``, ``batch_size=256``, ``n_epochs=4``
    and one thread (``benchmarks/bench_ppo.py``); the ``n_epochs=10`` here does 2.5x its
    gradient work per sample, for learning rather than speed.
    """
    from stable_baselines3 import PPO

    if torch_threads is not None:
        import torch

        torch.set_num_threads(int(torch_threads))

    policy_kwargs: dict[str, Any] = {}
    if frames:
        from ..games.cnn import PaperCNN

        policy = "CnnPolicy"
        policy_kwargs.update(
            features_extractor_class=PaperCNN, features_extractor_kwargs={"features_dim": 512}
        )
    else:
        policy = overrides.pop("policy", "MlpPolicy")
        policy_kwargs["net_arch"] = {"pi": [64, 64], "vf": [64, 64]}
        if isinstance(env.action_space, gym.spaces.Box):
            policy_kwargs["log_std_init"] = -1.0
    policy_kwargs.update(overrides.pop("policy_kwargs", {}))
    settings: dict[str, Any] = {
        "n_steps": 256,
        "batch_size": 256,
        "n_epochs": 10,
        "learning_rate": 3e-4,
        "gamma": 0.95,
        "gae_lambda": 0.95,
        "ent_coef": 0.0,
        "device": "cpu",
        "verbose": 0,
    }
    settings.update(overrides)
    model = PPO(policy, env, seed=seed, policy_kwargs=policy_kwargs, **settings)
    if settings.get("tensorboard_log") is None:
        # SB3's own logger for this case makes an empty temp-dir folder (SB3-<date>) at every
        # learn(); one made here writes where it is asked (stdout when verbose) and nowhere else
        from stable_baselines3.common.logger import HumanOutputFormat, Logger

        outputs = [HumanOutputFormat(sys.stdout)] if settings["verbose"] else []
        model.set_logger(Logger(folder=None, output_formats=outputs))
    return model


def zero_action_mean(model: Any) -> None:
    """Zero the weights and bias of a PPO actor's output layer, so its mean action is 0 for
    every observation: on driving, 0 is constant velocity (no acceleration, straight wheels).

    PPO then starts *at* the simulation-free baseline and every update has to pay for itself
    in the eMDP's return; as a residual on top of a reference policy (CV here) it needs no
    other change to SB3. The hidden layers keep their random weights, so gradients flow."""
    import torch

    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.zero_()


def init_actor_from_bc(model: Any, bc: Any) -> None:
    """Copy a :class:`~emdp_drive.baselines.bc.BehaviourCloning` MLP into a PPO actor of the
    same shape (``net_arch["pi"] == bc.config.hidden``, tanh activations): PPO's mean action
    starts at BC's pre-tanh output (equal to BC's action where |action| << 1). The value
    network is left as it is."""
    import torch

    bc_layers = [m for m in bc.network if isinstance(m, torch.nn.Linear)]
    ppo_layers = [
        m for m in model.policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)
    ]
    ppo_layers.append(model.policy.action_net)
    shapes = [tuple(m.weight.shape) for m in bc_layers]
    if shapes != [tuple(m.weight.shape) for m in ppo_layers]:
        raise ConfigError(
            f"init_actor_from_bc: BC layers {shapes} differ from PPO's actor "
            f"{[tuple(m.weight.shape) for m in ppo_layers]}; build PPO with "
            "policy_kwargs={'net_arch': {'pi': list(bc.config.hidden), ...}}"
        )
    with torch.no_grad():
        for source, target in zip(bc_layers, ppo_layers, strict=True):
            target.weight.copy_(source.weight)
            target.bias.copy_(source.bias)


def save_model(model: Any, path: str | os.PathLike[str], *, layout: Any = None) -> Path:
    """``model.save`` to ``path`` (``.zip``) atomically: a temp file in the same folder, then a
    rename, so a crash never leaves a half-written model.

    The task layout (:class:`~emdp_drive.layout.TaskLayout`: observation config, kernel
    parameters, action mode, steps per action, reward terms) goes into the zip as the member
    ``emdp_drive_layout.json``; ``emdp-drive eval`` and :func:`~emdp_drive.layout.load_policy`
    read it back. ``layout`` defaults to that of the driving task under ``model.get_env()``
    (an env may be passed instead of a layout); a game model is saved without one.
    """
    path = Path(path)
    if path.suffix != ".zip":
        path = path.with_suffix(path.suffix + ".zip") if path.suffix else path.with_suffix(".zip")
    if layout is None:
        layout = TaskLayout.from_env(model.get_env())
    elif not isinstance(layout, TaskLayout):
        layout = TaskLayout.from_env(layout)

    def write(tmp: Path) -> None:
        model.save(str(tmp))
        if layout is not None:
            add_layout_to_zip(tmp, layout)

    return atomic_write(path, write, suffix=".tmp.zip")


def configure_csv_logger(model: Any, folder: str | os.PathLike[str], stdout: bool = False) -> None:
    """Log to ``folder/progress.csv`` (and stdout when asked); TensorBoard is added when the
    ``tensorboard`` package is installed."""
    import importlib.util

    from stable_baselines3.common.logger import configure

    formats = ["csv"] + (["stdout"] if stdout else [])
    if importlib.util.find_spec("tensorboard") is not None:
        formats.append("tensorboard")
    model.set_logger(configure(str(folder), formats))


# -- callbacks -------------------------------------------------------------------------------------


def _base_callback() -> type:
    from stable_baselines3.common.callbacks import BaseCallback

    return BaseCallback


def steps_trained(model: Any, total_timesteps: int) -> int:
    """How many timesteps ``model.learn(total_timesteps)`` really takes from where the model
    is: an on-policy algorithm (PPO, A2C) collects whole rollouts of ``n_steps * num_envs``, so
    it rounds the request up to a multiple of that (``--total-steps 256`` with 256 steps and 4
    envs trains 1,024); other algorithms take what is asked."""
    wanted = max(0, int(total_timesteps))
    n_steps = getattr(model, "n_steps", None)
    if not isinstance(n_steps, int) or n_steps <= 0:
        return wanted
    rollout = n_steps * int(model.n_envs)
    return -(-wanted // rollout) * rollout


class ProgressBar(_base_callback()):  # type: ignore[misc]
    """A tqdm progress bar over timesteps (SB3's own needs ``rich``), showing the mean
    episode return of the last episodes. Its total is the steps really trained
    (:func:`steps_trained`), not the ``total_timesteps`` asked for.

    With ``total`` [timesteps] given, it is one bar, with its ETA, over several ``learn``
    calls (checkpoints between chunks, as :func:`~emdp_drive.baselines.recipe.train_driving_ppo`
    does): it opens at the first call, stays open across the others and closes on
    :meth:`close`; ``total`` is then the caller's count of the steps all the calls take.
    """

    def __init__(self, desc: str = "PPO", total: int | None = None) -> None:
        super().__init__()
        self.desc = desc
        self.total = None if total is None else int(total)
        self.bar: Any = None

    def _on_training_start(self) -> None:
        from .._progress import progress_bar

        if self.bar is not None and self.total is not None:
            return  # one bar over every learn call
        if self.total is not None:
            total = self.total
        else:
            asked = int(self.locals["total_timesteps"]) - int(self.model.num_timesteps)
            total = steps_trained(self.model, asked)
        self.bar = progress_bar(True, total=total, desc=self.desc, unit="step", mininterval=2.0)

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_rollout_end(self) -> None:
        buffer = self.model.ep_info_buffer
        if buffer:
            self.set_postfix(ep_return=f"{np.mean([e['r'] for e in buffer]):.1f}")

    def set_postfix(self, **values: str) -> None:
        """Add ``values`` to what the bar shows after its count (e.g. a checkpoint's score)."""
        self.postfix = {**getattr(self, "postfix", {}), **values}
        if self.bar is not None:
            self.bar.set_postfix(self.postfix)

    def _on_training_end(self) -> None:
        if self.total is None:
            self.close()

    def close(self) -> None:
        """Close the bar (a bar with ``total`` stays open between ``learn`` calls until then)."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class LearningCurveCallback(_base_callback()):  # type: ignore[misc]
    """Evaluate ``evaluate(model) -> float`` every ``every`` timesteps (at rollout ends) and at
    the start and end of training; ``curve`` holds ``(timesteps, value)`` pairs and every
    value is logged as ``eval/return``."""

    def __init__(self, evaluate: Callable[[Any], float], every: int) -> None:
        super().__init__()
        if int(every) < 1:
            raise ConfigError(f"LearningCurveCallback: 'every' must be >= 1, got {every}")
        self.evaluate = evaluate
        self.every = int(every)
        self.curve: list[tuple[int, float]] = []
        self._next = 0

    def _record(self) -> None:
        value = float(self.evaluate(self.model))
        self.curve.append((int(self.model.num_timesteps), value))
        self.logger.record("eval/return", value)
        self._next = self.model.num_timesteps + self.every

    def _on_training_start(self) -> None:
        self._record()

    def _on_rollout_end(self) -> None:
        if self.model.num_timesteps >= self._next:
            self._record()

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        if not self.curve or self.curve[-1][0] != self.model.num_timesteps:
            self._record()
