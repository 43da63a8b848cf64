"""Argument parsing shared by the examples: a dataclass of arguments becomes a CLI."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any, TypeVar

T = TypeVar("T")


def parse_args(cls: type[T], argv: list[str] | None = None, doc: str | None = None) -> T:
    """``--field value`` for every dataclass field (bools: ``--field`` / ``--no-field``)."""
    parser = argparse.ArgumentParser(
        description=doc, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    for field in dataclasses.fields(cls):
        default: Any = field.default
        name = "--" + field.name.replace("_", "-")
        if isinstance(default, bool):
            parser.add_argument(name, action=argparse.BooleanOptionalAction, default=default)
        else:
            parser.add_argument(name, type=type(default), default=default)
    return cls(**vars(parser.parse_args(argv)))
