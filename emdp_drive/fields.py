"""Named slots of the driving state buffers: one table read by the NumPy and the compiled code.

Every buffer whose last axis holds named quantities has its names here, in order, and a
module-level ``int`` per slot derived from them (numba reads module-level ints as compile-time
constants, so the compiled step indexes by name at no cost):

- the responsive ego state ``s_r`` ``[..., 4]`` (:data:`RESPONSIVE_FIELDS`: ``STATE_*``), also
  the expert's ``Demonstrations.responsive``;
- the packed replay ``[S, T, N, 8]`` of :func:`~emdp_drive.log_replay.packed_replay`
  (:data:`REPLAY_CHANNELS`: the float fields of :data:`REPLAY_FIELDS`, then cos and sin of the
  heading: ``REPLAY_*``);
- the compiled step's per-slot outputs: rewards ``[B, 3]`` (:data:`STEP_REWARDS`: ``REWARD_*``)
  and flags ``[B, 4]`` (:data:`STEP_FLAGS`: ``FLAG_*``).

A slot number written as a bare literal elsewhere in :mod:`emdp_drive.envs` or
:mod:`emdp_drive.core` for these buffers is a bug waiting for a reorder.
"""

from __future__ import annotations

__all__ = [
    "FLAG_COLLIDED",
    "FLAG_DIVERGED",
    "FLAG_TERMINATED",
    "FLAG_TRUNCATED",
    "REPLAY_CHANNELS",
    "REPLAY_COS",
    "REPLAY_FIELDS",
    "REPLAY_HEADING",
    "REPLAY_LENGTH",
    "REPLAY_SIN",
    "REPLAY_SIZE",
    "REPLAY_SPEED",
    "REPLAY_WIDTH",
    "REPLAY_X",
    "REPLAY_Y",
    "RESPONSIVE_FIELDS",
    "REWARD_LOG",
    "REWARD_PENALTY",
    "REWARD_PROXIMITY",
    "STATE_HEADING",
    "STATE_SPEED",
    "STATE_X",
    "STATE_Y",
    "STEP_FLAGS",
    "STEP_REWARDS",
]

RESPONSIVE_FIELDS = ("x", "y", "heading", "speed")
"""Components of the ego's responsive state ``s_r`` in a driving demonstration, in order:
position [m], heading [rad], speed [m/s]."""

STATE_X = RESPONSIVE_FIELDS.index("x")
STATE_Y = RESPONSIVE_FIELDS.index("y")
STATE_HEADING = RESPONSIVE_FIELDS.index("heading")
STATE_SPEED = RESPONSIVE_FIELDS.index("speed")

REPLAY_FIELDS = ("x", "y", "heading", "speed", "length", "width", "valid")
"""Arrays of the replayed part ``s_u`` of a driving demonstration (each ``[T, N]``): position
[m], heading [rad], speed [m/s], box length and width [m], and the valid mask."""

REPLAY_CHANNELS = (*(name for name in REPLAY_FIELDS if name != "valid"), "cos", "sin")
"""Channels of the packed replay ``[S, T, N, 8]`` float64: the float fields of
:data:`REPLAY_FIELDS` in their order, then cos and sin of the heading (the mask is a separate
bool array)."""

REPLAY_SIZE = len(REPLAY_CHANNELS)
"""The packed replay's channel count (8)."""
REPLAY_X = REPLAY_CHANNELS.index("x")
REPLAY_Y = REPLAY_CHANNELS.index("y")
REPLAY_HEADING = REPLAY_CHANNELS.index("heading")
REPLAY_SPEED = REPLAY_CHANNELS.index("speed")
REPLAY_LENGTH = REPLAY_CHANNELS.index("length")
REPLAY_WIDTH = REPLAY_CHANNELS.index("width")
REPLAY_COS = REPLAY_CHANNELS.index("cos")
REPLAY_SIN = REPLAY_CHANNELS.index("sin")

STEP_REWARDS = ("log", "proximity", "penalty")
"""Columns of the compiled step's rewards ``[B, 3]`` float64: the log distance (Eq. 5), the
proximity cost, the termination penalty (always 0 there: it is
``StitchedSim.termination_penalty``, applied after the step)."""

REWARD_LOG = STEP_REWARDS.index("log")
REWARD_PROXIMITY = STEP_REWARDS.index("proximity")
REWARD_PENALTY = STEP_REWARDS.index("penalty")

STEP_FLAGS = ("collided", "diverged", "truncated", "terminated")
"""Columns of the compiled step's flags ``[B, 4]`` bool: the ego's box overlaps a replayed
vehicle, it diverged from the expert, the log ended, a termination term fired."""

FLAG_COLLIDED = STEP_FLAGS.index("collided")
FLAG_DIVERGED = STEP_FLAGS.index("diverged")
FLAG_TRUNCATED = STEP_FLAGS.index("truncated")
FLAG_TERMINATED = STEP_FLAGS.index("terminated")
