"""Behaviour cloning on the same demonstrations as the eMDP agent (driving or a game).

    python examples/train_bc.py --task driving
    python examples/train_bc.py --task pong --obs objects

Driving: expert actions from the inverse bicycle kernel. Games: the demonstrator's own
recorded actions. Writes ``bc.pt`` (and ``train_log.npz`` / ``demos.npz``) to ``--out``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import torch
from _common import parse_args, run_folder

from emdp_drive._atomic import atomic_write
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs
from emdp_drive.observation import ObservationConfig


@dataclass
class Args:
    task: str = "driving"
    """"driving" or a game name."""
    obs: str = "objects"
    """Games: "frames" or "objects"."""
    scenario: str = "highway"
    """Driving: SUMO scenario."""
    duration: float = 50.0
    """Driving: seconds recorded."""
    num_demos: int = 10
    """Demonstrations."""
    max_len: int = 500
    """Games: longest demonstration [steps]."""
    seed: int = 0
    """Seed of the data and the fit."""
    epochs: int = 30
    """BC epochs."""
    lane_features: bool = True
    """Driving: observe the offset and heading to the nearest lane
    (``ObservationConfig(lane_features=True)``); train and evaluate a model the same way."""
    out: str = "runs/bc"
    """Output folder."""
    progress: bool = True
    """Show a progress bar."""


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(Args, argv, __doc__)
    torch.set_num_threads(1)
    out = run_folder(args.out)
    if args.task == "driving":
        (log,), source = tr.driving_logs(args.scenario, [args.seed], duration=args.duration)
        print(f"logs: {source}")
        log.save(out / "train_log.npz")
        env = tr.driving_env(
            log,
            ego=tr.longest_present(log, args.num_demos),
            kernel=tr.highway_kernel(log),
            observation=ObservationConfig(lane_features=args.lane_features),
        )
    else:
        from emdp_drive.games import record_demonstrations

        recording = record_demonstrations(
            args.task, n=args.num_demos, max_len=args.max_len, seed=args.seed
        )
        recording.save(out / "demos.npz")
        env = tr.game_env(args.task, recording, seed=args.seed, obs=args.obs)
    observations, actions = expert_pairs(env)
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=args.epochs, seed=args.seed))
    bc.fit(observations, actions, progress=args.progress)
    path = bc.save(out / "bc.pt", layout=env)  # the task layout (driving; None for games)
    # the loss of every epoch, like SB3's progress.csv
    losses = "epoch,loss\n" + "".join(f"{i + 1},{v:.6g}\n" for i, v in enumerate(bc.history))
    atomic_write(out / "losses.csv", lambda tmp: tmp.write_text(losses))
    print(f"{len(actions)} pairs, final loss {bc.history[-1]:.4g}; saved {path} and losses.csv")
    return path


if __name__ == "__main__":
    main()
