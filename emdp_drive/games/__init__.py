"""Atari-style two-player games as eMDPs: the registry, recording and gymnasium registration.

Each game module is imported only when first used, so a missing or broken game never breaks
importing the package or :func:`register`.
"""

from __future__ import annotations

import importlib
import importlib.util

from ..errors import ConfigError
from .base import FRAME_SIZE, GamePort, GameRecording

__all__ = [
    "FRAME_SIZE",
    "GAMES",
    "GamePort",
    "GameRecording",
    "available_games",
    "env_id",
    "make_game",
    "record_demonstrations",
    "register",
]

GAMES: dict[str, str] = {
    "pong": "emdp_drive.games.pong:Pong",
    "surround": "emdp_drive.games.surround:Surround",
    "boxing": "emdp_drive.games.boxing:Boxing",
    "tennis": "emdp_drive.games.tennis:Tennis",
    "assault": "emdp_drive.games.assault:Assault",
    "carnival": "emdp_drive.games.carnival:Carnival",
    "breakout": "emdp_drive.games.breakout:Breakout",
}
"""Game name -> ``"module:Class"`` of its :class:`GamePort`."""


def env_id(name: str) -> str:
    """The gymnasium id of a game: ``"pong"`` -> ``"emdp_drive/Pong-v0"``."""
    return f"emdp_drive/{name.title()}-v0"


def _module_exists(name: str) -> bool:
    module = GAMES[name].split(":")[0]
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def available_games() -> list[str]:
    """Names in :data:`GAMES` whose module is installed (without importing them)."""
    return [name for name in GAMES if _module_exists(name)]


def make_game(name: str | GamePort) -> GamePort:
    """A fresh :class:`GamePort` for ``name`` (a key of :data:`GAMES`); ports pass through."""
    if isinstance(name, GamePort):
        return name
    key = str(name).lower()
    if key not in GAMES:
        raise ConfigError(f"make_game: unknown game {name!r}; known games: {', '.join(GAMES)}")
    module_name, class_name = GAMES[key].split(":")
    if not _module_exists(key):
        raise ConfigError(
            f"make_game: game {key!r} is registered but its module {module_name} is not installed "
            f"yet; available: {', '.join(available_games())}"
        )
    port_class = getattr(importlib.import_module(module_name), class_name)
    return port_class()


def record_demonstrations(
    game: str | GamePort, n: int = 10, max_len: int = 500, seed: int = 0
) -> GameRecording:
    """Play ``n`` games of at most ``max_len`` steps with the scripted demonstrators.

    Same arguments -> the same recording, bit for bit. Save it with ``.save(path)`` and load
    it with :meth:`GameRecording.load`.
    """
    if int(n) < 1:
        raise ConfigError(f"record_demonstrations: 'n' must be >= 1, got {n}")
    if int(max_len) < 2:
        raise ConfigError(f"record_demonstrations: 'max_len' must be >= 2, got {max_len}")
    return make_game(game).play(int(n), int(max_len), int(seed))


def register() -> None:
    """Register ``emdp_drive/<Title>-v0`` with gymnasium for every game whose module exists.

    Idempotent. Entry point ``emdp_drive.games.env:GameEnv`` with ``game=<name>``.
    """
    import gymnasium

    for name in available_games():
        game_id = env_id(name)
        if game_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=game_id, entry_point="emdp_drive.games.env:GameEnv", kwargs={"game": name}
        )
