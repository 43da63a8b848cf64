"""Every code block in README.md and docs/*.md runs as written, so a doc that breaks fails CI.

Rules (what the markdown may rely on):

- a ```python block is executed (a fresh interpreter) unless its first line is a comment naming
  a file, ``# test_planner.py``: then it is written to that file for the blocks after it;
- a ```bash / ```sh / ```shell / bare ``` block runs each line that starts with a command we
  ship or document (``emdp-drive``, ``python``, ``pytest``, ``make``, optionally after
  ``VAR=value`` settings) in bash; other lines (diagrams, output) are not commands;
- the blocks of one file run in order in one temp folder, which holds ``log.npz`` (a copy of
  the packaged default log) and links to the repository's ``examples/``, ``scripts/`` and
  ``emdp_drive/``, so repository paths work and outputs land in the temp folder;
  ``emdp-drive``, ``python`` and ``pytest`` are this interpreter with this checkout first;
- a block that cannot run in CI time is marked ``<!-- doc-test: skip (reason) -->`` on the
  line before its fence; the test counts and prints those.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from emdp_drive.default_log import DEFAULT_LOG

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELL = {"", "bash", "sh", "shell", "console"}
COMMANDS = ("emdp-drive", "python", "pytest", "make")
SKIP = re.compile(r"<!--\s*doc-test:\s*skip\s*\((?P<reason>[^)]+)\)\s*-->")
FILE_BLOCK = re.compile(r"#\s*(?P<name>[\w.-]+\.py)\b")
ENV_PREFIX = re.compile(r"^(?:[A-Z_][A-Z0-9_]*=\S*\s+)*")


@dataclass(frozen=True)
class Block:
    path: Path
    line: int  # of the opening fence, 1-based
    language: str
    text: str
    skip: str | None  # the reason of a skip marker

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def blocks(path: Path) -> list[Block]:
    """The fenced blocks of a markdown file, with the skip marker before each."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out: list[Block] = []
    index = 0
    while index < len(lines):
        match = re.match(r"^(\s*)```(\S*)\s*$", lines[index])
        if not match:
            index += 1
            continue
        start, indent, language = index, match.group(1), match.group(2).lower()
        body = []
        index += 1
        while index < len(lines) and not lines[index].strip().startswith("```"):
            body.append(lines[index][len(indent) :])
            index += 1
        index += 1  # the closing fence
        previous = next((lines[k] for k in range(start - 1, -1, -1) if lines[k].strip()), "")
        marker = SKIP.search(previous)
        out.append(
            Block(path, start + 1, language, "\n".join(body), marker["reason"] if marker else None)
        )
    return out


def shell_commands(block: Block) -> list[str]:
    """The lines of a shell block that run something we ship or document."""
    commands = []
    for line in block.text.replace("\\\n", " ").splitlines():
        stripped = line.strip()
        words = ENV_PREFIX.sub("", stripped).split()
        if words and words[0] in COMMANDS:
            commands.append(stripped)
    return commands


def _workspace(folder: Path) -> dict[str, str]:
    """Links to the repository, the default log and a bin folder of shims; the environment."""
    for name in ("examples", "scripts", "emdp_drive"):
        (folder / name).symlink_to(ROOT / name)
    shutil.copy(DEFAULT_LOG, folder / "log.npz")
    bin_dir = folder / ".bin"
    bin_dir.mkdir()
    shims = {
        "python": f'exec "{sys.executable}" "$@"',
        "emdp-drive": f'exec "{sys.executable}" -m emdp_drive.cli "$@"',
        "pytest": f'exec "{sys.executable}" -m pytest -p no:cacheprovider "$@"',
    }
    for name, line in shims.items():
        shim = bin_dir / name
        shim.write_text(f"#!/bin/sh\n{line}\n")
        shim.chmod(0o755)
    env = dict(os.environ)
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    env["MPLBACKEND"] = "Agg"
    env.pop("PYTEST_ADDOPTS", None)
    return env


def _run(args: list[str], folder: Path, env: dict[str, str], block: Block, what: str) -> None:
    done = subprocess.run(
        args, cwd=folder, env=env, capture_output=True, text=True, timeout=240, check=False
    )
    if done.returncode != 0:
        pytest.fail(
            f"{block.where}: {what} exited {done.returncode}\n--- stdout\n{done.stdout[-3000:]}"
            f"\n--- stderr\n{done.stderr[-3000:]}",
            pytrace=False,
        )


@pytest.mark.slow
@pytest.mark.parametrize("doc", DOCS, ids=[str(d.relative_to(ROOT)) for d in DOCS])
def test_doc_blocks_run(doc, tmp_path):
    env = _workspace(tmp_path)
    ran, skipped = 0, []
    for block in blocks(doc):
        if block.skip is not None:
            skipped.append(f"{block.where} ({block.skip})")
            continue
        if block.language == "python":
            first = block.text.lstrip().splitlines()[0] if block.text.strip() else ""
            named = FILE_BLOCK.match(first)
            if named:
                (tmp_path / named["name"]).write_text(block.text)
                continue
            _run([sys.executable, "-c", block.text], tmp_path, env, block, "python block")
            ran += 1
        elif block.language in SHELL:
            for command in shell_commands(block):
                _run(["bash", "-c", command], tmp_path, env, block, repr(command))
                ran += 1
    print(f"{doc.name}: {ran} blocks/commands ran; {len(skipped)} skipped: {skipped}")


def test_the_extractor_sees_blocks_markers_and_commands(tmp_path):
    """The rules above, on a made-up page (so the doc test cannot pass by seeing nothing)."""
    page = tmp_path / "page.md"
    page.write_text(
        "Text.\n\n```python\nprint(1)\n```\n\n<!-- doc-test: skip (takes hours) -->\n"
        "```bash\nmake demo\n```\n\n```\n make test   # comment\n a -> b diagram\n"
        "FOO=1 pytest -q x.py\n```\n\n```toml\n[suite]\n```\n"
    )
    found = blocks(page)
    assert [b.language for b in found] == ["python", "bash", "", "toml"]
    assert [b.skip for b in found] == [None, "takes hours", None, None]
    assert shell_commands(found[2]) == ["make test   # comment", "FOO=1 pytest -q x.py"]
    every = [b for doc in DOCS for b in blocks(doc)]
    assert sum(b.language == "python" for b in every) >= 4
    assert any(shell_commands(b) for b in every)
