"""The named slots of the state buffers (`emdp_drive.fields`) are the slots the data sits in."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from _logs import straight_log

from emdp_drive import fields
from emdp_drive.log_replay import REPLAY_FIELDS, RESPONSIVE_FIELDS, packed_replay, to_demonstrations


def _log():
    """A log whose every replayed field differs, so a swapped channel shows."""
    log = straight_log(num_steps=30, num_vehicles=3)
    rng = np.random.default_rng(0)
    shape = log.x.shape
    return replace(
        log,
        heading=rng.uniform(-3, 3, shape),
        speed=rng.uniform(5, 15, shape),
        length=np.broadcast_to([4.0, 4.5, 5.0], shape).copy(),
        width=np.broadcast_to([1.7, 1.8, 1.9], shape).copy(),
    )


def test_the_replay_table_follows_replay_fields():
    floats = tuple(name for name in REPLAY_FIELDS if name != "valid")
    assert fields.REPLAY_CHANNELS == (*floats, "cos", "sin")
    assert REPLAY_FIELDS is fields.REPLAY_FIELDS and RESPONSIVE_FIELDS is fields.RESPONSIVE_FIELDS
    for name in fields.REPLAY_CHANNELS:
        assert getattr(fields, f"REPLAY_{name.upper()}") == fields.REPLAY_CHANNELS.index(name)
    for name in RESPONSIVE_FIELDS:
        assert getattr(fields, f"STATE_{name.upper()}") == RESPONSIVE_FIELDS.index(name)
    for name, table in (("REWARD", fields.STEP_REWARDS), ("FLAG", fields.STEP_FLAGS)):
        slots = sorted(value for key, value in vars(fields).items() if key.startswith(f"{name}_"))
        assert slots == list(range(len(table)))


def test_packed_replay_channels_are_the_named_ones():
    log = _log()
    demos = to_demonstrations(log, ego=0)
    packed = packed_replay(demos)
    assert packed is not None and packed.shape[-1] == fields.REPLAY_SIZE
    steps, vehicles = log.x.shape
    for name in fields.REPLAY_CHANNELS[:-2]:
        channel = packed[..., fields.REPLAY_CHANNELS.index(name)]
        # the replay's arrays are views of the block's channels, and hold the log's values
        assert np.shares_memory(channel, demos.unresponsive[name])
        np.testing.assert_array_equal(channel, demos.unresponsive[name])
        np.testing.assert_array_equal(channel[0, :steps, :vehicles], getattr(log, name))
    heading = packed[..., fields.REPLAY_HEADING]
    np.testing.assert_array_equal(packed[..., fields.REPLAY_COS], np.cos(heading))
    np.testing.assert_array_equal(packed[..., fields.REPLAY_SIN], np.sin(heading))


def test_the_state_columns_are_the_experts():
    log = _log()
    demos = to_demonstrations(log, ego=1)
    length = int(demos.lengths[0])
    for name in RESPONSIVE_FIELDS:
        column = demos.responsive[0, :length, getattr(fields, f"STATE_{name.upper()}")]
        np.testing.assert_array_equal(column, getattr(log, name)[:length, 1])
