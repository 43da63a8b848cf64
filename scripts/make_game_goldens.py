"""Regenerate the golden trajectories of the game ports: ``tests/golden/games/<name>.npz``.

For every game in ``emdp_drive.games.GAMES`` whose module exists, the golden file holds a short
recording (``GOLDEN_GAMES`` games of ``GOLDEN_STEPS`` steps, seed ``GOLDEN_SEED``) and an eMDP
rollout on it: a fixed pseudo-random agent action sequence from a pinned start, with the
simulated player-1 states, rewards and every ``FRAME_EVERY``-th observation frame. The test
``tests/test_games_common.py::test_golden`` recomputes :func:`golden_arrays` and compares.

Run it (from the repository root) only after a deliberate change of a game's mechanics::

    .venv/bin/python scripts/make_game_goldens.py [name ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from emdp_drive import core
from emdp_drive.games import available_games, make_game
from emdp_drive.games.env import render_frames
from emdp_drive.log_replay import atomic_savez

GOLDEN_DIR = Path(__file__).resolve().parent.parent / "tests" / "golden" / "games"
GOLDEN_GAMES, GOLDEN_STEPS, GOLDEN_SEED = 3, 100, 20240611
ROLLOUT_STEPS, FRAME_EVERY = 60, 10


def golden_arrays(name: str) -> dict[str, np.ndarray]:
    """The arrays stored in the golden file of game ``name`` (deterministic)."""
    game = make_game(name)
    recording = game.play(GOLDEN_GAMES, GOLDEN_STEPS, GOLDEN_SEED)
    arrays: dict[str, np.ndarray] = {
        "responsive": recording.responsive,
        "lengths": recording.lengths,
        "demo_actions": recording.demo_actions,
    }
    for key, value in recording.unresponsive.items():
        arrays["unresponsive__" + key] = value

    # eMDP rollout without termination terms, so that it always runs ROLLOUT_STEPS steps
    demos = recording.to_demonstrations()
    sim = core.StitchedSim(
        demos, game.kernel(), num_slots=1, reward_terms=[core.LogDistance(game.distance_weights)]
    )
    episode = int(np.argmax(recording.lengths))
    steps = min(ROLLOUT_STEPS, int(recording.lengths[episode]) - 1)
    sim.reset(episode=episode, start=0)
    actions = np.random.default_rng(GOLDEN_SEED).integers(0, len(game.agent_actions), steps)
    states, rewards, frames = [sim.responsive[0].copy()], [], []
    for t, action in enumerate(actions):
        if t % FRAME_EVERY == 0:
            frames.append(render_frames(game, sim.responsive, sim.unresponsive).copy()[0])
        result = sim.step(np.array([action], np.int64))
        states.append(sim.responsive[0].copy())
        rewards.append(result.reward[0])
    arrays.update(
        rollout_actions=actions,
        rollout_states=np.array(states),
        rollout_rewards=np.array(rewards),
        rollout_frames=np.array(frames, np.uint8),
    )
    return arrays


def main(argv: list[str]) -> int:
    names = argv or available_games()
    for name in names:
        path = atomic_savez(GOLDEN_DIR / f"{name}.npz", golden_arrays(name))
        print(f"{path}: {path.stat().st_size / 1024:.1f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
