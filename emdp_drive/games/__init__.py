"""Atari-style two-player games as eMDPs: the ports' registry, recording and gymnasium registration.

The ports live in the one registry (:data:`emdp_drive.registry.GAMES`, seen here as
:data:`GAMES`): the built-in ones, yours (:func:`register_game`, no edit of this package) and
installed packages' (entry point group ``emdp_drive.games``). Each game module is imported only
when first used, so a missing or broken game never breaks importing the package or
:func:`register`.
"""

from __future__ import annotations

from collections.abc import Mapping

from .. import registry
from ..errors import ConfigError
from ..registry import register_game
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
    "register_game",
]

for _name, _port in (
    ("pong", "Pong"),
    ("surround", "Surround"),
    ("boxing", "Boxing"),
    ("tennis", "Tennis"),
    ("assault", "Assault"),
    ("carnival", "Carnival"),
    ("breakout", "Breakout"),
):  # the built-in ports in the one registry, each module imported on first use
    registry.GAMES.register_lazy(_name, f"emdp_drive.games.{_name}:{_port}")
del _name, _port

GAMES: Mapping[str, type] = registry.GAMES.view()
"""Game name -> its :class:`GamePort` class (imported on access): a live view of
:data:`emdp_drive.registry.GAMES`, so the built-in ports, :func:`register_game`'s and those of
installed packages (entry point group ``emdp_drive.games``) are all here."""


def env_id(name: str) -> str:
    """The gymnasium id of a game: ``"pong"`` -> ``"emdp_drive/Pong-v0"``."""
    return f"emdp_drive/{name.title()}-v0"


def available_games() -> list[str]:
    """Names in :data:`GAMES` whose module is installed (without importing them)."""
    return [name for name in registry.GAMES.names() if registry.GAMES.available(name)]


def make_game(name: str | GamePort) -> GamePort:
    """A fresh :class:`GamePort` for ``name`` (a key of :data:`GAMES`); ports pass through."""
    if isinstance(name, GamePort):
        return name
    key = str(name).lower()
    if key not in registry.GAMES:
        raise ConfigError(
            f"make_game: unknown game {name!r}; known games: {', '.join(registry.GAMES.names())} "
            "(add one with emdp_drive.register_game)"
        )
    if not registry.GAMES.available(key):
        raise ConfigError(
            f"make_game: game {key!r} is registered but its module is not installed yet; "
            f"available: {', '.join(available_games())}"
        )
    port_class = registry.GAMES.get(key, "make_game")
    return port_class()  # type: ignore[no-any-return]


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
    """Register ``emdp_drive/<Title>-v0`` with gymnasium for every game whose module exists (and
    from now on for every game registered, :func:`register_game` or an installed package's entry
    point).

    Idempotent. Entry point ``emdp_drive.games.env:GameEnv`` with ``game=<name>``.
    """
    registry.GAMES.on_register = _register_env
    for name in available_games():
        _register_env(name)


def _register_env(name: str) -> None:
    import gymnasium

    game_id = env_id(name)
    if game_id in gymnasium.registry:
        return
    gymnasium.register(
        id=game_id, entry_point="emdp_drive.games.env:GameEnv", kwargs={"game": name}
    )
