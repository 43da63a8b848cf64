"""PPO on a game's eMDP: PaperCNN on stacked frames (paper App. L) or an MLP on object states.

    python examples/train_ppo_game.py --game pong --obs objects --total-steps 50000

Writes ``progress.csv``, ``demos.npz`` (the recording) and ``model.zip`` to ``--out``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import torch
from _common import parse_args, run_folder

from emdp_drive.baselines import training as tr
from emdp_drive.games import record_demonstrations


@dataclass
class Args:
    game: str = "pong"
    """A name from emdp_drive.games.GAMES."""
    obs: str = "frames"
    """"frames" (PaperCNN) or "objects" (MLP)."""
    num_demos: int = 10
    """Recorded demonstrations (paper: 10)."""
    max_len: int = 500
    """Longest demonstration [steps] (paper: 500)."""
    seed: int = 0
    """Seed of the recording, the envs and PPO."""
    total_steps: int = 100_000
    """PPO timesteps (= processed frames)."""
    num_envs: int = 4
    """Parallel envs."""
    gamma: float = 0.95
    """Discount."""
    out: str = "runs/ppo_game"
    """Output folder."""
    progress: bool = True
    """Show a progress bar."""


def main(argv: list[str] | None = None) -> Path:
    args = parse_args(Args, argv, __doc__)
    out = run_folder(args.out)  # one folder per run: never overwrite an earlier one
    torch.set_num_threads(1)
    recording = record_demonstrations(
        args.game, n=args.num_demos, max_len=args.max_len, seed=args.seed
    )
    recording.save(out / "demos.npz")
    venv = tr.game_vec_env(
        args.game, recording, args.num_envs, seed=args.seed, obs=args.obs, gamma=args.gamma
    )
    model = tr.make_ppo(venv, seed=args.seed, frames=args.obs == "frames", gamma=args.gamma)
    tr.configure_csv_logger(model, out)
    model.learn(
        args.total_steps, callback=[tr.ProgressBar(f"PPO {args.game}")] if args.progress else []
    )
    path = tr.save_model(model, out / "model.zip")
    print(f"saved {path}")
    return path


if __name__ == "__main__":
    main()
