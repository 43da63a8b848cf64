"""emdp_drive.warmup and ``emdp-drive compile``: every cached numba function is in a group, the
cache check reads numba's own index, and a cache already written is reported as cached."""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path

import pytest

from emdp_drive import warmup
from emdp_drive.cli import commands as cli

numba = pytest.importorskip("numba")
PACKAGE = Path(warmup.__file__).parent


def test_every_cached_numba_function_is_compiled_by_a_group():
    """A new ``numba.njit(cache=True)`` function that no group runs would compile at a user's
    first call again, after ``emdp-drive compile`` said all was done."""
    defining = set()
    for path in PACKAGE.rglob("*.py"):
        if re.search(r"numba\.njit\(|_paint\.jit\(", path.read_text()):
            parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
            defining.add(".".join(parts))
    assert defining <= set(warmup.COMPILED_MODULES), defining - set(warmup.COMPILED_MODULES)
    found = set(warmup.compiled_functions())
    declared = {f for group in warmup.GROUPS.values() for f in group.functions}
    assert declared <= found, declared - found  # every name resolves to a cached function
    assert found - declared == set(warmup.NOT_WARMED)
    assert {"emdp_drive.envs._fused:fused_step", "emdp_drive.core:_draw_starts"} <= declared


def test_expected_seconds_packs_the_longest_first():
    names = list(warmup.GROUPS)
    seconds = [warmup.GROUPS[n].seconds for n in names]
    assert warmup.expected_seconds(names) == pytest.approx(sum(seconds))
    two = warmup.expected_seconds(names, jobs=2)
    assert max(seconds) <= two < sum(seconds) and two >= sum(seconds) / 2
    assert warmup.expected_seconds([]) == 0


@pytest.fixture
def tiny_group(tmp_path, monkeypatch):
    """A group of one small cached function in a module of its own (compiles in a second)."""
    (tmp_path / "emdp_tiny_cached.py").write_text(
        "import numba\n\n\n@numba.njit(cache=True)\ndef double(x):\n    return 2.0 * x\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("emdp_tiny_cached", None)

    def run():  # a fresh dispatcher each time, as a new process has
        importlib.reload(importlib.import_module("emdp_tiny_cached")).double(1.5)

    group = warmup.WarmUp("tiny", "a tiny function", ("emdp_tiny_cached:double",), run, 1.0)
    monkeypatch.setattr(warmup, "GROUPS", {"tiny": group})
    yield tmp_path / "emdp_tiny_cached.py"
    sys.modules.pop("emdp_tiny_cached", None)


def test_is_cached_reads_numbas_index(tiny_group):
    module = importlib.import_module("emdp_tiny_cached")
    assert not warmup.is_cached(module.double) and warmup.stale() == ["tiny"]
    assert module.double(2.0) == 4.0
    assert warmup.is_cached(module.double) and warmup.stale() == []
    assert warmup.is_cached(importlib.reload(module).double)  # a new process would load it
    tiny_group.write_text(tiny_group.read_text().replace("2.0 * x", "3.0 * x"))
    assert not warmup.is_cached(importlib.reload(module).double)  # the source changed


def test_compile_reports_what_it_compiled_then_cached(tiny_group, capsys):
    assert cli.main(["compile", "--list"]) == 0
    assert re.search(r"emdp_tiny_cached:double +not cached", capsys.readouterr().out)
    assert cli.main(["compile", "--jobs", "1"]) == 0
    first = capsys.readouterr().out
    assert "1 to compile" in first and "compiled 1 builds in" in first
    assert "numba's cache: " in first and "done in " in first
    assert cli.main(["compile", "--only", "tiny"]) == 0
    second = capsys.readouterr().out
    assert "(all cached" in second and "cached: loaded 1 builds in" in second
    assert "compiled 1 builds" not in second and "everything was cached" in second
    assert cli.main(["compile", "--list"]) == 0
    assert re.search(r"emdp_tiny_cached:double +cached", capsys.readouterr().out)


def test_compile_fails_when_the_cache_lacks_a_function_afterwards(tiny_group, capsys, monkeypatch):
    monkeypatch.setattr(warmup, "is_cached", lambda dispatcher: False)
    assert cli.main(["compile", "--jobs", "1"]) == 1
    out = capsys.readouterr().out
    assert "NOT in numba's cache afterwards: emdp_tiny_cached:double" in out
    assert "numba's cache still lacks emdp_tiny_cached:double" in out


def test_compile_refuses_an_unknown_group(capsys):
    assert cli.main(["compile", "--only", "nope"]) == 2
    err = capsys.readouterr().err
    assert "no such group" in err and "driving" in err
