"""DrivingLog.agent_type: default, validation, and the optional ``.npz`` key."""

from __future__ import annotations

import numpy as np
import pytest
from _logs import straight_log

from emdp_drive.errors import LogFormatError
from emdp_drive.log_replay import AGENT_TYPES, DrivingLog, load_log


def _typed(kinds):
    log = straight_log(num_steps=10, num_vehicles=3)
    return DrivingLog.create(
        **{name: getattr(log, name) for name in ("x", "y", "heading", "speed", "length", "width")},
        valid=log.valid,
        ids=log.ids,
        dt=log.dt,
        agent_type=kinds,
    )


def test_default_is_vehicle_and_old_files_load(tmp_path):
    log = straight_log(num_steps=10, num_vehicles=3)
    assert list(log.agent_type) == ["vehicle"] * 3
    path = log.save(tmp_path / "old.npz")
    assert "agent_type" not in np.load(path).files  # all-vehicle logs keep the old layout
    assert list(load_log(path).agent_type) == ["vehicle"] * 3


def test_types_round_trip_and_survive_transforms(tmp_path):
    log = _typed(["vehicle", "pedestrian", "cyclist"])
    back = load_log(log.save(tmp_path / "typed.npz"))
    assert list(back.agent_type) == ["vehicle", "pedestrian", "cyclist"]
    assert list(log.slice_steps(2, 6).agent_type) == list(log.agent_type)
    assert list(log.resample(0.2).agent_type) == list(log.agent_type)
    assert set(AGENT_TYPES) == {"vehicle", "pedestrian", "cyclist", "other"}


def test_bad_types_raise_log_format_error():
    with pytest.raises(LogFormatError, match="unknown agent types.*'tank'"):
        _typed(["vehicle", "tank", "other"])
    with pytest.raises(LogFormatError, match="agent_type.*shape"):
        _typed(["vehicle"])
