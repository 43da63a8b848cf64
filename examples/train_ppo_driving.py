"""PPO on the driving eMDP of a SUMO log (synthetic log when SUMO is missing).

    python examples/train_ppo_driving.py --total-steps 50000 --out runs/ppo_driving

Writes ``progress.csv`` (SB3's logger) and ``model.zip`` to ``--out``; load it back with
``PPO.load(out / "model.zip")`` and evaluate with ``examples/evaluate.py``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import torch
from _common import parse_args, run_folder

from emdp_drive._media import frame_ms_for, write_gif
from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.gamma import GammaAnnealingCallback
from emdp_drive.observation import ObservationConfig


@dataclass
class Args:
    scenario: str = "highway"
    """SUMO scenario to record."""
    seed: int = 0
    """Seed of the recording, the envs and PPO."""
    duration: float = 50.0
    """Seconds of traffic to record (after 10 s of warm-up)."""
    num_demos: int = 10
    """Demonstrations: the vehicles present the longest."""
    total_steps: int = 50_000
    """PPO timesteps."""
    num_envs: int = 4
    """Parallel envs."""
    window: int = 20
    """Training episodes are windows of this many steps."""
    gamma: float = 0.95
    """Discount (end value when annealing)."""
    anneal_gamma: bool = False
    """Anneal γ from 0 (BC regime) to ``gamma`` (Sec. 4)."""
    log_std_init: float = -2.5
    """Initial log standard deviation of the actions (normalised units; see
    ``benchmarks/paper_comparison.py``: wide exploration biases the learned mean)."""
    lane_features: bool = True
    """Observe the offset and heading to the nearest lane
    (``ObservationConfig(lane_features=True)``); train and evaluate a model the same way."""
    out: str = "runs/ppo_driving"
    """Output folder."""
    progress: bool = True
    """Show a progress bar."""
    capture_video: bool = False
    """Also write ``episode.gif``: the trained policy on one training episode (ego green, the
    logged expert as a red ghost)."""


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(Args, argv, __doc__)
    out = run_folder(args.out)  # one folder per run: never overwrite an earlier one
    torch.set_num_threads(1)
    (log,), source = tr.driving_logs(args.scenario, [args.seed], duration=args.duration)
    print(f"logs: {source}")
    egos = tr.longest_present(log, args.num_demos, min_steps=2 * args.window)
    venv = tr.driving_vec_env(
        log,
        args.num_envs,
        seed=args.seed,
        gamma=args.gamma,
        ego=egos,
        kernel=tr.highway_kernel(log),
        window=args.window,
        observation=ObservationConfig(lane_features=args.lane_features),
    )
    model = tr.make_ppo(
        venv, seed=args.seed, gamma=args.gamma, policy_kwargs={"log_std_init": args.log_std_init}
    )
    tr.configure_csv_logger(model, out)
    callbacks = [GammaAnnealingCallback(0.0, args.gamma)] if args.anneal_gamma else []
    if args.progress:
        callbacks.append(tr.ProgressBar("PPO driving"))
    trained = tr.steps_trained(model, args.total_steps)
    if trained != args.total_steps:  # PPO collects whole rollouts of n_steps x num_envs
        print(
            f"training {trained} steps: PPO rounds --total-steps {args.total_steps} up to whole "
            f"rollouts of {model.n_steps} steps x {args.num_envs} envs"
        )
    model.learn(args.total_steps, callback=callbacks)
    log.save(out / "train_log.npz")
    path = tr.save_model(model, out / "model.zip")
    print(f"saved {path}")
    if args.capture_video:
        env = tr.driving_env(
            log,
            ego=egos,
            kernel=tr.highway_kernel(log),
            observation=ObservationConfig(lane_features=args.lane_features),
            render_mode="rgb_array",
        )
        frames: list = []
        ev.run_episodes(model, env, ev.evaluation_pins(env, limit=1), max_steps=200, frames=frames)
        gif = write_gif(out / "episode.gif", frames[::2], frame_ms=frame_ms_for(log.dt, 2))
        print(f"saved {gif}")
    return path


if __name__ == "__main__":
    main()
