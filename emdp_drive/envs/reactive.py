"""Reactive replay: replayed vehicles that brake for an intruding ego and then rejoin their log.

The pure eMDP (the paper's model, and the default) replays every other vehicle exactly as logged.
With ``DrivingTask(..., reactive=ReactiveReplay())`` a bounded set of at most ``max_agents``
vehicles per slot switches to IDM longitudinal control *along its own logged path* when the ego
is ahead of it in its lane and IDM's desired gap says it must brake (as Waymax's IDM sim agents
and nuPlan's reactive agents do); it returns to the log once it has caught up.

**Time warp along the log.** A reactive vehicle of column ``n`` keeps a fractional replay time
``u`` [steps, a column of the replay block] and a speed ``v`` [m/s]; its pose is the log's
pose of column ``n`` at ``u`` (x, y linear between the two logged steps around ``u``, heading
by the shorter arc, length and width of the earlier step), its speed is ``v``. Its lag behind
the slot's clock is ``tau = t - u`` >= 0 [steps]. Each step, with the ego's state at ``t``:

* *entry*: a replayed vehicle valid at ``t`` (not the ego's own column, not yet reactive)
  becomes reactive, at ``u = t`` with its logged speed, when the ego's centre is ahead of it
  along its heading, within ``lookahead`` [m] (bumper to bumper) and laterally within half
  the two widths plus ``lateral_margin`` [m], the bumper gap ``s`` is below IDM's desired
  gap ``s* = min_gap + max(0, v T + v dv / (2 sqrt(a b)))`` (``dv`` = its speed minus the ego's
  speed along its heading) *and* ``s`` is at least ``intrusion`` [m] smaller than the gap to
  the logged ego at t (inf when the logged ego is not ahead of it in its lane): a vehicle
  reacts to what the ego does differently from the log, not to IDM disagreeing with the
  logged driver (so expert replay stays pure replay). Candidates fill free places in column order; a slot's set is full
  at ``max_agents`` (the rest stay pure replay);
* *IDM*: ``acc = a (1 - (v / v0)^delta) - a (s* / s)^2`` (the second term only while the ego
  is ahead as above; ``s`` and ``v0`` floored at 0.1), clipped to ``[-max_decel, a]``, where
  the desired speed ``v0`` is the log's speed at ``u`` (so it keeps following the log) plus
  ``catch_up_speed`` while it lags (``tau > 0``), so it catches up when clear;
  ``v' = max(v + acc dt, 0)``;
* *along the path*: ``u`` advances by the distance ``(v + v') dt / 2`` along the logged
  polyline of column ``n``, never past ``t + 1`` (a vehicle is never ahead of its log) and so
  never before where it entered (``u`` only grows: it cannot go before its first valid step
  nor before the slot's window);
* *exit*: when ``u`` reaches ``t + 1`` it is pure replay again (the exact logged pose and speed)
  and leaves the set; when its logged track ends before it gets there (the next logged step is
  invalid) it leaves the set too (it vanishes where the log has it vanish).

Every consumer reads the displaced poses: the observation (K nearest, leader bands), the
collision and proximity terms, user features (``FeatureInputs.others``), ``sim.unresponsive``
and so the episode's ``info``. Only the ego is a leader of a reactive vehicle: a reactive
vehicle lags behind its own logged pose, so its logged leader is never nearer than in the log;
reactive vehicles do not react to each other.

Both backends implement it: :func:`advance` and :func:`overlay` here (NumPy, vectorised over
``[B, N]`` and ``[B, M]``), and the compiled kernels :func:`update_slot` and
:func:`overlay_slot` that ``_fused.fused_step`` calls per slot; the tests hold them equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import IntEnum
from typing import Any

import numpy as np

from ..core import StitchedSim
from ..errors import ConfigError
from ..fields import (
    REPLAY_COS,
    REPLAY_HEADING,
    REPLAY_LENGTH,
    REPLAY_SIN,
    REPLAY_SIZE,
    REPLAY_SPEED,
    REPLAY_WIDTH,
    REPLAY_X,
    REPLAY_Y,
    STATE_HEADING,
    STATE_SPEED,
    STATE_X,
    STATE_Y,
)

try:
    import numba

    _AVAILABLE = True
except ImportError:  # pragma: no cover - exercised only on machines without numba
    numba = None
    _AVAILABLE = False

__all__ = ["RParam", "ReactiveReplay", "ReactiveSim", "ReactiveState", "advance", "overlay"]

# the work space [B, M, 10] of a place: its pose in the replay's channels (fields.REPLAY_*),
# then whether it was taken before this step and its new speed [m/s]
_WORK_TAKEN = REPLAY_SIZE
_WORK_SPEED = REPLAY_SIZE + 1
_WORK_SIZE = REPLAY_SIZE + 2
_INTERPOLATED = (REPLAY_X, REPLAY_Y, REPLAY_SPEED)
"""The pose channels interpolated linearly between two logged steps (heading: on the circle)."""


@dataclass(frozen=True, slots=True)
class ReactiveReplay:
    """Reactive replay's settings (the module docstring has the model). IDM in its usual form
    (Treiber, Hennecke and Helbing 2000); the default values are ours, in the range IDM is
    commonly run with for cars (not taken from Waymax or nuPlan); pass others as needed.

    Attributes:
        max_agents: M, the most reactive vehicles per slot at once (memory ``[B, M]``).
        min_gap: IDM's jam distance s0 [m].
        time_headway: IDM's desired time headway T [s].
        max_accel: IDM's acceleration a [m/s^2] (also the most it accelerates when catching up).
        comfort_decel: IDM's comfortable deceleration b [m/s^2] (> 0).
        max_decel: the hardest braking [m/s^2] (> 0; IDM's output is clipped to -max_decel).
        delta: IDM's acceleration exponent (> 0).
        lateral_margin: how far beyond half the two widths [m] the ego's centre may be to its
            side and still count as in its lane (>= 0).
        lookahead: how far ahead [m] (bumper to bumper) the ego is reacted to (> 0).
        catch_up_speed: how much faster than its log [m/s] a lagging vehicle wants to drive
            while nothing blocks it (> 0, or it never rejoins its log).
        intrusion: how much closer [m] than the logged ego the ego must be for a vehicle to
            start reacting (>= 0).
    """

    max_agents: int = 8
    min_gap: float = 2.0
    time_headway: float = 1.5
    max_accel: float = 1.5
    comfort_decel: float = 2.0
    max_decel: float = 8.0
    delta: float = 4.0
    lateral_margin: float = 0.3
    lookahead: float = 200.0
    catch_up_speed: float = 2.0
    intrusion: float = 1.0

    def __post_init__(self) -> None:
        if (
            isinstance(self.max_agents, bool)
            or not isinstance(self.max_agents, int | np.integer)
            or not 1 <= int(self.max_agents) <= 256
        ):
            raise ConfigError(
                f"ReactiveReplay: 'max_agents' must be an int in 1..256, got {self.max_agents!r}"
            )
        positive: tuple[str, ...] = (
            "time_headway",
            "max_accel",
            "comfort_decel",
            "max_decel",
            "delta",
        )
        positive += ("lookahead", "catch_up_speed")
        for item in fields(self):
            if item.name == "max_agents":
                continue
            value = getattr(self, item.name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.number):
                raise ConfigError(f"ReactiveReplay: {item.name!r} must be a number, got {value!r}")
            if not math.isfinite(float(value)):
                raise ConfigError(
                    f"ReactiveReplay: {item.name!r} must be finite, got {value!r}; pass a "
                    f"finite value (default {item.default})"
                )
            if item.name in positive and float(value) <= 0:
                raise ConfigError(
                    f"ReactiveReplay: {item.name!r} must be > 0, got {value!r} "
                    f"(default {item.default})"
                )
            if item.name not in positive and float(value) < 0:
                raise ConfigError(
                    f"ReactiveReplay: {item.name!r} must be >= 0, got {value!r} "
                    f"(default {item.default})"
                )

    def packed(self, dt: float) -> np.ndarray:
        """The float64 parameter vector of the kernels (:class:`RParam` slots) for log step
        ``dt`` [s]."""
        out = np.zeros(len(RParam))
        out[RParam.ON] = 1.0
        out[RParam.MIN_GAP] = self.min_gap
        out[RParam.HEADWAY] = self.time_headway
        out[RParam.ACCEL] = self.max_accel
        out[RParam.COMFORT] = self.comfort_decel
        out[RParam.MAX_DECEL] = self.max_decel
        out[RParam.DELTA] = self.delta
        out[RParam.MARGIN] = self.lateral_margin
        out[RParam.LOOKAHEAD] = self.lookahead
        out[RParam.CATCH_UP] = self.catch_up_speed
        out[RParam.DT] = dt
        out[RParam.INTRUSION] = self.intrusion
        return out


class RParam(IntEnum):
    """Slots of the float64 reactive-parameter vector (:meth:`ReactiveReplay.packed`)."""

    ON = 0  # 1: reactive replay on (0: the stub of a task without it)
    MIN_GAP = 1
    HEADWAY = 2
    ACCEL = 3
    COMFORT = 4
    MAX_DECEL = 5
    DELTA = 6
    MARGIN = 7
    LOOKAHEAD = 8
    CATCH_UP = 9
    DT = 10
    INTRUSION = 11


_TWO_PI = 2.0 * math.pi
_FLOOR = 0.1  # [m] and [m/s]: the smallest gap and desired speed IDM divides by
_BACK = 1e-9  # [steps]: within this of t + 1 a vehicle is back on its log


@dataclass(frozen=True, slots=True)
class ReactiveState:
    """The reactive vehicles of B slots, M places each (written in place by both backends).

    Attributes:
        column: ``[B, M]`` int64 replay column of each place, -1 when free.
        time: ``[B, M]`` float64 its replay time u [steps, a column of the replay block].
        speed: ``[B, M]`` float64 its speed v [m/s].
        work: ``[B, M, 10]`` float64 the compiled kernels' work space (poses at t...).
    """

    column: np.ndarray
    time: np.ndarray
    speed: np.ndarray
    work: np.ndarray

    @classmethod
    def empty(cls, num_slots: int, max_agents: int) -> ReactiveState:
        shape = (num_slots, max_agents)
        return cls(
            np.full(shape, -1, np.int64),
            np.zeros(shape),
            np.zeros(shape),
            np.zeros(shape + (_WORK_SIZE,)),
        )

    def clear(self, mask: np.ndarray) -> None:
        """Free every place of the slots in ``mask`` [B] bool (a reset)."""
        self.column[mask] = -1
        self.time[mask] = 0.0
        self.speed[mask] = 0.0

    def lag(self, block_column: np.ndarray) -> np.ndarray:
        """``[B, M]`` tau = t - u [steps] for the slots' current replay columns ``[B]`` (0 for
        free places)."""
        return np.where(self.column >= 0, block_column[:, None] - self.time, 0.0)


# -- the model, one slot (compiled; the NumPy functions below are the same arithmetic) ---------


def _wrap(angle: float) -> float:
    """Angle [rad] into [-pi, pi) (``_fused._wrap``)."""
    return angle - _TWO_PI * math.floor((angle + math.pi) / _TWO_PI)


def _gap(lx, ly, lc, ls, lv, ll, lw, ox, oy, oc, os_, ol, ow, v, margin, lookahead):
    """(bumper gap [m], closing speed [m/s]) from a vehicle at (ox, oy) [m] with heading cos/sin
    (oc, os_), box ol x ow [m] and speed v [m/s] to a leader at (lx, ly) [m] with heading
    cos/sin (lc, ls), speed lv [m/s] and box ll x lw [m]; gap inf unless the leader's centre
    is ahead of it in its lane (lateral margin ``margin``) within ``lookahead`` [m]."""
    dx, dy = lx - ox, ly - oy
    along = dx * oc + dy * os_
    lateral = -dx * os_ + dy * oc
    gap = along - 0.5 * (ol + ll)
    closing = v - lv * (lc * oc + ls * os_)
    if along > 0 and gap < lookahead and abs(lateral) < 0.5 * (ow + lw) + margin:
        return gap, closing
    return math.inf, closing


def _desired_gap(v, closing, rp):
    """IDM's s* [m] at speed v [m/s] closing at ``closing`` [m/s]."""
    root = 2.0 * math.sqrt(rp[RParam.ACCEL] * rp[RParam.COMFORT])
    return rp[RParam.MIN_GAP] + max(0.0, v * rp[RParam.HEADWAY] + v * closing / root)


def _pose(replay, row, k, f, n, out, b, m):
    """Column n's pose at replay time k + f into ``out[b, m, :8]``, in the replay's channels
    (x, y, heading, logged speed, length, width, cos, sin)."""
    for c in range(REPLAY_SIZE):
        out[b, m, c] = replay[row, k, n, c]
    if f > 0:
        for c in _INTERPOLATED:
            out[b, m, c] = replay[row, k, n, c] + f * (
                replay[row, k + 1, n, c] - replay[row, k, n, c]
            )
        h0 = replay[row, k, n, REPLAY_HEADING]
        h = _wrap(h0 + f * _wrap(replay[row, k + 1, n, REPLAY_HEADING] - h0))
        out[b, m, REPLAY_HEADING] = h
        out[b, m, REPLAY_COS] = math.cos(h)
        out[b, m, REPLAY_SIN] = math.sin(h)


def update_slot(b, x, y, heading, speed, ex, ey, ego_length, ego_width, replay, replay_valid,
                row, col, own, rp, column, time, speeds, scratch):  # fmt: skip
    """Slot b's reactive step from replay column ``col`` (its clock t) to ``col + 1`` (module
    docstring), with the ego at (x, y) [m], ``heading`` [rad], ``speed`` [m/s], box
    ego_length x ego_width [m] at t and the logged ego at (ex, ey) [m]; in place in
    ``column``/``time``/``speeds`` [B, M]; ``scratch`` [B, M, 10] is work space (the poses at t,
    whether a place was taken before this step, the new speed)."""
    places = column.shape[1]
    cos_e, sin_e = math.cos(heading), math.sin(heading)
    margin, lookahead = rp[RParam.MARGIN], rp[RParam.LOOKAHEAD]
    intrusion = rp[RParam.INTRUSION]
    free = 0
    for m in range(places):  # every reactive vehicle's pose at t
        n = column[b, m]
        scratch[b, m, _WORK_TAKEN] = 0.0
        if n < 0:
            free += 1
            continue
        k = np.int64(math.floor(time[b, m]))
        _pose(replay, row, k, time[b, m] - k, n, scratch, b, m)
        scratch[b, m, _WORK_TAKEN] = 1.0
    if free > 0:  # entry, in column order; the leaders are the ego and the reactive vehicles
        for n in range(replay.shape[2]):
            if n == own or not replay_valid[row, col, n]:
                continue
            member = False
            for m in range(places):
                member |= column[b, m] == n
            if member:
                continue
            ox, oy = replay[row, col, n, REPLAY_X], replay[row, col, n, REPLAY_Y]
            oc, os_, v = (
                replay[row, col, n, REPLAY_COS],
                replay[row, col, n, REPLAY_SIN],
                replay[row, col, n, REPLAY_SPEED],
            )
            ol, ow = replay[row, col, n, REPLAY_LENGTH], replay[row, col, n, REPLAY_WIDTH]
            best, closing = _gap(
                x, y, cos_e, sin_e, speed, ego_length, ego_width, ox, oy, oc, os_, ol, ow, v,
                margin, lookahead,
            )  # fmt: skip
            logged, _ = _gap(
                ex, ey, cos_e, sin_e, speed, ego_length, ego_width, ox, oy, oc, os_, ol, ow, v,
                margin, lookahead,
            )  # fmt: skip
            for m in range(places):
                if scratch[b, m, _WORK_TAKEN] < 0.5:
                    continue
                gap, close = _gap(
                    scratch[b, m, REPLAY_X], scratch[b, m, REPLAY_Y], scratch[b, m, REPLAY_COS],
                    scratch[b, m, REPLAY_SIN], speeds[b, m], scratch[b, m, REPLAY_LENGTH],
                    scratch[b, m, REPLAY_WIDTH], ox, oy, oc, os_, ol, ow,
                    v, margin, lookahead,
                )  # fmt: skip
                if gap < best:
                    r = column[b, m]
                    best, closing, logged = gap, close, math.inf
                    if replay_valid[row, col, r]:
                        logged, _ = _gap(
                            replay[row, col, r, REPLAY_X], replay[row, col, r, REPLAY_Y],
                            0.0, 0.0, 0.0, replay[row, col, r, REPLAY_LENGTH],
                            replay[row, col, r, REPLAY_WIDTH], ox, oy, oc, os_, ol,
                            ow, v, margin, lookahead,
                        )  # fmt: skip
            if best < logged - intrusion and best < _desired_gap(v, closing, rp):
                for m in range(places):
                    if column[b, m] < 0:
                        column[b, m] = n
                        time[b, m] = col
                        speeds[b, m] = v
                        for c in range(8):
                            scratch[b, m, c] = replay[row, col, n, c]
                        break
                free -= 1
                if free == 0:
                    break
    accel, max_decel, delta = rp[RParam.ACCEL], rp[RParam.MAX_DECEL], rp[RParam.DELTA]
    dt = rp[RParam.DT]
    for m in range(places):  # IDM on the nearest leader ahead: the ego or a reactive vehicle
        n = column[b, m]
        if n < 0:
            continue
        ox, oy, oc, os_ = (
            scratch[b, m, REPLAY_X],
            scratch[b, m, REPLAY_Y],
            scratch[b, m, REPLAY_COS],
            scratch[b, m, REPLAY_SIN],
        )
        ol, ow, v = scratch[b, m, REPLAY_LENGTH], scratch[b, m, REPLAY_WIDTH], speeds[b, m]
        gap, closing = _gap(
            x, y, cos_e, sin_e, speed, ego_length, ego_width, ox, oy, oc, os_, ol, ow, v,
            margin, lookahead,
        )  # fmt: skip
        for other in range(places):
            if other == m or column[b, other] < 0:
                continue
            g, c = _gap(
                scratch[b, other, REPLAY_X], scratch[b, other, REPLAY_Y],
                scratch[b, other, REPLAY_COS], scratch[b, other, REPLAY_SIN], speeds[b, other],
                scratch[b, other, REPLAY_LENGTH], scratch[b, other, REPLAY_WIDTH], ox, oy, oc,
                os_, ol, ow, v, margin, lookahead,
            )  # fmt: skip
            if g < gap:
                gap, closing = g, c
        wanted = scratch[b, m, REPLAY_SPEED] + (
            rp[RParam.CATCH_UP] if col - time[b, m] > _BACK else 0.0
        )
        acc = accel * (1.0 - (v / max(wanted, _FLOOR)) ** delta)
        if gap < math.inf:
            ratio = _desired_gap(v, closing, rp) / max(gap, _FLOOR)
            acc -= accel * ratio * ratio
        acc = min(max(acc, -max_decel), accel)
        scratch[b, m, _WORK_SPEED] = max(v + acc * dt, 0.0)
    target = col + 1.0
    for m in range(places):  # along the logged path, never past t + 1
        n = column[b, m]
        if n < 0:
            continue
        u, v_new = time[b, m], scratch[b, m, _WORK_SPEED]
        d = 0.5 * (speeds[b, m] + v_new) * dt
        dropped = False
        while d > 0 and u < target:
            k = np.int64(math.floor(u))
            f = u - k
            if not replay_valid[row, k + 1, n]:
                dropped = True
                break
            seg = math.hypot(
                replay[row, k + 1, n, REPLAY_X] - replay[row, k, n, REPLAY_X],
                replay[row, k + 1, n, REPLAY_Y] - replay[row, k, n, REPLAY_Y],
            )
            rest = (1.0 - f) * seg
            if d >= rest:
                d -= rest
                u = k + 1.0
            else:
                u = u + d / seg
                d = 0.0
        if dropped or u >= target - _BACK:
            column[b, m] = -1
            time[b, m] = 0.0
            speeds[b, m] = 0.0
        else:
            time[b, m] = u
            speeds[b, m] = v_new


def overlay_slot(b, w, replay, replay_valid, row, col, column, time, speeds, scratch, out,
                 out_valid):  # fmt: skip
    """Whether slot b has reactive vehicles; then ``out[w, 0]`` / ``out_valid[w, 0]`` [N, 8] /
    [N] hold replay row (row, col) with theirs at their displaced poses (the compiled scan then
    reads this row instead of the log's); ``scratch`` [B, M, 10] is work space."""
    places = column.shape[1]
    count = 0
    for m in range(places):
        count += column[b, m] >= 0
    if count == 0:
        return False
    for n in range(replay.shape[2]):
        out_valid[w, 0, n] = replay_valid[row, col, n]
        for f in range(REPLAY_SIZE):
            out[w, 0, n, f] = replay[row, col, n, f]
    for m in range(places):
        n = column[b, m]
        if n < 0:
            continue
        k = np.int64(math.floor(time[b, m]))
        _pose(replay, row, k, time[b, m] - k, n, scratch, b, m)
        for f in range(REPLAY_SIZE):
            out[w, 0, n, f] = scratch[b, m, f]
        out[w, 0, n, REPLAY_SPEED] = speeds[b, m]
        out_valid[w, 0, n] = True
    return True


if _AVAILABLE:
    _jit = {"cache": True, "error_model": "numpy"}
    _wrap = numba.njit(inline="always", **_jit)(_wrap)
    _gap = numba.njit(inline="always", **_jit)(_gap)
    _desired_gap = numba.njit(inline="always", **_jit)(_desired_gap)
    _pose = numba.njit(inline="always", **_jit)(_pose)
    # no reference counting: they allocate nothing and run per slot (_fused's ``_hot``)
    update_slot = numba.njit(_nrt=False, **_jit)(update_slot)
    overlay_slot = numba.njit(_nrt=False, **_jit)(overlay_slot)


# -- NumPy: the same model vectorised over slots and vehicles ------------------------------------


def _wrap_np(angle: np.ndarray) -> np.ndarray:
    return angle - _TWO_PI * np.floor((angle + math.pi) / _TWO_PI)


def _gap_np(leader, vehicle, v, rp):
    """:func:`_gap` broadcast: ``leader`` and ``vehicle`` are (x, y, cos, sin, length, width)
    tuples of arrays (the leader's also its speed, 7th), ``v`` the vehicles' speeds [m/s]."""
    lx, ly, lc, ls, ll, lw, lv = leader
    ox, oy, oc, os_, ol, ow = vehicle
    dx, dy = lx - ox, ly - oy
    along = dx * oc + dy * os_
    lateral = -dx * os_ + dy * oc
    gap = along - 0.5 * (ol + ll)
    closing = v - lv * (lc * oc + ls * os_)
    band = 0.5 * (ow + lw) + rp[RParam.MARGIN]
    ahead = (along > 0) & (gap < rp[RParam.LOOKAHEAD]) & (np.abs(lateral) < band)
    return np.where(ahead, gap, np.inf), closing


def _desired_gap_np(v, closing, rp):
    root = 2.0 * math.sqrt(rp[RParam.ACCEL] * rp[RParam.COMFORT])
    return rp[RParam.MIN_GAP] + np.maximum(0.0, v * rp[RParam.HEADWAY] + v * closing / root)


def _pose_np(replay, rows, k, f, n):
    """:func:`_pose` over ``[B, M]`` (rows ``[B, 1]``, k, f, n ``[B, M]``): ``[B, M, 8]``."""
    r0 = replay[rows, k, n]
    r1 = replay[rows, np.minimum(k + 1, replay.shape[1] - 1), n]
    out = r0.copy()
    frac = f > 0
    for c in _INTERPOLATED:
        out[..., c] = np.where(frac, r0[..., c] + f * (r1[..., c] - r0[..., c]), r0[..., c])
    h0, h1 = r0[..., REPLAY_HEADING], r1[..., REPLAY_HEADING]
    heading = _wrap_np(h0 + f * _wrap_np(h1 - h0))
    out[..., REPLAY_HEADING] = np.where(frac, heading, h0)
    out[..., REPLAY_COS] = np.where(frac, np.cos(heading), r0[..., REPLAY_COS])
    out[..., REPLAY_SIN] = np.where(frac, np.sin(heading), r0[..., REPLAY_SIN])
    return out


def _shape(pose: np.ndarray) -> tuple[np.ndarray, ...]:
    """(x, y, cos, sin, length, width) of poses ``[..., 8]`` in the replay's channels."""
    channels = (REPLAY_X, REPLAY_Y, REPLAY_COS, REPLAY_SIN, REPLAY_LENGTH, REPLAY_WIDTH)
    return tuple(pose[..., c] for c in channels)


def _nearest(gap: np.ndarray, closing: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(gap, closing, index) of the nearest leader along the last axis (the first of equals)."""
    index = np.argmin(gap, axis=-1)[..., None]
    return (
        np.take_along_axis(gap, index, -1)[..., 0],
        np.take_along_axis(closing, index, -1)[..., 0],
        index[..., 0],
    )


def advance(
    state: ReactiveState,
    rp: np.ndarray,
    replay: np.ndarray,
    replay_valid: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    own: np.ndarray,
    ego: np.ndarray,
    expert: np.ndarray,
    ego_size: np.ndarray,
    active: np.ndarray,
) -> None:
    """:func:`update_slot` for every active slot at once: B slots at replay (rows [B], cols [B])
    (their clock t), egos ``ego`` [B, 4] (the logged ones ``expert`` [B, 4]) of size
    ``ego_size`` [B, 2] at t, own columns ``own`` [B] (-1: none), ``active`` [B] bool; the
    packed replay [S, T, N, 8] and its mask [S, T, N]."""
    batch, places = state.column.shape
    num = replay.shape[2]
    slot = np.arange(batch)
    row2 = rows[:, None]
    existed = state.column >= 0
    n_old = np.where(existed, state.column, 0)
    k = np.floor(state.time).astype(np.int64)
    pose = _pose_np(replay, row2, k, state.time - k, n_old)  # [B, M, 8] at t
    # the leaders (ego, then the places): (x, y, cos, sin, length, width, speed) [B, 1 + M]
    cos_e, sin_e = np.cos(ego[:, STATE_HEADING]), np.sin(ego[:, STATE_HEADING])
    ego_x, ego_y, ego_speed = ego[:, STATE_X], ego[:, STATE_Y], ego[:, STATE_SPEED]
    ego_shape = (ego_x, ego_y, cos_e, sin_e, ego_size[:, 0], ego_size[:, 1], ego_speed)

    def leaders(poses: np.ndarray, taken: np.ndarray) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        own_shape = (*_shape(poses), state.speed)
        out = tuple(
            np.concatenate([e[:, None], p], axis=1)
            for e, p in zip(ego_shape, own_shape, strict=True)
        )
        return out, np.concatenate([np.ones((batch, 1), bool), taken], axis=1)

    # entry: the log's vehicles at t whose nearest leader intrudes and makes them brake
    record = replay[rows, cols]  # [B, N, 8]
    valid = replay_valid[rows, cols] & active[:, None]
    valid[slot[own >= 0], own[own >= 0]] = False
    member = np.zeros((batch, num), bool)
    member[np.nonzero(existed)[0], state.column[existed]] = True
    v_log = record[..., REPLAY_SPEED]
    lead, available = leaders(pose, existed)
    vehicle = tuple(c[:, :, None] for c in _shape(record))
    gap, closing = _gap_np(tuple(c[:, None, :] for c in lead), vehicle, v_log[..., None], rp)
    gap = np.where(available[:, None, :], gap, np.inf)
    best, best_closing, index = _nearest(gap, closing)  # [B, N]
    # the leaders' logged poses at t: the logged ego, the places' own log (inf when not there)
    own_log = record[slot[:, None], n_old]  # [B, M, 8]
    logged_x = np.concatenate([expert[:, STATE_X, None], own_log[..., REPLAY_X]], axis=1)
    logged_y = np.concatenate([expert[:, STATE_Y, None], own_log[..., REPLAY_Y]], axis=1)
    logged_there = np.concatenate(
        [np.ones((batch, 1), bool), replay_valid[row2, cols[:, None], n_old]], axis=1
    )
    zeros = np.zeros_like(logged_x)
    logged_length = np.concatenate([ego_size[:, :1], own_log[..., REPLAY_LENGTH]], axis=1)
    logged_width = np.concatenate([ego_size[:, 1:2], own_log[..., REPLAY_WIDTH]], axis=1)
    logged_lead = (logged_x, logged_y, zeros, zeros, logged_length, logged_width, zeros)
    logged, _ = _gap_np(tuple(c[:, None, :] for c in logged_lead), vehicle, v_log[..., None], rp)
    logged = np.where(logged_there[:, None, :], logged, np.inf)
    logged = np.take_along_axis(logged, index[..., None], -1)[..., 0]
    intrudes = best < logged - rp[RParam.INTRUSION]
    candidate = valid & ~member & intrudes & (best < _desired_gap_np(v_log, best_closing, rp))
    free = ~existed
    rank = np.cumsum(free, axis=1) - 1  # the r-th free place takes the r-th candidate
    order = np.argsort(~candidate, axis=1, kind="stable")  # candidates first, by column
    chosen = np.take_along_axis(order, np.clip(rank, 0, num - 1), axis=1)
    enter = free & (rank < candidate.sum(axis=1)[:, None])
    state.column[enter] = chosen[enter]
    state.time[enter] = np.broadcast_to(cols[:, None], enter.shape)[enter]
    state.speed[enter] = np.take_along_axis(v_log, np.clip(chosen, 0, num - 1), axis=1)[enter]
    entered = np.take_along_axis(record, np.clip(chosen, 0, num - 1)[..., None], axis=1)
    pose = np.where(enter[..., None], entered, pose)
    # IDM on the nearest leader ahead: the ego or another reactive vehicle
    agent = (state.column >= 0) & active[:, None]
    if not agent.any():
        return
    n = np.where(agent, state.column, 0)
    u, v = state.time.copy(), state.speed.copy()
    lead, available = leaders(pose, state.column >= 0)
    own_place = np.concatenate(
        [np.zeros((batch, places, 1), bool), np.eye(places, dtype=bool)[None].repeat(batch, 0)],
        axis=2,
    )
    mine = tuple(c[:, :, None] for c in _shape(pose))
    gap, closing = _gap_np(tuple(c[:, None, :] for c in lead), mine, v[..., None], rp)
    gap = np.where(available[:, None, :] & ~own_place, gap, np.inf)
    gap, closing, _ = _nearest(gap, closing)  # [B, M]
    col2 = cols[:, None].astype(np.float64)
    wanted = pose[..., REPLAY_SPEED] + np.where(col2 - u > _BACK, rp[RParam.CATCH_UP], 0.0)
    accel = rp[RParam.ACCEL]
    acc = accel * (1.0 - (v / np.maximum(wanted, _FLOOR)) ** rp[RParam.DELTA])
    blocked = gap < np.inf
    ratio = _desired_gap_np(v, closing, rp) / np.maximum(np.where(blocked, gap, 1.0), _FLOOR)
    acc = np.where(blocked, acc - accel * ratio * ratio, acc)
    acc = np.minimum(np.maximum(acc, -rp[RParam.MAX_DECEL]), accel)
    v_new = np.maximum(v + acc * rp[RParam.DT], 0.0)
    d = 0.5 * (v + v_new) * rp[RParam.DT]
    target = col2 + 1.0
    dropped = np.zeros_like(agent)
    walking = agent & (d > 0) & (u < target)
    last = replay.shape[1] - 1
    while walking.any():  # a segment of the logged path per pass, all walking vehicles at once
        k = np.floor(u).astype(np.int64)
        f = u - k
        k1 = np.minimum(k + 1, last)
        ends = walking & ~replay_valid[row2, k1, n]
        dropped |= ends
        walking &= ~ends
        p0, p1 = replay[row2, k, n], replay[row2, k1, n]
        seg = np.hypot(p1[..., REPLAY_X] - p0[..., REPLAY_X], p1[..., REPLAY_Y] - p0[..., REPLAY_Y])
        rest = (1.0 - f) * seg
        full = walking & (d >= rest)
        part = walking & ~full
        step = np.divide(d, seg, out=np.zeros_like(d), where=part)
        u = np.where(full, k + 1.0, np.where(part, u + step, u))
        d = np.where(full, d - rest, np.where(part, 0.0, d))
        walking = full & (d > 0) & (u < target)
    back = agent & (dropped | (u >= target - _BACK))
    stay = agent & ~back
    state.column[back] = -1
    state.time[back] = 0.0
    state.speed[back] = 0.0
    state.time[stay] = u[stay]
    state.speed[stay] = v_new[stay]


def overlay(
    state: ReactiveState, replay: np.ndarray, rows: np.ndarray, buffers: dict[str, np.ndarray]
) -> None:
    """Write every reactive vehicle's displaced pose into the gathered replay ``buffers``
    (``StitchedSim.unresponsive``: name -> [B, N]) of slots at replay rows ``rows`` [B]."""
    taken = state.column >= 0
    if not taken.any():
        return
    slot, place = np.nonzero(taken)
    n = state.column[slot, place]
    u = state.time[slot, place]
    k = np.floor(u).astype(np.int64)
    pose = _pose_np(replay, rows[slot], k, u - k, n)
    for name, channel in (("x", 0), ("y", 1), ("heading", 2), ("length", 4), ("width", 5)):
        buffers[name][slot, n] = pose[..., channel]
    buffers["speed"][slot, n] = state.speed[slot, place]
    buffers["valid"][slot, n] = True


class ReactiveSim(StitchedSim):
    """:class:`~emdp_drive.core.StitchedSim` whose replayed vehicles react (module docstring):
    the reactive state advances with each step and overlays every gather of the replay, so
    ``unresponsive`` and every term read the displaced poses. ``DrivingTask(reactive=...)``
    makes one; the compiled backend advances the same :attr:`reactive` state itself."""

    def __init__(
        self,
        *args: Any,
        reactive: ReactiveReplay,
        replay: np.ndarray,
        ego_size: np.ndarray,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        self.settings = reactive
        self.reactive = ReactiveState.empty(self.num_slots, int(reactive.max_agents))
        """The slots' reactive vehicles (read and written by both backends)."""
        self.reactive_params = reactive.packed(float(self.kernel_dt()))
        self._replay = replay  # [S, T, N, 8] packed (log_replay.packed_replay)
        self._ego_size = ego_size  # [E, 2] each episode's ego (length, width) [m]

    def kernel_dt(self) -> float:
        """The log step [s] (the kernel's)."""
        return float(self.kernel.dt)

    def replay_columns(self) -> tuple[np.ndarray, np.ndarray]:
        """(rows [B], cols [B]): each slot's current row and column of the replay block."""
        demos = self.demos
        assert demos.source is not None and demos.offset is not None
        return demos.source[self.episode], demos.offset[self.episode] + self.step_index

    def advance_reactive(self, active: np.ndarray | None) -> None:
        """The reactive step from each active slot's current step to the next (NumPy)."""
        rows, cols = self.replay_columns()
        own = self.demos.self_index
        own = np.full(self.num_slots, -1) if own is None else own[self.episode]
        mask = np.ones(self.num_slots, bool) if active is None else np.asarray(active, bool)
        advance(
            self.reactive, self.reactive_params, self._replay, self.demos.unresponsive["valid"],
            rows, cols, own, self.responsive, self.expert, self._ego_size[self.episode], mask,
        )  # fmt: skip

    def step(self, action: np.ndarray, active: np.ndarray | None = None) -> Any:
        pending = self.needs_reset_flags if active is None else self.needs_reset_flags & active
        if not np.any(pending):  # else the step below raises and nothing moves
            self.advance_reactive(active)
        return super().step(action, active)

    def reset(self, mask: np.ndarray | None = None, **pin: Any) -> np.ndarray:
        self.reactive.clear(self.reset_mask(mask))
        return super().reset(mask, **pin)

    def after_gather(self, buffers: dict[str, np.ndarray]) -> None:
        """The reactive vehicles' displaced poses over the gathered replay, in place."""
        rows, _ = self.replay_columns()
        overlay(self.reactive, self._replay, rows, buffers)
