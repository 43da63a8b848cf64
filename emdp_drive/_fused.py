"""The compiled driving step: kernel, replay, reward, termination and observation in one loop.

This is the fast path of :class:`emdp_drive.envs.task.DrivingTask` for its built-in terms
(:class:`~emdp_drive.core.LogDistance`, :class:`~emdp_drive.shaping.ProximityCost`,
:class:`~emdp_drive.shaping.CollisionTermination`,
:class:`~emdp_drive.shaping.DivergenceTermination`). It computes exactly what the NumPy path
computes (the tests compare them to 1e-6) but in one loop over slots with no temporaries:
per slot one scan of the replayed vehicles (:func:`_scan_vehicles`: collision, proximity and
the candidates for the K nearest) and a small ranking. It needs numba; :data:`AVAILABLE` says
whether it imported.
"""

from __future__ import annotations

import math
import types
from collections import namedtuple
from enum import IntEnum

import numpy as np

try:  # numba is an optional extra ("fast"); the NumPy path gives the same numbers without it
    import numba

    AVAILABLE = True
    _prange = numba.prange
except ImportError:  # pragma: no cover - exercised only on machines without numba
    numba = None
    AVAILABLE = False
    _prange = range

__all__ = [
    "AVAILABLE",
    "PARAM",
    "TERM",
    "Param",
    "Scene",
    "Term",
    "fused_observe",
    "fused_reset",
    "fused_step",
    "scale_actions",
]


class Param(IntEnum):
    """Slots of the float64 kernel-parameter vector (``ego_kernel.BicycleParams``)."""

    LF = 0
    LR = 1
    MAX_STEER = 2
    MAX_ACCEL = 3
    MAX_BRAKE = 4
    VMIN = 5
    VMAX = 6
    DT = 7


class Term(IntEnum):
    """Slots of the float64 term vector: reward/termination terms and the observation layout.

    The compiled functions index it by these names only (numba reads IntEnum members as
    constants), so a new entry is one line here and one where ``DrivingTask`` fills it."""

    LOG_WX = 0  # LogDistance weights (x, y, heading, speed) and scale
    LOG_WY = 1
    LOG_WH = 2
    LOG_WV = 3
    LOG_SCALE = 4
    PROX_ON = 5  # ProximityCost
    PROX_MIN_GAP = 6
    PROX_HEADWAY = 7
    PROX_MIN_LAT = 8
    PROX_LAT_MARGIN = 9
    PROX_WEIGHT = 10
    DIV_MAX = 11  # DivergenceTermination distance [m]
    K = 12  # ObservationConfig
    MAX_RANGE = 13
    POS_SCALE = 14
    SPEED_SCALE = 15
    SIZE_SCALE = 16
    LOG_ON = 17  # which terms are enabled
    COLLISION_ON = 18
    DIVERGENCE_ON = 19
    PENALTY_ON = 20
    LANE_ON = 21  # observation groups and where they start in the vector
    OTHER_MAX_LENGTH = 22  # the log's largest replayed box [m]
    OTHER_MAX_WIDTH = 23
    LEADER_ON = 24
    LEADER_BASE = 25
    LANE_BASE = 26
    LANE_WIDTH = 27  # lane width [m] of the leader bands when the road is unknown


PARAM = {member.name.lower(): int(member) for member in Param}
TERM = {member.name.lower(): int(member) for member in Term}

_TWO_PI = 2.0 * math.pi


def _wrap(angle: float) -> float:
    """Angle [rad] into [-pi, pi) by one floor (cheaper than the floating-point modulo)."""
    return angle - _TWO_PI * math.floor((angle + math.pi) / _TWO_PI)


def _overlap(
    dx: float, dy: float, c1: float, s1: float, hl1: float, hw1: float,
    c2: float, s2: float, hl2: float, hw2: float,
) -> bool:  # fmt: skip
    cos_rel = abs(c1 * c2 + s1 * s2)
    sin_rel = abs(s1 * c2 - c1 * s2)
    if abs(dx * c1 + dy * s1) >= hl1 + hl2 * cos_rel + hw2 * sin_rel:
        return False
    if abs(-dx * s1 + dy * c1) >= hw1 + hl2 * sin_rel + hw2 * cos_rel:
        return False
    if abs(dx * c2 + dy * s2) >= hl2 + hl1 * cos_rel + hw1 * sin_rel:
        return False
    return not abs(-dx * s2 + dy * c2) >= hw2 + hl1 * sin_rel + hw1 * cos_rel


Scene = namedtuple(
    "Scene",
    [
        "source",  # [E] int64 replay block of each episode
        "offset",  # [E] int64 its first step in that block
        "self_index",  # [E] int64 the ego's own column in the block (-1 for none)
        "ego_size",  # [E, 2] float64 ego (length, width) [m]
        "replay",  # [S, T, N, 8] float64 packed replay (log_replay.REPLAY_FIELDS, cos, sin)
        "replay_valid",  # [S, T, N] bool
        "terms",  # [len(Term)] float64
        "obs",  # [B, F] float32 observation buffer
        "collided",  # [B] bool the ego overlaps a replayed box now
        "near_index",  # [B, K] int64 each slot's K nearest (also the next scan's hint)
        "scratch_dist",  # [B or 1, N] float64 work space
        "scratch_index",  # [B or 1, N] int64 work space
        "scratch_leader",  # [B or 1, 12] float64 work space of the leader bands
        "lanes",  # [R, G, 8] float64 road.LaneSegments.packed
        "lane_count",  # [R] int64 segments per road
        "episode_road",  # [E] int64 road of each episode
    ],
)
"""What the compiled step, observe and reset read besides the slots' state: named, so no call
site depends on an argument's position (:meth:`DrivingTask._setup_fused` builds it)."""


def _scan_vehicles(
    b, x, y, cos_h, sin_h, length, width, speed, replay, replay_valid, terms, near_index,
    scratch_dist, scratch_index, leader, row, col, own, prox_on, lat_ref, band,
):  # fmt: skip
    """Slot b's pass over the vehicles of replay row ``replay[row, col]`` (column ``own``,
    the ego's, hidden; -1 for none) for an ego at (x [m], y [m]) with heading cos/sin, box
    length x width [m] and speed [m/s]. Returns (collided, worst, count): whether the ego's box
    overlaps a replayed one (SAT, App. D), the worst proximity cost in [0, 1]
    (``shaping.ProximityCost``, only with ``prox_on``; else 0) and how many of the K nearest
    within max_range it wrote to ``near_index[b]`` (sorted by squared distance, ties by column;
    -1 after the last).

    With the leader group on, it also writes the nearest vehicle ahead in the ego's lane band
    and the bands left and right of it (``env.leader_features``: bands of width ``band`` [m]
    centred ``lat_ref`` [m] right of the ego) to the slot's ``scratch_leader`` row as (gap,
    closing speed) pairs in columns 0-5, gap = inf when there is none.

    ``near_index[b]`` on entry is a hint: distinct columns (or -1), the slot's previous K
    nearest. Their current distances bound the K-th nearest one, so only vehicles within that
    bound are ranked; any hint gives the same result, a good one just fewer candidates."""
    k = int(terms[Term.K])
    num = replay.shape[2]
    # the work-space row: one per slot (parallel) or one shared (serial); int64 either way
    w = np.int64(b) if scratch_dist.shape[0] > 1 else np.int64(0)
    range_sq = terms[Term.MAX_RANGE] * terms[Term.MAX_RANGE]
    bound = range_sq
    if k > 0:
        hinted = 0.0
        for j in range(k):
            n = near_index[b, j]
            if n < 0 or n == own or not replay_valid[row, col, n]:
                hinted = math.inf
                break
            dx = replay[row, col, n, 0] - x
            dy = replay[row, col, n, 1] - y
            hinted = max(hinted, dx * dx + dy * dy)
        bound = min(bound, hinted)
    else:
        bound = -1.0  # no candidates
    leader_on = terms[Term.LEADER_ON] > 0.5
    # the nearest centre ahead in each band (ego lane, left, right) is tracked in the slot's
    # work row: distance ahead [m] in columns 6-8, its column in 9-11 (kept in memory, not in
    # scalars, which numba's parallel build mishandled)
    if leader_on:
        for j in range(3):
            leader[w, 6 + j] = math.inf
            leader[w, 9 + j] = -1.0
    min_gap, headway = terms[Term.PROX_MIN_GAP], terms[Term.PROX_HEADWAY]
    min_lat, lat_margin = terms[Term.PROX_MIN_LAT], terms[Term.PROX_LAT_MARGIN]
    other_length, other_width = terms[Term.OTHER_MAX_LENGTH], terms[Term.OTHER_MAX_WIDTH]
    safe = min_gap + headway * max(speed, 0.0)
    ego_reach = 0.5 * math.sqrt(length * length + width * width)
    half_length, half_width = length / 2, width / 2
    # a squared distance beyond which no replayed vehicle (at most other_length x other_width)
    # can touch the ego's box or cost proximity: the rest of the loop runs for near ones only
    pair_len, pair_wid = (length + other_length) / 2, (width + other_width) / 2
    near_sq = ego_reach + 0.5 * (other_length + other_width)
    near_sq *= near_sq
    if prox_on:
        front = (safe + pair_len) ** 2 + (pair_wid + lat_margin) ** 2
        side = pair_len**2 + (pair_wid + max(min_lat, 0.0)) ** 2
        near_sq = max(near_sq, front, side)
    near_sq = near_sq * (1.0 + 1e-9) + 1e-9  # slack for rounding: never cuts a near one
    # proximity: the cost is monotone in the gap, so the worst cost is the cost of the
    # smallest gap; tracking gaps needs no division per vehicle
    ahead_gap, side_gap = math.inf, math.inf
    collided = False
    m = 0
    for n in range(num):
        if not replay_valid[row, col, n] or n == own:
            continue
        dx = replay[row, col, n, 0] - x
        dy = replay[row, col, n, 1] - y
        dist = dx * dx + dy * dy  # squared: the same ordering, no sqrt
        # candidates for the K nearest, in column order, kept without a branch
        scratch_dist[w, m] = dist
        scratch_index[w, m] = n
        m += dist <= bound
        if leader_on and dist <= range_sq:
            along = dx * cos_h + dy * sin_h
            if along > 0:
                band_index = math.floor((-dx * sin_h + dy * cos_h + lat_ref) / band + 0.5)
                if -1 <= band_index <= 1:
                    j = 6 + (band_index if band_index >= 0 else 2)
                    if along < leader[w, j]:
                        leader[w, j] = along
                        leader[w, j + 3] = n
        if dist >= near_sq:
            continue
        ol, ow = replay[row, col, n, 4], replay[row, col, n, 5]
        # bounding circles (0.5 (l + w) bounds the half diagonal): SAT only when close
        reach = ego_reach + 0.5 * (ol + ow)
        if dist < reach * reach and not collided:
            collided = _overlap(
                dx, dy, cos_h, sin_h, half_length, half_width, replay[row, col, n, 6],
                replay[row, col, n, 7], ol / 2, ow / 2,
            )  # fmt: skip
        if prox_on:
            rel_x = dx * cos_h + dy * sin_h
            rel_y = abs(-dx * sin_h + dy * cos_h)
            half_len = (length + ol) / 2
            half_wid = (width + ow) / 2
            gap = rel_x - half_len
            ahead = (rel_x > 0) & (rel_y < half_wid + lat_margin)
            ahead_gap = min(ahead_gap, gap if ahead else math.inf)
            lateral = rel_y - half_wid
            side_gap = min(side_gap, lateral if abs(rel_x) < half_len else math.inf)
    worst = 0.0
    if prox_on:
        worst = min(max((safe - ahead_gap) / max(safe, 1e-6), 0.0), 1.0)
        if min_lat > 0:
            worst = max(worst, min(max((min_lat - side_gap) / min_lat, 0.0), 1.0))
    if leader_on:
        for j in range(3):
            _leader_pair(leader, w, j, length, speed, cos_h, sin_h, replay, row, col)
    # rank the m candidates by counting (ties by column: j < i is the earlier column)
    for i in range(m):
        di = scratch_dist[w, i]
        rank = 0
        for j in range(m):
            dj = scratch_dist[w, j]
            rank += (dj < di) | ((dj == di) & (j < i))
        if rank < k:
            near_index[b, rank] = scratch_index[w, i]
    count = min(m, k)
    for j in range(count, k):
        near_index[b, j] = -1
    return collided, worst, count


def _leader_pair(leader, w, j, length, speed, cos_h, sin_h, replay, row, col):
    """(bumper gap [m], closing speed [m/s]) of band j's leader (distance ahead
    ``leader[w, 6 + j]`` [m], column ``leader[w, 9 + j]``, -1: none -> gap inf) into
    ``leader[w, 2 j: 2 j + 2]``."""
    n = np.int64(leader[w, 9 + j])
    if n < 0:
        leader[w, 2 * j] = math.inf
        leader[w, 2 * j + 1] = 0.0
        return
    cos_rel = replay[row, col, n, 6] * cos_h + replay[row, col, n, 7] * sin_h
    leader[w, 2 * j] = leader[w, 6 + j] - 0.5 * (length + replay[row, col, n, 4])
    leader[w, 2 * j + 1] = speed - replay[row, col, n, 3] * cos_rel


def _lane_nearest(x, y, lanes, lane_count, road):
    """(offset [m], segment) of (x, y) on the nearest lane centre line of road ``road``
    (``road.lane_features``): the offset is positive left of the lane's direction."""
    best, best_sq, best_cross = 0, math.inf, 0.0
    for g in range(lane_count[road]):
        px, py = x - lanes[road, g, 0], y - lanes[road, g, 1]
        dx, dy = lanes[road, g, 2], lanes[road, g, 3]
        u = min(max((px * dx + py * dy) * lanes[road, g, 4], 0.0), 1.0)
        ox, oy = px - u * dx, py - u * dy
        dist_sq = ox * ox + oy * oy
        if dist_sq < best_sq:
            best, best_sq, best_cross = g, dist_sq, dx * py - dy * px
    offset = math.sqrt(best_sq) if best_cross > 0 else -math.sqrt(best_sq)
    return offset, best


def _lane_context(b, ego, terms, lanes, lane_count, road):
    """(offset [m], segment, band width [m]) of slot b's ego: its lane (when the lane group is
    on) and the leader bands' width (the lane's, else ``Term.LANE_WIDTH``)."""
    if terms[Term.LANE_ON] > 0.5:
        offset, segment = _lane_nearest(ego[b, 0], ego[b, 1], lanes, lane_count, road)
        return offset, segment, 2.0 * lanes[road, segment, 5]
    return 0.0, 0, terms[Term.LANE_WIDTH]


def _write_observation(b, ego, ego_length, ego_width, cos_h, sin_h, terms, obs, replay,
                       near_index, lanes, leader, row, col, count, road, offset, segment):  # fmt: skip
    """Observation of slot b from its ``count`` nearest vehicles (layout of env.observe);
    vehicle states come from the packed replay row ``replay[row, col]`` (with cos/sin of each
    heading precomputed in channels 6, 7); the leader group from the slot's
    ``scratch_leader`` row; the lane group from the nearest segment ``segment`` of road
    ``road`` and the ego's ``offset`` [m] from it."""
    k = int(terms[Term.K])
    # reciprocals: one division per scale, not per feature (env.observe multiplies alike)
    inv_pos = 1.0 / terms[Term.POS_SCALE]
    inv_speed = 1.0 / terms[Term.SPEED_SCALE]
    inv_size = 1.0 / terms[Term.SIZE_SCALE]
    if terms[Term.LANE_ON] > 0.5:
        base = int(terms[Term.LANE_BASE])
        obs[b, base] = offset * inv_size
        obs[b, base + 1] = _wrap(lanes[road, segment, 6] - ego[b, 2])
        obs[b, base + 2] = lanes[road, segment, 5] * inv_size
        obs[b, base + 3] = lanes[road, segment, 7] * inv_speed
    if terms[Term.LEADER_ON] > 0.5:
        base = int(terms[Term.LEADER_BASE])
        w = np.int64(b) if leader.shape[0] > 1 else np.int64(0)
        capped = terms[Term.MAX_RANGE] * inv_pos
        for lane in range(3):
            gap, closing = leader[w, 2 * lane], leader[w, 2 * lane + 1]
            present = gap < math.inf
            obs[b, base + 3 * lane] = min(gap * inv_pos, capped) if present else capped
            obs[b, base + 3 * lane + 1] = closing * inv_speed
            obs[b, base + 3 * lane + 2] = 1.0 if present else 0.0
        gap, closing = leader[w, 0], leader[w, 1]
        # inverse time to collision [1/s] with the leader in the ego's lane, in [0, 5]
        inverse_ttc = 0.0
        if gap < math.inf:
            inverse_ttc = min(max(closing / max(gap, 0.5), 0.0), 5.0)
        obs[b, base + 9] = inverse_ttc
    x, y, heading, speed = ego[b, 0], ego[b, 1], ego[b, 2], ego[b, 3]
    obs[b, 0] = speed * inv_speed
    obs[b, 1] = cos_h
    obs[b, 2] = sin_h
    obs[b, 3] = ego_length * inv_size
    obs[b, 4] = ego_width * inv_size
    for j in range(k):
        base = 5 + 8 * j
        if j >= count:
            for f in range(8):
                obs[b, base + f] = 0.0
            continue
        n = near_index[b, j]
        dx = replay[row, col, n, 0] - x
        dy = replay[row, col, n, 1] - y
        other_speed = replay[row, col, n, 3]
        cos_o, sin_o = replay[row, col, n, 6], replay[row, col, n, 7]
        # cos and sin of (other heading - ego heading) by the angle-difference identities
        cos_rel = cos_o * cos_h + sin_o * sin_h
        sin_rel = sin_o * cos_h - cos_o * sin_h
        obs[b, base + 0] = (dx * cos_h + dy * sin_h) * inv_pos
        obs[b, base + 1] = (-dx * sin_h + dy * cos_h) * inv_pos
        obs[b, base + 2] = (other_speed * cos_rel - speed) * inv_speed
        obs[b, base + 3] = other_speed * sin_rel * inv_speed
        obs[b, base + 4] = _wrap(replay[row, col, n, 2] - heading)
        obs[b, base + 5] = replay[row, col, n, 4] * inv_size
        obs[b, base + 6] = replay[row, col, n, 5] * inv_size
        obs[b, base + 7] = 1.0


def _observe_slot(b, ego, ego_length, ego_width, replay, replay_valid, terms, obs, near_index,
                  scratch_dist, scratch_index, leader, lanes, lane_count, row, col, own, road):  # fmt: skip
    """Observation of slot b at replay row (row, col), the ego's own column ``own`` (-1 for
    none) hidden; returns whether the ego's box overlaps a replayed one (App. D)."""
    cos_h, sin_h = math.cos(ego[b, 2]), math.sin(ego[b, 2])
    offset, segment, band = _lane_context(b, ego, terms, lanes, lane_count, road)
    collided, _worst, count = _scan_vehicles(
        b, ego[b, 0], ego[b, 1], cos_h, sin_h, ego_length, ego_width, ego[b, 3], replay,
        replay_valid, terms, near_index, scratch_dist, scratch_index, leader, row, col, own,
        False, offset, band,
    )  # fmt: skip
    _write_observation(
        b, ego, ego_length, ego_width, cos_h, sin_h, terms, obs, replay, near_index, lanes,
        leader, row, col, count, road, offset, segment,
    )  # fmt: skip
    return collided


def _fused_step(
    action, active, ego, episode, step_index, needs_reset, demo_ego, lengths, params, rewards,
    total, flags, scene,
):  # fmt: skip
    """One batched step in place; returns the number of active slots that needed a reset first
    (then nothing was changed). ``rewards`` [B, 3] = (log distance, proximity, termination
    penalty), ``total`` [B] their sum over the enabled terms; ``flags`` [B, 4] = (collided,
    diverged, truncated, terminated by an enabled term); ``scene.collided`` [B] is updated for
    the stepped slots. The replayed vehicles are read from ``scene.replay`` and not copied out:
    the caller marks the simulation's replay buffers stale
    (``StitchedSim.mark_unresponsive_stale``)."""
    for b in range(ego.shape[0]):
        if active[b] and needs_reset[b]:
            return 1
    # the scene's arrays as locals, once per call: passing the record itself to the per-slot
    # helpers costs a reference count per member per call (3x slower at B = 1024)
    terms, obs, replay, replay_valid = scene.terms, scene.obs, scene.replay, scene.replay_valid
    near_index, scratch_dist, scratch_index = (
        scene.near_index,
        scene.scratch_dist,
        scene.scratch_index,
    )
    leader, lanes, lane_count = scene.scratch_leader, scene.lanes, scene.lane_count
    source, offsets, self_index = scene.source, scene.offset, scene.self_index
    ego_size, episode_road, collided_now = scene.ego_size, scene.episode_road, scene.collided
    log_on = terms[Term.LOG_ON] > 0.5
    coll_on = terms[Term.COLLISION_ON] > 0.5
    div_on = terms[Term.DIVERGENCE_ON] > 0.5
    penalty_on = terms[Term.PENALTY_ON] > 0.5
    lf, lr = params[Param.LF], params[Param.LR]
    max_steer, max_accel = params[Param.MAX_STEER], params[Param.MAX_ACCEL]
    max_brake = params[Param.MAX_BRAKE]
    vmin, vmax, dt = params[Param.VMIN], params[Param.VMAX], params[Param.DT]
    wx, wy = terms[Term.LOG_WX], terms[Term.LOG_WY]
    wh, wv, scale = terms[Term.LOG_WH], terms[Term.LOG_WV], terms[Term.LOG_SCALE]
    prox_on = terms[Term.PROX_ON] > 0.5
    prox_weight = terms[Term.PROX_WEIGHT]
    div_max = terms[Term.DIV_MAX]
    for b in _prange(ego.shape[0]):  # slots are independent: safe to run in parallel
        if not active[b]:
            rewards[b, 0] = 0.0
            rewards[b, 1] = 0.0
            rewards[b, 2] = 0.0
            total[b] = 0.0
            for f in range(4):
                flags[b, f] = False
            continue
        # kinematic bicycle, explicit Euler (ego_kernel.KinematicBicycle.forward)
        accel = min(max(action[b, 0], -max_brake), max_accel)
        steer = min(max(action[b, 1], -max_steer), max_steer)
        x, y, heading, speed = ego[b, 0], ego[b, 1], ego[b, 2], ego[b, 3]
        # beta = atan(lr / (lf + lr) tan(steer)), through its tangent: cos(beta) =
        # 1 / sqrt(1 + tan^2) and sin(beta) = tan cos(beta) (|beta| < pi/2), and the angle-sum
        # identities for cos/sin(heading + beta): two sin/cos calls and no atan
        tan_beta = lr / (lf + lr) * math.tan(steer)
        cos_beta = 1.0 / math.sqrt(1.0 + tan_beta * tan_beta)
        sin_beta = tan_beta * cos_beta
        cos_h0, sin_h0 = math.cos(heading), math.sin(heading)
        x = x + speed * (cos_h0 * cos_beta - sin_h0 * sin_beta) * dt
        y = y + speed * (sin_h0 * cos_beta + cos_h0 * sin_beta) * dt
        heading = _wrap(heading + speed / lr * sin_beta * dt)
        speed = min(max(speed + accel * dt, vmin), vmax)
        ego[b, 0], ego[b, 1], ego[b, 2], ego[b, 3] = x, y, heading, speed
        e = episode[b]
        t = step_index[b] + 1
        step_index[b] = t
        ex, ey, eh, ev = demo_ego[e, t, 0], demo_ego[e, t, 1], demo_ego[e, t, 2], demo_ego[e, t, 3]
        # Eq. 5 (core.LogDistance with angular heading)
        d0, d1 = (x - ex) * wx, (y - ey) * wy
        d2, d3 = _wrap(heading - eh) * wh, (speed - ev) * wv
        rewards[b, 0] = -scale * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3)
        # one pass over the vehicles, read in place from the packed replay
        # (core.Demonstrations.gather_unresponsive): collision, proximity, the K nearest
        length, width = ego_size[e, 0], ego_size[e, 1]
        row, col, own = source[e], offsets[e] + t, self_index[e]
        road = episode_road[e]
        cos_h, sin_h = math.cos(heading), math.sin(heading)
        offset, segment, band = _lane_context(b, ego, terms, lanes, lane_count, road)
        collided, worst, count = _scan_vehicles(
            b, x, y, cos_h, sin_h, length, width, speed, replay, replay_valid, terms, near_index,
            scratch_dist, scratch_index, leader, row, col, own, prox_on, offset, band,
        )  # fmt: skip
        rewards[b, 1] = -prox_weight * worst
        diverged = div_on and math.hypot(x - ex, y - ey) > div_max  # flag read only then
        truncated = t >= lengths[e] - 1
        terminated = (coll_on and collided) or (div_on and diverged)
        flags[b, 0] = collided
        flags[b, 1] = diverged
        flags[b, 2] = truncated
        flags[b, 3] = terminated
        total[b] = (rewards[b, 0] if log_on else 0.0) + (rewards[b, 1] if prox_on else 0.0)
        # core.StitchedSim's penalize_termination: charge the skipped steps at this reward
        rewards[b, 2] = total[b] * (lengths[e] - 1 - t) if (penalty_on and terminated) else 0.0
        total[b] += rewards[b, 2]
        collided_now[b] = collided
        if terminated or truncated:
            needs_reset[b] = True
        _write_observation(
            b, ego, length, width, cos_h, sin_h, terms, obs, replay, near_index, lanes, leader,
            row, col, count, road, offset, segment,
        )  # fmt: skip


def _fused_observe(slots, ego, episode, step_index, scene):
    """Observations ``scene.obs[slots]`` and collision flags ``scene.collided[slots]`` of the
    slots ``slots`` [D] from the current state."""
    terms, obs, replay, replay_valid = scene.terms, scene.obs, scene.replay, scene.replay_valid
    near_index, scratch_dist, scratch_index = (
        scene.near_index,
        scene.scratch_dist,
        scene.scratch_index,
    )
    leader, lanes, lane_count = scene.scratch_leader, scene.lanes, scene.lane_count
    ego_size, collided = scene.ego_size, scene.collided
    for i in range(slots.shape[0]):
        b = slots[i]
        e = episode[b]
        collided[b] = _observe_slot(
            b, ego, ego_size[e, 0], ego_size[e, 1], replay, replay_valid, terms, obs, near_index,
            scratch_dist, scratch_index, leader, lanes, lane_count, scene.source[e],
            scene.offset[e] + step_index[b], scene.self_index[e], scene.episode_road[e],
        )  # fmt: skip


def _fused_reset(
    slots, new_episode, new_start, episode, start, step_index, needs_reset, ego, demo_ego, scene,
    write_obs,
):  # fmt: skip
    """Begin the episodes ``new_episode`` [D] at steps ``new_start`` [D] in ``slots`` [D]
    (``core.StitchedSim.reset`` after ``pick_starts``): writes the ego state, the collision flag
    and, with ``write_obs``, the first observation."""
    terms, obs, replay, replay_valid = scene.terms, scene.obs, scene.replay, scene.replay_valid
    near_index, scratch_dist, scratch_index = (
        scene.near_index,
        scene.scratch_dist,
        scene.scratch_index,
    )
    leader, lanes, lane_count = scene.scratch_leader, scene.lanes, scene.lane_count
    collided = scene.collided
    for i in range(slots.shape[0]):
        b = slots[i]
        e = new_episode[i]
        s = new_start[i]
        episode[b] = e
        start[b] = s
        step_index[b] = s
        needs_reset[b] = False
        for f in range(ego.shape[1]):
            ego[b, f] = demo_ego[e, s, f]
        length, width = scene.ego_size[e, 0], scene.ego_size[e, 1]
        row, col, own = scene.source[e], scene.offset[e] + s, scene.self_index[e]
        if write_obs:
            collided[b] = _observe_slot(
                b, ego, length, width, replay, replay_valid, terms, obs, near_index,
                scratch_dist, scratch_index, leader, lanes, lane_count, row, col, own,
                scene.episode_road[e],
            )  # fmt: skip
        else:
            collided[b] = _collides_slot(b, ego, length, width, replay, replay_valid, row, col, own)


def _collides_slot(b, ego, ego_length, ego_width, replay, replay_valid, row, col, own):
    """Whether slot b's ego box overlaps a replayed box at replay row (row, col)."""
    x, y = ego[b, 0], ego[b, 1]
    cos_h, sin_h = math.cos(ego[b, 2]), math.sin(ego[b, 2])
    ego_reach = 0.5 * math.sqrt(ego_length * ego_length + ego_width * ego_width)
    for n in range(replay.shape[2]):
        if not replay_valid[row, col, n] or n == own:
            continue
        dx = replay[row, col, n, 0] - x
        dy = replay[row, col, n, 1] - y
        ol, ow = replay[row, col, n, 4], replay[row, col, n, 5]
        reach = ego_reach + 0.5 * (ol + ow)
        if dx * dx + dy * dy < reach * reach and _overlap(
            dx, dy, cos_h, sin_h, ego_length / 2, ego_width / 2,
            replay[row, col, n, 6], replay[row, col, n, 7], ol / 2, ow / 2,
        ):  # fmt: skip
            return True
    return False


def _scale_actions(action, scale, out):
    """Clip normalised actions ``action`` [B, 2] to [-1, 1] and scale them by the kernel's
    symmetric ``scale`` [2] to physical units into ``out`` [B, 2]
    (``KinematicBicycle.scale_action``); False when one is NaN or inf."""
    for b in range(action.shape[0]):
        for j in range(2):
            a = np.float64(action[b, j])
            if not math.isfinite(a):
                return False
            out[b, j] = min(max(a, -1.0), 1.0) * scale[j]
    return True


if AVAILABLE:
    # error_model="numpy": divisions need no Python ZeroDivisionError checks (no divisor here
    # can be 0: scales are validated > 0 and max(safe, 1e-6) guards the headway ratio)
    _jit = {"cache": True, "error_model": "numpy"}
    _wrap = numba.njit(inline="always", **_jit)(_wrap)
    _overlap = numba.njit(inline="always", **_jit)(_overlap)
    _scan_vehicles = numba.njit(inline="always", **_jit)(_scan_vehicles)
    _write_observation = numba.njit(inline="always", **_jit)(_write_observation)
    _leader_pair = numba.njit(inline="always", **_jit)(_leader_pair)
    _lane_nearest = numba.njit(inline="always", **_jit)(_lane_nearest)
    _lane_context = numba.njit(inline="always", **_jit)(_lane_context)
    _observe_slot = numba.njit(inline="always", **_jit)(_observe_slot)
    fused_step = numba.njit(**_jit)(_fused_step)
    # numba's cache is keyed by the function's qualified name and line, not by its options: the
    # parallel build needs a function of its own name, or it would load the serial build
    _fused_step_parallel = types.FunctionType(
        _fused_step.__code__.replace(
            co_name="_fused_step_parallel", co_qualname="_fused_step_parallel"
        ),
        _fused_step.__globals__,
        "_fused_step_parallel",
    )
    fused_step_parallel = numba.njit(parallel=True, **_jit)(_fused_step_parallel)
    fused_observe = numba.njit(**_jit)(_fused_observe)
    _collides_slot = numba.njit(**_jit)(_collides_slot)
    fused_reset = numba.njit(**_jit)(_fused_reset)
    scale_actions = numba.njit(**_jit)(_scale_actions)
else:  # pragma: no cover
    fused_step = None
    fused_step_parallel = None
    fused_observe = None
    fused_reset = None
    scale_actions = None


def threads() -> int:
    """Threads the parallel step can use (``NUMBA_NUM_THREADS``; 1 without numba)."""
    return int(numba.config.NUMBA_NUM_THREADS) if AVAILABLE else 1


def set_threads(count: int) -> None:
    """Run the next parallel steps of this Python thread on ``count`` threads."""
    if AVAILABLE and numba.get_num_threads() != count:
        numba.set_num_threads(count)
