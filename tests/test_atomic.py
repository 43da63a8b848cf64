"""The one atomic-write helper: modes follow the umask, temp files never outlive a failed write,
stale temp files of killed writers are swept, and errors name the target."""

from __future__ import annotations

import errno
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _logs import straight_log
from emdp_drive.cli.eval import _atomic_write

from emdp_drive import _atomic
from emdp_drive._atomic import atomic_path, atomic_write, atomic_write_bytes, sweep_stale
from emdp_drive.sources.tabular import write_table


@pytest.fixture
def umask():
    """Set the process umask for one test and restore it."""
    saved = os.umask(0o022)
    os.umask(saved)

    def set_mask(mask: int) -> None:
        os.umask(mask)

    yield set_mask
    os.umask(saved)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _writers():
    log = straight_log(num_steps=5, num_vehicles=2)
    return {
        "save.npz": lambda p: log.save(p),
        "table.csv": lambda p: write_table(log, p),
        "table.parquet": lambda p: write_table(log, p),
        "report.md": lambda p: _atomic_write(p, b"# report"),
        "bytes.bin": lambda p: atomic_write_bytes(p, b"data"),
    }


@pytest.mark.parametrize("name", list(_writers()))
@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077])
def test_new_files_get_0666_minus_the_umask(tmp_path, umask, name, mask):
    umask(mask)
    path = tmp_path / name
    _writers()[name](path)
    assert _mode(path) == 0o666 & ~mask


@pytest.mark.parametrize("name", list(_writers()))
@pytest.mark.parametrize("existing", [0o644, 0o600, 0o664])
def test_an_existing_file_keeps_its_mode(tmp_path, umask, name, existing):
    umask(0o077)
    path = tmp_path / name
    path.write_bytes(b"old")
    path.chmod(existing)
    _writers()[name](path)
    assert _mode(path) == existing and path.read_bytes() != b"old"


def test_a_failed_write_leaves_the_old_file_and_no_temp_file(tmp_path):
    path = tmp_path / "log.npz"
    path.write_bytes(b"old")

    def broken(tmp: Path) -> None:
        tmp.write_bytes(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(path, broken)
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.npz"]


def test_os_errors_name_the_target_not_the_temp_file(tmp_path):
    path = tmp_path / "out.csv"

    def full_disk(tmp: Path) -> None:
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp))

    with pytest.raises(OSError) as caught:
        atomic_write(path, full_disk)
    assert caught.value.filename == str(path) and caught.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []


def test_stale_temp_files_of_dead_writers_are_swept(tmp_path):
    path = tmp_path / "log.npz"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    dead_pid = int(dead.stdout)
    tag = _atomic._host_tag()
    stale = tmp_path / f".log.npz.{dead_pid}-{tag}.abcd1234.tmp"
    live = tmp_path / f".log.npz.{os.getppid()}-{tag}.efgh5678.tmp"  # a live process: kept
    other_host = tmp_path / f".log.npz.{dead_pid}-00000000.ijkl9012.tmp"
    unrelated = tmp_path / f".other.npz.{dead_pid}-{tag}.mnop3456.tmp"
    for p in (stale, live, other_host, unrelated):
        p.write_bytes(b"x" * 10)
    assert sweep_stale(path) == [stale]
    atomic_write_bytes(path, b"new")
    remaining = sorted(p.name for p in tmp_path.iterdir())
    assert remaining == sorted(["log.npz", live.name, other_host.name, unrelated.name])


def test_atomic_path_suffix_and_cleanup(tmp_path):
    target = tmp_path / "fcd.xml.gz"
    with atomic_path(target, suffix=".tmp.gz") as tmp:
        assert tmp.parent == tmp_path and tmp.name.endswith(".tmp.gz")
        assert tmp.name.startswith(".fcd.xml.gz.")
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new" and not tmp.exists()
    with pytest.raises(ValueError, match="suffix"):
        with atomic_path(target, suffix=".gz"):
            pass


def test_savez_through_the_helper_is_loadable(tmp_path):
    from emdp_drive.log_replay import atomic_savez

    path = atomic_savez(tmp_path / "a.npz", {"a": np.arange(3)})
    with np.load(path) as npz:
        np.testing.assert_array_equal(npz["a"], np.arange(3))
