"""The pieces the readers share: records into a log, the grid's shape and its repeated cells, and
the path checks of the two loaders."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive.driving_log import DrivingLog
from emdp_drive.errors import ConfigError, LogFormatError
from emdp_drive.limits import Limits
from emdp_drive.sources._dataset import first_repeat, frame_grid, grid_shape
from emdp_drive.sources._stream import records_to_log
from emdp_drive.sources.detect import load_log


def test_records_to_log_scatters_each_record_into_its_cell():
    step = np.array([0, 1, 1, 2])
    column = np.array([0, 0, 1, 1])
    valid = np.zeros((3, 2), bool)
    valid[step, column] = True
    log = records_to_log(
        "four.csv",
        step,
        column,
        valid,
        x=np.array([1.0, 2.0, 10.0, 11.0]),
        y=np.array([0.5, 0.5, -3.0, -3.0]),
        heading=np.array([0.0, 0.1, 3.0, 3.1]),
        speed=np.array([5.0, 6.0, 7.0, 8.0]),
        length=np.array([4.0, 4.0, 12.0, 12.0]),
        width=np.array([1.8, 1.8, 2.5, 2.5]),
        ids=["a", "b"],
        dt=0.1,
        ego="b",
    )
    assert isinstance(log, DrivingLog)
    np.testing.assert_array_equal(log.valid, valid)
    np.testing.assert_array_equal(log.x[valid], [1.0, 2.0, 10.0, 11.0])
    np.testing.assert_allclose(log.speed[valid], [5.0, 6.0, 7.0, 8.0])
    # empty cells hold the track's mean box (DrivingLog.create's placeholder)
    np.testing.assert_allclose(log.length[:, 1], 12.0)
    assert log.ego == 1 and list(log.ids) == ["a", "b"]


def test_records_to_log_names_the_file_in_its_errors():
    valid = np.ones((2, 1), bool)
    with pytest.raises(LogFormatError, match=r"bad\.csv.*'speed'.*non-finite"):
        records_to_log(
            "bad.csv",
            np.array([0, 1]),
            np.array([0, 0]),
            valid,
            x=np.zeros(2),
            y=np.zeros(2),
            heading=np.zeros(2),
            speed=np.array([1.0, np.nan]),
            length=np.ones(2),
            width=np.ones(2),
            dt=0.1,
        )


def _shape(step, limits, unit="step"):
    return grid_shape("t.csv", step, 3, limits, step_field="t", grid_field="t/id", unit=unit)


def _frames(step, limits):
    return frame_grid("t.csv", step, 3, limits, frame_field="frame", grid_field="frame/id")


def test_grid_shape_checks_the_limits_then_the_two_steps():
    step = np.array([0, 1, 2, 2])
    one_step = np.zeros(2, np.int64)
    assert _shape(step, Limits()) == (3, 3)
    with pytest.raises(LogFormatError, match=r"t\.csv.*'t'.*only one step; a log needs two"):
        _shape(one_step, Limits())
    # both wrong: the limits speak first here, the frame count first in frame_grid
    few = Limits(max_vehicles=2)
    with pytest.raises(LogFormatError, match="beyond Limits.max_vehicles"):
        _shape(one_step, few, unit="frame")
    with pytest.raises(LogFormatError, match="only one frame"):
        _frames(one_step, few)
    with pytest.raises(LogFormatError, match=r"max_vehicles.*; or read a window with frames="):
        _frames(step, few)


def test_first_repeat_is_the_first_record_in_file_order_that_repeats_a_cell():
    step = np.array([0, 1, 0, 1, 0])
    column = np.array([0, 0, 1, 0, 1])
    assert first_repeat(step, column, 2) == 3
    assert first_repeat(step[:3], column[:3], 2) is None


@pytest.mark.parametrize(
    ("load", "name"), [(DrivingLog.load, "DrivingLog.load"), (load_log, "load_log")]
)
def test_both_loaders_check_their_arguments_alike(tmp_path, load, name):
    with pytest.raises(ConfigError, match=rf"^{name}: expected a path, got int$"):
        load(3)
    with pytest.raises(ConfigError, match=rf"^{name}: 'limits' must be"):
        load(tmp_path / "x.npz", limits={})
    with pytest.raises(LogFormatError, match="no such file; record one"):
        load(tmp_path / "x.npz")
    with pytest.raises(LogFormatError, match="is a folder, not a log file"):
        load(tmp_path)
