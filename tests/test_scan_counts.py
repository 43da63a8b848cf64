"""``benchmarks/scan_counts.py`` replays the compiled scan in Python on counting arrays: run as
users run it (a subprocess; no test imports ``benchmarks/``), it must keep calling the scan as
the compiled step does (a new argument breaks this test, not the benchmark silently) and its
counts must show the index at work."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from emdp_drive.envs import _fused

pytestmark = pytest.mark.skipif(not _fused.AVAILABLE, reason="numba is not installed")

ROOT = Path(__file__).resolve().parents[1]


def run_benchmark(script: str, *args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``python benchmarks/<script> args`` with this checkout first on the path."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("PYTEST_ADDOPTS", None)
    return subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def table_row(output: str, first: str) -> list[str]:
    """The cells of the markdown table row whose first cell is ``first``."""
    rows = [line for line in output.splitlines() if line.startswith(f"| {first} |")]
    assert len(rows) == 1, output
    return [cell.strip() for cell in rows[0].strip("|").split("|")]


def test_the_counts_of_a_scan_show_the_index_visiting_the_neighbourhood():
    done = run_benchmark("scan_counts.py", "--sizes", "512", "--slots", "16")
    assert done.returncode == 0, done.stderr[-3000:]
    _, replayed, strips, visited, records, nearest = table_row(done.stdout, "sweep N = 512")
    replayed_count = int(replayed.replace(",", ""))
    assert replayed_count > 400
    assert 0 < float(visited) < replayed_count / 4  # the neighbourhood, not all of them
    assert float(strips) >= 1
    assert 0 < float(nearest) <= 8  # K = 8 found among the visited
    assert float(records) >= float(nearest)  # the hint's records at least
