"""Argument parsing shared by the examples: a dataclass of arguments becomes a CLI."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


def run_folder(out: str | Path) -> Path:
    """``out`` when it does not exist or is empty, else the first free ``out-2``, ``out-3``, ...:
    one folder per run, so a second run never overwrites the first."""
    base = Path(out)
    candidate, number = base, 1
    while candidate.exists() and any(candidate.iterdir()):
        number += 1
        candidate = base.with_name(f"{base.name}-{number}")
    return candidate


def parse_args(cls: type[T], argv: list[str] | None = None, doc: str | None = None) -> T:
    """``--field value`` for every dataclass field (bools: ``--field`` / ``--no-field``;
    tuples: ``--field a b c``), with each field's docstring as its help."""
    parser = argparse.ArgumentParser(
        description=doc, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    helps = _field_docs(cls)
    for field in dataclasses.fields(cls):
        default: Any = field.default
        name = "--" + field.name.replace("_", "-")
        text = helps.get(field.name, "")
        if isinstance(default, bool):
            parser.add_argument(
                name, action=argparse.BooleanOptionalAction, default=default, help=text
            )
        elif isinstance(default, tuple):
            parser.add_argument(name, nargs="*", default=default, help=text)
        else:
            parser.add_argument(
                name, type=type(default), default=default, help=f"{text} (default: {default})"
            )
    values = vars(parser.parse_args(argv))
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})


def _field_docs(cls: type) -> dict[str, str]:
    """The string literal under each field of a dataclass (CleanRL's ``Args`` style)."""
    import ast
    import inspect
    import itertools
    import textwrap

    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):
        return {}
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    out = {}
    for node, after in itertools.pairwise(body):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            out[node.target.id] = " ".join(after.value.value.split()).replace("%", "%%")
    return out
