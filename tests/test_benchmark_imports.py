"""``benchmarks/`` holds the scripts users run, so they use emdp_drive as users can: its public
names only (issue 28). What the package keeps private (``emdp_drive.envs._fused``, a ``_name``
of any module) changes with the code; the measurements that need it are the package's own
(:mod:`emdp_drive.envs.profiling`). Sibling scripts (``bench_step``, ``_files``) are the
benchmarks' own and may be imported."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"

_PRIVATE_PATH = re.compile(r"\bemdp_drive(\.\w+)*\._(?!_)\w*")
"""A dotted emdp_drive name with a part that starts with one underscore, in any string."""


def _private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def private_uses(source: str, filename: str = "<string>") -> list[str]:
    """Every private use of emdp_drive in ``source``, as ``line: what``: an import of a private
    module or name (``import emdp_drive.x._y``, ``from emdp_drive.x._y import z``, ``from
    emdp_drive.envs import _fused``), a string naming one (``import_module(...)``), and any
    ``obj._name`` attribute read except on ``self`` and ``cls`` (statically an emdp_drive
    object, ``task._ego_size``, is not told from another, and the benchmarks need neither)."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "emdp_drive" and any(map(_private, parts)):
                    found.append(f"{node.lineno}: import {alias.name}")
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            parts = node.module.split(".")
            if parts[0] != "emdp_drive":
                continue
            names = [alias.name for alias in node.names]
            if any(map(_private, parts)) or any(map(_private, names)):
                found.append(f"{node.lineno}: from {node.module} import {', '.join(names)}")
        elif isinstance(node, ast.Attribute) and _private(node.attr):
            owner = node.value
            if not (isinstance(owner, ast.Name) and owner.id in ("self", "cls")):
                found.append(f"{node.lineno}: {ast.unparse(node)}")
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            match = _PRIVATE_PATH.search(node.value)
            if match:
                found.append(f"{node.lineno}: the string {match.group(0)!r}")
    return found


SCRIPTS = sorted(BENCHMARKS.glob("*.py"))


def test_there_are_benchmark_scripts():
    names = {path.name for path in SCRIPTS}
    assert {"bench_step.py", "bench_city.py", "index_cells.py", "scan_counts.py"} <= names


@pytest.mark.parametrize("path", SCRIPTS, ids=[path.name for path in SCRIPTS])
def test_the_benchmarks_use_public_names_only(path):
    uses = private_uses(path.read_text(), str(path))
    assert not uses, (
        f"benchmarks/{path.name} uses emdp_drive's private names: {uses}; measure through "
        "emdp_drive.envs.profiling (or make the name public) instead"
    )


@pytest.mark.parametrize(
    "line",
    [
        "import emdp_drive.envs._fused",
        "import emdp_drive.envs._fused as fused",
        "from emdp_drive.envs._fused import Term",
        "from emdp_drive.envs import DrivingTask, _fused",
        "from emdp_drive import _atomic",
        "def f():\n    from emdp_drive._lazy import lazy_getattr",
        "size = task._ego_size[0]",
        "importlib.import_module('emdp_drive.envs._fused')",
    ],
)
def test_the_check_finds_each_kind_of_private_use(line):
    assert private_uses(line)


@pytest.mark.parametrize(
    "line",
    [
        "from emdp_drive.envs import DrivingTask, profiling",
        "import emdp_drive.envs.profiling",
        "from emdp_drive import __version__",
        "from _files import atomic_write_bytes",  # a sibling script, not the package
        "from .bench_step import TERMS",
        "self._answer()",
        "x = task.demos.unresponsive['valid']",
    ],
)
def test_the_check_lets_public_uses_pass(line):
    assert not private_uses(line)
