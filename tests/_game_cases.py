"""Shared helpers of the game tests: the list of installed games, small cached recordings and
the golden-file generator (loaded from ``scripts/make_game_goldens.py``)."""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path

import numpy as np

from emdp_drive import core
from emdp_drive.games import GameRecording, available_games, make_game

ROOT = Path(__file__).resolve().parent.parent
GAME_NAMES = available_games()
SMALL_GAMES, SMALL_STEPS, SMALL_SEED = 3, 80, 7


@functools.cache
def small_recording(name: str) -> GameRecording:
    """3 games of 80 steps (treat as read-only)."""
    return make_game(name).play(SMALL_GAMES, SMALL_STEPS, SMALL_SEED)


@functools.cache
def golden_script():
    """The module ``scripts/make_game_goldens.py``."""
    path = ROOT / "scripts" / "make_game_goldens.py"
    spec = importlib.util.spec_from_file_location("make_game_goldens", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def make_sim(
    name: str, recording: GameRecording, num_slots: int, seed: int = 0
) -> core.StitchedSim:
    """A StitchedSim of the recording with the game's reward and termination terms."""
    game = make_game(name)
    return core.StitchedSim(
        recording.to_demonstrations(),
        game.kernel(),
        num_slots=num_slots,
        reward_terms=[core.LogDistance(game.distance_weights), *game.reward_terms()],
        termination_terms=game.termination_terms(),
        seed=seed,
    )


def assert_trees_equal(left: dict[str, np.ndarray], right: dict[str, np.ndarray]) -> None:
    assert sorted(left) == sorted(right)
    for key in left:
        np.testing.assert_array_equal(left[key], right[key], err_msg=key)
