"""Recording SUMO under hostile conditions (issue 15): ``--fcd-out`` is atomic, SUMO dies with
its parent (SIGTERM and SIGKILL), temp folders go away, modes follow the umask."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from emdp_drive.errors import ConfigError
from emdp_drive.sources.sumo import record_sumo

ROOT = Path(__file__).resolve().parents[1]
OLD_FCD = b"<fcd-export><!-- the previous recording --></fcd-export>\n"

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="reads /proc and relies on PR_SET_PDEATHSIG"
)


def _processes_mentioning(text: str) -> list[int]:
    """Pids whose command line contains ``text`` (Linux /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = (entry / "stat").read_text().split(") ")[-1].split()[0]
        except OSError:
            continue
        if text in cmdline and state != "Z" and int(entry.name) != os.getpid():
            found.append(int(entry.name))
    return found


def _start_recording(tmp_path: Path) -> tuple[subprocess.Popen[bytes], Path, Path]:
    """``emdp-drive record sumo`` of a long run (1200 s: ~10 s of SUMO, a log that fits in ~3
    GiB, so the memory check lets it start) in a child Python, with its own TMPDIR; returns
    once SUMO writes into the temp file beside ``fcd.xml``."""
    temp_root = tmp_path / "tmpdir"
    temp_root.mkdir()
    fcd = tmp_path / "fcd.xml"
    fcd.write_bytes(OLD_FCD)
    env = {**os.environ, "TMPDIR": str(temp_root), "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen(
        [sys.executable, "-m", "emdp_drive.cli", "record", "sumo", "--scenario", "highway",
         "--duration", "1200", "--fcd-out", str(fcd), "--out", str(tmp_path / "log.npz"),
         "--no-progress"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        temps = [p for p in tmp_path.glob(".fcd.xml.*.tmp") if p.stat().st_size > 0]
        if temps and _processes_mentioning(str(temps[0])):
            return process, fcd, temp_root
        if process.poll() is not None:
            raise AssertionError(process.communicate())
        time.sleep(0.05)
    process.kill()
    raise AssertionError("SUMO did not start writing within 60 s")


def _wait_gone(text: str, seconds: float = 10.0) -> list[int]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        alive = _processes_mentioning(text)
        if not alive:
            return []
        time.sleep(0.05)
    return _processes_mentioning(text)


def test_sigterm_stops_sumo_keeps_the_old_fcd_and_removes_every_temp_file(tmp_path):
    """Before: the old FCD was replaced by truncated XML, ``sumo`` kept running with PPID 1
    and the temp folder stayed behind."""
    process, fcd, temp_root = _start_recording(tmp_path)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 143, stderr
    assert b"Traceback" not in stderr
    assert _wait_gone(str(tmp_path)) == []
    assert fcd.read_bytes() == OLD_FCD
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fcd.xml", "tmpdir"]
    assert list(temp_root.iterdir()) == []


def test_sigkill_of_the_parent_kills_sumo_and_leaves_the_old_fcd(tmp_path):
    process, fcd, _ = _start_recording(tmp_path)
    process.kill()
    process.communicate(timeout=30)
    assert _wait_gone(str(tmp_path)) == []  # PR_SET_PDEATHSIG: the kernel killed SUMO
    assert fcd.read_bytes() == OLD_FCD
    # what a SIGKILL leaves (documented): the temp file beside the target and the temp
    # folder; the next atomic write to the same target removes the dead writer's temp file
    from emdp_drive._atomic import sweep_stale

    stale = list(tmp_path.glob(".fcd.xml.*.tmp"))
    assert len(stale) == 1
    assert sweep_stale(fcd) == stale and not stale[0].exists()


def test_a_failed_run_leaves_the_old_fcd_and_names_the_target(tmp_path):
    fcd = tmp_path / "fcd.xml"
    fcd.write_bytes(OLD_FCD)
    missing = tmp_path / "missing.add.xml"  # SUMO opens (truncates) its outputs, then fails
    with pytest.raises(ConfigError, match="SUMO failed") as caught:
        record_sumo("highway", 2.0, 0, fcd_out=fcd, sumo_args=["-a", str(missing)])
    assert ".tmp" not in str(caught.value)
    assert fcd.read_bytes() == OLD_FCD
    assert [p.name for p in tmp_path.iterdir()] == ["fcd.xml"]


def test_fcd_out_mode_follows_the_umask(tmp_path):
    saved = os.umask(0o027)
    try:
        record_sumo("highway", 1.0, 0, fcd_out=tmp_path / "fcd.xml.gz", with_road=False)
    finally:
        os.umask(saved)
    assert stat.S_IMODE((tmp_path / "fcd.xml.gz").stat().st_mode) == 0o640
    assert (tmp_path / "fcd.xml.gz").read_bytes()[:2] == b"\x1f\x8b"  # SUMO gzipped the temp
    assert [p.name for p in tmp_path.iterdir()] == ["fcd.xml.gz"]
