"""One declaration of an ``emdp-drive`` subcommand: :class:`Command`.

A command module declares its subcommands as :class:`Command` values (name, help, description,
the function that adds its own options, its handler); :func:`~emdp_drive.cli.commands.
build_parser` adds every one of :func:`~emdp_drive.cli.commands.subcommands` in one loop, and
:meth:`Command.add_to` plugs one into any other ``argparse`` command line.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Command"]


@dataclass(frozen=True, kw_only=True)
class Command:
    """An ``emdp-drive`` subcommand: what ``add_parser`` and ``set_defaults`` get, declared once.

    ``add_arguments(parser)`` adds the command's own options (or its own subcommands, as
    ``record`` does); ``handler`` takes the parsed ``argparse.Namespace`` and returns the exit
    code, and is set as the namespace's ``func`` (None: a command whose subcommands set it).
    ``defaults``: more namespace defaults, e.g. ``handler`` for the commands that set it too.
    """

    name: str
    help: str
    description: str | None = None
    add_arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int] | None
    defaults: Mapping[str, Any] = field(default_factory=dict)

    def add_to(self, subparsers: Any) -> argparse.ArgumentParser:
        """Add this command to an ``argparse`` subparsers object; returns its parser."""
        parser: argparse.ArgumentParser = subparsers.add_parser(
            self.name, help=self.help, description=self.description
        )
        self.add_arguments(parser)
        func = {} if self.handler is None else {"func": self.handler}
        parser.set_defaults(**func, **self.defaults)
        return parser
