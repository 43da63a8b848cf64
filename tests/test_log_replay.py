"""DrivingLog: validation, atomic save/load, demonstrations for any ego, windows."""

from __future__ import annotations

import dataclasses
import io
import os
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from _logs import straight_log

from emdp_drive.errors import ConfigError, LogFormatError
from emdp_drive.limits import Limits
from emdp_drive.log_replay import DrivingLog, load_log, to_demonstrations
from emdp_drive.road import RoadGeometry


def arrays(num_steps=6, num_vehicles=2):
    shape = (num_steps, num_vehicles)
    return dict(
        x=np.zeros(shape),
        y=np.zeros(shape) + [0.0, 5.0],
        heading=np.zeros(shape),
        speed=np.ones(shape),
        length=np.full(num_vehicles, 4.0),
        width=np.full(num_vehicles, 2.0),
        valid=np.ones(shape, bool),
        dt=0.1,
    )


@pytest.mark.parametrize(
    "change, message",
    [
        ({"dt": 0.0}, "'dt'"),
        ({"dt": -1.0}, "'dt'"),
        ({"x": np.zeros((5, 2))}, "'x'.*shape"),
        ({"valid": np.ones((6, 2), int)}, "boolean"),
        ({"ids": ["a", "a"]}, "duplicate"),
        ({"ids": ["a"]}, "'ids'"),
        ({"ego": "nobody"}, "unknown vehicle id 'nobody'"),
        ({"length": np.zeros(2)}, "box size"),
        (
            {
                "valid": np.zeros((0, 0), bool),
                "x": np.zeros((0, 0)),
                "y": np.zeros((0, 0)),
                "heading": np.zeros((0, 0)),
                "speed": np.zeros((0, 0)),
                "length": np.zeros((0, 0)),
                "width": np.zeros((0, 0)),
            },
            "empty",
        ),
    ],
)
def test_create_rejects_bad_fields(change, message):
    kwargs = arrays()
    kwargs.update(change)
    with pytest.raises(LogFormatError, match=message):
        DrivingLog.create(**kwargs, source="mylog.csv")


def test_errors_name_the_source_and_location():
    kwargs = arrays()
    kwargs["speed"] = kwargs["speed"].copy()
    kwargs["speed"][3, 1] = np.nan
    with pytest.raises(
        LogFormatError, match=r"mylog\.csv, field 'speed'.*step 3, vehicle column 1"
    ):
        DrivingLog.create(**kwargs, source="mylog.csv")


def test_ego_never_valid_is_rejected():
    kwargs = arrays()
    kwargs["valid"] = kwargs["valid"].copy()
    kwargs["valid"][:, 1] = False
    with pytest.raises(LogFormatError, match="never valid"):
        DrivingLog.create(**kwargs, ids=["a", "b"], ego="b")


def test_invalid_slots_get_finite_placeholders():
    kwargs = arrays()
    kwargs["valid"] = kwargs["valid"].copy()
    kwargs["valid"][:2, 0] = False
    kwargs["x"] = kwargs["x"].copy()
    kwargs["x"][:2, 0] = np.nan  # NaN where invalid is allowed on input...
    log = DrivingLog.create(**kwargs)
    assert np.all(np.isfinite(log.x)) and log.x[0, 0] == 0.0  # ...and never stored
    assert log.x.dtype == np.float64 and log.heading.dtype == np.float32


def test_heading_is_wrapped():
    kwargs = arrays()
    kwargs["heading"] = np.full((6, 2), 3 * np.pi / 2)
    log = DrivingLog.create(**kwargs)
    np.testing.assert_allclose(log.heading, -np.pi / 2, atol=1e-6)


def test_save_load_round_trip(tmp_path):
    road = RoadGeometry(
        centerline=np.array([[[0.0, 0.0], [100.0, 0.0]]]),
        point_valid=np.ones((1, 2), bool),
        width=np.array([3.5]),
        lane_ids=np.array(["lane0"]),
    )
    log = DrivingLog.create(
        **arrays(), ids=["a", "b"], ego="b", metadata={"source": "test"}, road=road
    )
    path = log.save(tmp_path / "log.npz")
    loaded = DrivingLog.load(path)
    for name in ("x", "y", "heading", "speed", "length", "width", "valid", "ids"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(log, name))
        assert getattr(loaded, name).dtype == getattr(log, name).dtype
    assert loaded.ego == 1 and loaded.dt == log.dt and loaded.metadata == {"source": "test"}
    np.testing.assert_array_equal(loaded.road.centerline, road.centerline)
    assert sorted(os.listdir(tmp_path)) == ["log.npz"], "no temp files left behind"


def test_save_is_atomic_when_writing_fails(tmp_path, monkeypatch):
    log = straight_log()
    target = log.save(tmp_path / "log.npz")
    original = target.read_bytes()

    def explode(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", explode)
    with pytest.raises(OSError, match="disk full"):
        straight_log(num_steps=10).save(target)
    assert target.read_bytes() == original
    assert sorted(os.listdir(tmp_path)) == ["log.npz"]


def test_load_errors_name_the_file(tmp_path):
    with pytest.raises(LogFormatError, match="no such file"):
        load_log(tmp_path / "missing.npz")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file")
    with pytest.raises(LogFormatError, match=r"garbage\.npz.*not a readable"):
        load_log(garbage)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.zeros(3))
    with pytest.raises(LogFormatError, match="format_version"):
        load_log(foreign)
    path = straight_log().save(tmp_path / "old.npz")
    data = dict(np.load(path))
    data["format_version"] = np.int64(99)
    np.savez(path, **data)
    with pytest.raises(LogFormatError, match="version 1"):
        load_log(path)
    del data["speed"]
    data["format_version"] = np.int64(1)
    np.savez(path, **data)
    with pytest.raises(LogFormatError, match="field 'speed'.*missing"):
        load_log(path)


def test_demonstrations_make_any_vehicle_the_ego():
    log = straight_log(num_steps=20, num_vehicles=3)
    demos = to_demonstrations(log, ego="all")
    assert demos.num_episodes == 3
    for e in range(3):
        np.testing.assert_array_equal(demos.responsive[e, :, 0], log.x[:, e])
        # the ego's own column is hidden, everyone else replayed as logged
        gathered = demos.gather_unresponsive(np.array([e]), np.array([7]))
        expected_valid = np.ones(3, bool)
        expected_valid[e] = False
        np.testing.assert_array_equal(gathered["valid"][0], expected_valid)
        np.testing.assert_array_equal(gathered["x"][0], log.x[7])
    assert demos.unresponsive["x"].shape == (1, 20, 3), "episodes share the log's arrays"


def test_presence_intervals_and_windows():
    kwargs = arrays(num_steps=30, num_vehicles=2)
    valid = kwargs["valid"].copy()
    valid[10:14, 0] = False  # vehicle 0 leaves and comes back
    kwargs["valid"] = valid
    log = DrivingLog.create(**kwargs)
    assert log.presence_intervals(0) == [(0, 10), (14, 30)]
    demos = to_demonstrations(log, ego=0)
    assert demos.lengths.tolist() == [10, 16]
    assert demos.episode_info["start_step"].tolist() == [0, 14]
    windows = to_demonstrations(log, ego=0, window=8)
    assert windows.lengths.tolist() == [8, 2, 8, 8]
    overlapping = to_demonstrations(log, ego=1, window=10, stride=5)
    assert overlapping.episode_info["start_step"].tolist() == [0, 5, 10, 15, 20, 25]


def test_demonstrations_reject_unusable_egos(tmp_path):
    log = straight_log(num_steps=1, num_vehicles=2)
    with pytest.raises(ConfigError, match="one-step log"):
        to_demonstrations(log)
    with pytest.raises(ConfigError, match="unknown vehicle id 'zed'"):
        to_demonstrations(straight_log(), ego="zed")
    with pytest.raises(ConfigError, match="empty"):
        to_demonstrations([])
    fast = straight_log(dt=0.05)
    with pytest.raises(ConfigError, match="different dt"):
        to_demonstrations([straight_log(), fast])


def test_several_logs_pad_to_a_common_shape(tmp_path):
    small, big = (
        straight_log(num_steps=10, num_vehicles=2),
        straight_log(num_steps=25, num_vehicles=4),
    )
    path = Path(big.save(tmp_path / "big.npz"))
    demos = to_demonstrations([small, path], ego="car1")
    assert demos.unresponsive["x"].shape == (2, 25, 4)
    assert not demos.unresponsive["valid"][0, :, 2:].any(), "padding vehicles are invalid"
    assert not demos.unresponsive["valid"][0, 10:].any(), "padding steps are invalid"
    assert demos.lengths.tolist() == [10, 25]


def test_slice_and_resample_keep_time():
    log = straight_log(num_steps=41)
    part = log.slice_steps(10, 30)
    assert part.num_steps == 20 and part.t0 == pytest.approx(1.0)
    coarse = log.resample(0.2)
    assert coarse.num_steps == 21
    np.testing.assert_allclose(coarse.x[:, 0], log.x[::2, 0])


# -- hostile and corrupt files (issue 15) ------------------------------------------------------


def _saved_members(log: DrivingLog, path: Path) -> dict[str, np.ndarray]:
    log.save(path)
    with np.load(path) as npz:
        return {key: npz[key] for key in npz.files}


def test_every_single_byte_corruption_of_a_saved_log_is_a_log_format_error(tmp_path):
    """Bad CRCs, broken deflate streams, bad headers: only LogFormatError escapes (before: raw
    BadZipFile, zlib.error, OSError, NotImplementedError from reading a member)."""
    path = straight_log(num_steps=6, num_vehicles=2).save(tmp_path / "good.npz")
    raw = path.read_bytes()
    rng = np.random.default_rng(0)
    positions = rng.choice(len(raw), size=min(400, len(raw)), replace=False)
    mutant = tmp_path / "mutant.npz"
    kinds = set()
    for position in positions:
        data = bytearray(raw)
        data[position] ^= 0xFF
        mutant.write_bytes(bytes(data))
        try:
            load_log(mutant)
        except LogFormatError as exc:
            assert str(mutant) in str(exc)
            kinds.add(str(exc).split("(")[-1].split(":")[0])
    assert len(kinds) > 1  # several kinds of damage were met, each named


@pytest.mark.parametrize(
    "change, field",
    [
        ({"format_version": np.array("x")}, "format_version"),
        ({"format_version": np.float64(1.5)}, "format_version"),
        ({"format_version": np.array([1, 1])}, "format_version"),
        ({"dt": np.array("abc")}, "dt"),
        ({"ego": np.array("abc")}, "ego"),
        ({"metadata": np.array("[1, 2]")}, "metadata"),
        ({"metadata": np.array("{" * 100_000)}, "metadata"),
        ({"valid": np.ones((6, 2), np.int8)}, "valid"),
        ({"x": np.zeros((5, 2))}, "x"),
        ({"ids": np.array([b"\xff", b"b"])}, ""),
    ],
)
def test_wrong_members_name_the_field(tmp_path, change, field):
    members = _saved_members(straight_log(num_steps=6, num_vehicles=2), tmp_path / "a.npz")
    members.update(change)
    path = tmp_path / "bad.npz"
    np.savez(path, **members)
    with pytest.raises(LogFormatError, match=re.escape(str(path))) as caught:
        load_log(path)
    assert field in str(caught.value)


def _write_member_header(zf: zipfile.ZipFile, key: str, shape: tuple[int, ...], descr: str) -> None:
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buffer, {"descr": descr, "fortran_order": False, "shape": shape}
    )
    buffer.write(b"\0" * 64)  # a little data; the header claims far more
    zf.writestr(f"{key}.npy", buffer.getvalue())


@pytest.mark.parametrize("key", ["x", "valid", "ids", "metadata"])
def test_a_header_claiming_a_huge_array_is_refused_before_allocation(tmp_path, key):
    """An 8 KB .npz whose member header claims 200000 x 200000 float64 (298 GiB): before, a
    MemoryError; now a LogFormatError naming the member and the limit, in milliseconds."""
    members = _saved_members(straight_log(num_steps=6, num_vehicles=2), tmp_path / "a.npz")
    path = tmp_path / "bomb.npz"
    with zipfile.ZipFile(path, "w") as zf:
        for name, array in members.items():
            if name == key:
                descr = {"ids": "<U100", "metadata": "<U10"}.get(name, members[name].dtype.str)
                _write_member_header(zf, name, (200_000, 200_000), descr)
            else:
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, array)
                zf.writestr(f"{name}.npy", buffer.getvalue())
    assert path.stat().st_size < 10_000
    with pytest.raises(LogFormatError, match=r"Limits\.max_|shape") as caught:
        load_log(path)
    assert key in str(caught.value) or "valid" in str(caught.value)


def test_limits_are_overridable_per_call(tmp_path):
    path = straight_log(num_steps=50, num_vehicles=3).save(tmp_path / "a.npz")
    with pytest.raises(LogFormatError, match=r"Limits\.max_steps=10"):
        load_log(path, limits=Limits(max_steps=10))
    with pytest.raises(LogFormatError, match=r"Limits\.max_abs_position=20"):
        load_log(path, limits=Limits(max_abs_position=20.0))
    assert load_log(path, limits=Limits(max_cells=150)).num_steps == 50
    with pytest.raises(ConfigError, match="max_steps"):
        Limits(max_steps=0)


@pytest.mark.parametrize(
    "change, field",
    [
        ({"dt": 1e300}, "dt"),
        ({"dt": 1e-300}, "dt"),
        ({"t0": 1e300}, "t0"),
        ({"x": np.full((6, 2), 1e300)}, "x"),
        ({"y": np.full((6, 2), -1e300)}, "y"),
        ({"speed": np.full((6, 2), 1e30, np.float32)}, "speed"),
        ({"length": np.full((6, 2), 1e30, np.float32)}, "length"),
        ({"heading": np.full((6, 2), 1e6, np.float32)}, "heading"),
        ({"heading": np.full((6, 2), 4.0, np.float32)}, "heading"),
    ],
)
def test_validate_applies_the_readers_limits(tmp_path, change, field):
    """validate() shares one set of limits with the readers (before: dt = 1e300 passed and a
    step returned reward -inf), and load() of such a file is refused the same way."""
    log = straight_log(num_steps=6, num_vehicles=2)
    bad = dataclasses.replace(log, **change)
    with pytest.raises(LogFormatError, match=rf"field '{field}'"):
        bad.validate("mem")
    members = _saved_members(log, tmp_path / "a.npz")
    members.update({k: np.asarray(v) for k, v in change.items()})
    path = tmp_path / "bad.npz"
    np.savez(path, **members)
    with pytest.raises(LogFormatError, match=rf"field '{field}'"):
        load_log(path)


def test_create_refuses_absurd_headings_before_wrapping():
    kwargs = arrays()
    kwargs["heading"] = np.full((6, 2), 1e7)
    with pytest.raises(LogFormatError, match=r"'heading'.*max_abs_heading"):
        DrivingLog.create(**kwargs, source="mem")
    kwargs["heading"] = np.full((6, 2), 7.0)  # an unwrapped but sane heading is wrapped
    assert np.all(np.abs(DrivingLog.create(**kwargs).heading) <= np.pi)


@pytest.mark.parametrize("bad", ["0\x00", "a\x00b"])
def test_ids_with_nul_are_refused_before_numpy_drops_them(bad):
    """NumPy text arrays drop trailing NULs, so '0\\x00' would silently become '0'."""
    with pytest.raises(LogFormatError, match="NUL"):
        DrivingLog.create(
            x=np.zeros((2, 2)), y=np.zeros((2, 2)), heading=np.zeros((2, 2)),
            speed=np.zeros((2, 2)), length=np.full(2, 4.0), width=np.full(2, 2.0),
            valid=np.ones((2, 2), bool),
            ids=[bad, "b"], dt=0.1,
        )  # fmt: skip


def test_packed_replay_is_the_block_behind_the_replay():
    import numpy as np

    from emdp_drive.core import Demonstrations
    from emdp_drive.log_replay import REPLAY_FIELDS, packed_replay, to_demonstrations
    from emdp_drive.synthetic import lane_change_log

    log = lane_change_log(seed=0, duration=3.0)
    demos = to_demonstrations(log, ego="all")
    block = packed_replay(demos)
    assert block is not None and block.shape[-1] == 8 and block.ndim == 4
    for channel, name in enumerate(REPLAY_FIELDS[:-1]):
        np.testing.assert_array_equal(block[..., channel], demos.unresponsive[name])
    np.testing.assert_allclose(block[..., 6], np.cos(demos.unresponsive["heading"]))
    # the block itself, not a copy, on a cache-line boundary: a 64-byte record is one line
    assert np.shares_memory(block, demos.unresponsive["x"])
    assert block.ctypes.data % 64 == 0 and block.flags.c_contiguous
    # a view of one field of some other float64 buffer is not taken for a packed block
    flat = np.zeros(4 * 3 * 8 + 3)
    stray = Demonstrations(
        responsive=np.zeros((1, 3, 1)),
        lengths=np.array([3]),
        unresponsive={"x": flat[3:].reshape(1, 3, 4, 8)[..., 0].transpose(0, 2, 1)},
    )
    assert packed_replay(stray) is None
    other = Demonstrations(
        responsive=np.zeros((1, 3, 1)),
        lengths=np.array([3]),
        unresponsive={"ball": np.zeros((1, 3, 2))},
    )
    assert packed_replay(other) is None
