"""Cleaning real driving logs: repair what the kinematic replay cannot take, flag the rest, and
say so in the log's metadata.

Real tracks carry glitches that break the expert replay (Prop. 2.1: replaying the expert's
actions through the kinematic bicycle must reproduce the log): a logged speed that disagrees
with the displacement, headings that flip by pi or point away from the motion, parked cars whose
boxes jitter, agents that jump further than any car can, boxes that overlap in the log itself.
:func:`clean_log` finds them over the ``[T, N]`` arrays at once and returns a new log:

* ``speed``: where ``| |logged speed| - speed of the smoothed displacement | > speed_tolerance``
  the speed becomes the displacement speed (its sign kept: a reversing log stays reversing).
* ``heading``: where the agent moves at least ``min_heading_speed`` the direction of motion is
  known; a heading more than ``heading_tolerance`` away from it becomes that direction (plus pi
  where the speed is negative). A box turned by pi is the same box, so the geometry never changes
  by a flip repair.
* ``static``: an agent whose positions stay within ``static_distance`` of their median over its
  whole presence is parked: its pose is frozen at that median with one heading (the axis of its
  headings, pointing where most of them point), its box at the median size, its speed 0.
* ``broken`` (flagged, never removed): a vehicle or cyclist that jumps faster than ``max_speed``,
  accelerates beyond ``max_accel`` or turns its direction of motion faster than
  ``max_yaw_rate``, or a vehicle whose expert replay (:func:`replay_errors`) stays more than
  ``replay_tolerance`` from the log on average per step, after the repairs.
* ``overlaps`` (flagged): pairs of agents whose boxes overlap at the same step.

Only ``vehicle`` and ``cyclist`` columns get the kinematic repairs; any agent may be frozen as
static. Invalid steps are never read and stay as they were; gaps stay gaps; no NaN is made.
Cleaning a cleaned log changes nothing.

The work runs on a compacted layout: column ``n`` holds the agent's valid steps in time order
(``[P, N]``, P = the longest presence), so a long recording with short tracks (NGSIM) costs its
valid slots, not ``T x N``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from ..driving_log import DrivingLog
from ..ego_kernel import BicycleParams, EgoKernel, KinematicBicycle
from ..errors import ConfigError, LogFormatError
from ..geometry import boxes_overlap, wrap_angle

__all__ = ["KINEMATIC_TYPES", "CleaningConfig", "clean_log", "replay_errors"]

KINEMATIC_TYPES = ("vehicle", "cyclist")
"""Agent types whose speed and heading :func:`clean_log` repairs."""

_KINDS = ("speed", "heading", "static", "broken", "overlaps")
_PAIR_BUDGET = 2_000_000  # box pairs tested at once by the overlap check


@dataclass(frozen=True, slots=True)
class CleaningConfig:
    """Thresholds of :func:`clean_log`. The defaults change nothing on clean data.

    Attributes:
        speed_tolerance: [m/s] repair a speed where it differs from the speed of the smoothed
            displacement by more than this.
        heading_tolerance: [rad] repair a heading where it is more than this away from the
            smoothed direction of motion. Above the bicycle's largest slip angle at the box
            centre (atan(tan(pi/4) / 2) = 0.46 rad), so a real turn is never repaired.
        min_heading_speed: [m/s] the direction of motion counts as known (for the heading
            repair and the turn-rate check) from this smoothed speed on.
        static_distance: [m] an agent whose positions stay within this radius of their median
            over its whole presence (at least two steps) is static and frozen.
        smoothing: [s] width of the centred moving average over positions that the displacement
            speed and direction come from (shrunk symmetrically at a track's ends).
        max_speed: [m/s] a step between consecutive valid steps faster than this is a jump.
        max_accel: [m/s^2] a change of the smoothed speed faster than this (either sign) is one
            no car can do.
        max_yaw_rate: [rad/s] a turn of the smoothed direction of motion faster than this is one
            no car can do.
        replay_tolerance: [m] a vehicle whose expert replay is further than this from the log,
            mean per step, is broken (default 5 cm).
        repair: change the arrays (False: only report what would be repaired and flag).
        mark: write ``metadata["static_agents"]`` and ``metadata["broken_agents"]``.
        check_replay: run the expert replay check (False: broken means the kinematic checks only).
        max_ids: ids listed per kind in the report.
    """

    speed_tolerance: float = 1.0
    heading_tolerance: float = 0.5
    min_heading_speed: float = 1.0
    static_distance: float = 0.3
    smoothing: float = 0.5
    max_speed: float = 70.0
    max_accel: float = 20.0
    max_yaw_rate: float = 3.0
    replay_tolerance: float = 0.05
    repair: bool = True
    mark: bool = True
    check_replay: bool = True
    max_ids: int = 5

    def __post_init__(self) -> None:
        for name in (
            "speed_tolerance",
            "heading_tolerance",
            "min_heading_speed",
            "static_distance",
            "max_speed",
            "max_accel",
            "max_yaw_rate",
            "replay_tolerance",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(
                    f"CleaningConfig: field {name!r} must be a number, got {value!r}; pass a "
                    "positive float"
                )
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(
                    f"CleaningConfig: field {name!r} must be a positive finite number, got "
                    f"{value!r}; pass e.g. the default {getattr(CleaningConfig(), name)!r}"
                )
        if (
            isinstance(self.smoothing, bool)
            or not isinstance(self.smoothing, (int, float))
            or not (math.isfinite(self.smoothing) and self.smoothing >= 0)
        ):
            raise ConfigError(
                f"CleaningConfig: field 'smoothing' must be >= 0 s, got {self.smoothing!r}; pass "
                "0 for no smoothing or e.g. 0.5"
            )
        if self.heading_tolerance >= math.pi:
            raise ConfigError(
                f"CleaningConfig: field 'heading_tolerance' must be < pi rad, got "
                f"{self.heading_tolerance!r}; pass e.g. 0.5"
            )
        for name in ("repair", "mark", "check_replay"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(
                    f"CleaningConfig: field {name!r} must be True or False, got "
                    f"{getattr(self, name)!r}"
                )
        if isinstance(self.max_ids, bool) or not isinstance(self.max_ids, int) or self.max_ids < 0:
            raise ConfigError(
                f"CleaningConfig: field 'max_ids' must be an int >= 0, got {self.max_ids!r}"
            )


# -- the compacted layout -----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Tracks:
    """Every agent's valid steps packed to the top of its column.

    Attributes:
        time: ``[P, N]`` int64 log step of slot k of agent n (0 past its count).
        present: ``[P, N]`` bool, slot k holds a valid step (k < count).
        since: ``[P, N]`` int64 slots since the start of the slot's run of consecutive steps.
        left: ``[P, N]`` int64 slots to the end of that run.
        flat_k, flat_n, flat_t: the valid slots as flat index lists (k, column, log step).
    """

    time: np.ndarray
    present: np.ndarray
    since: np.ndarray
    left: np.ndarray
    flat_k: np.ndarray
    flat_n: np.ndarray
    flat_t: np.ndarray

    @classmethod
    def of(cls, valid: np.ndarray) -> _Tracks:
        flat_n, flat_t = np.nonzero(valid.T)  # column-major: grouped by column, then time
        count = valid.sum(axis=0)
        first = np.concatenate([[0], np.cumsum(count)[:-1]])
        flat_k = np.arange(flat_n.size) - first[flat_n]
        depth = max(int(count.max(initial=0)), 1)
        shape = (depth, valid.shape[1])
        time = np.zeros(shape, np.int64)
        present = np.zeros(shape, bool)
        time[flat_k, flat_n] = flat_t
        present[flat_k, flat_n] = True
        # a run breaks where the next slot is not the next log step
        joined = np.zeros(shape, bool)  # slot k continues slot k - 1
        joined[1:] = present[1:] & (time[1:] == time[:-1] + 1)
        index = np.arange(depth)[:, None]
        start = np.maximum.accumulate(np.where(~joined, index, 0), axis=0)
        since = index - start
        ends = np.zeros(shape, bool)  # slot k is the last of its run
        ends[:-1] = present[:-1] & ~joined[1:]
        ends[-1] = present[-1]
        flipped = ends[::-1]
        stop = depth - 1 - np.maximum.accumulate(np.where(flipped, index, 0), axis=0)[::-1]
        left = np.where(present, stop - index, 0)
        return cls(time, present, since, left, flat_k, flat_n, flat_t)

    def pack(self, array: np.ndarray, dtype: Any = np.float64) -> np.ndarray:
        """``[T, N]`` -> ``[P, N]`` (0 in the empty slots)."""
        out = np.zeros(self.present.shape, dtype)
        out[self.flat_k, self.flat_n] = array[self.flat_t, self.flat_n]
        return out

    def unpack(self, packed: np.ndarray, into: np.ndarray) -> np.ndarray:
        """A copy of ``into`` ``[T, N]`` with its valid slots taken from ``packed`` ``[P, N]``."""
        out = into.copy()
        out[self.flat_t, self.flat_n] = packed[self.flat_k, self.flat_n].astype(into.dtype)
        return out


def _shift(array: np.ndarray, k: int) -> np.ndarray:
    """``out[i] = array[i + k]`` along axis 0, edges filled with the edge value (masked later)."""
    if k == 0:
        return array
    out = np.empty_like(array)
    if k > 0:
        out[:-k] = array[k:]
        out[-k:] = array[-1:]
    else:
        out[-k:] = array[:k]
        out[:-k] = array[:1]
    return out


def _smooth(values: np.ndarray, tracks: _Tracks, half: int) -> np.ndarray:
    """Centred moving average over ``2 r + 1`` slots of a run, ``r = min(half, since, left)``:
    symmetric, so a track moving at constant velocity is left as it is."""
    reach = np.minimum(np.minimum(tracks.since, tracks.left), half)
    total = values.copy()
    for k in range(1, half + 1):
        inside = reach >= k
        total += np.where(inside, _shift(values, k) + _shift(values, -k), 0.0)
    return np.where(tracks.present, total / (2 * reach + 1), 0.0)


def _velocity(
    x: np.ndarray, y: np.ndarray, tracks: _Tracks, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vx, vy) [m/s] by central differences inside runs (one-sided at their ends) and where
    it is known (the slot's run has at least two steps)."""
    ahead = tracks.left >= 1
    behind = tracks.since >= 1
    step_ahead = np.where(ahead, 1, 0)
    step_behind = np.where(behind, 1, 0)
    span = np.maximum(step_ahead + step_behind, 1) * dt
    velocities = []
    for values in (x, y):
        forward = np.where(ahead, _shift(values, 1), values)
        backward = np.where(behind, _shift(values, -1), values)
        velocities.append((forward - backward) / span)
    known = tracks.present & (ahead | behind)
    return velocities[0], velocities[1], known


def _nearest_known(known: np.ndarray, tracks: _Tracks) -> np.ndarray:
    """``[P, N]`` int64 slot of the nearest ``known`` slot in the same run (-1 where the run
    has none); the earlier one on a tie."""
    depth = known.shape[0]
    index = np.broadcast_to(np.arange(depth)[:, None], known.shape)
    run_start = index - tracks.since
    run_stop = index + tracks.left
    before = np.maximum.accumulate(np.where(known, index, -1), axis=0)
    before = np.where(before >= run_start, before, -1)
    flipped = np.where(known, index, depth)[::-1]
    after = np.minimum.accumulate(flipped, axis=0)[::-1]
    after = np.where(after <= run_stop, after, -1)
    use_after = (after >= 0) & ((before < 0) | (after - index < index - before))
    return np.where(tracks.present, np.where(use_after, after, before), -1)


def _per_agent(mask: np.ndarray) -> np.ndarray:
    """``[N]`` bool: the agent has a flagged slot."""
    return np.asarray(mask.any(axis=0), bool)


# -- the expert replay check --------------------------------------------------------------------


def replay_errors(
    log: DrivingLog, ids: Sequence[str] | None = None, *, kernel: EgoKernel | None = None
) -> np.ndarray:
    """``[len(ids)]`` float64 mean position error per step [m] of each agent's expert replay.

    What :class:`~emdp_drive.envs.task.DrivingTask` ``(log, ego=ids, terminations=())`` does
    when every episode (one per presence interval, pinned at its first step) is driven by
    ``task.expert_action()`` (:class:`~emdp_drive.baselines.reference.ExpertReplayPolicy`),
    measured as :func:`~emdp_drive.baselines.evaluation.run_episodes_batched` measures it, but
    over all agents at once without building the task (tested against it): the ego starts at
    the logged state, ``kernel.track`` picks the action, it goes through the normalised float32
    action and back, ``kernel.forward`` steps. An agent's error is its distance to the log summed
    over every replayed step of all its intervals, divided by their number (0 for an agent never
    valid for two consecutive steps).

    ``ids``: agent ids (default: every ``"vehicle"`` column). ``kernel``: default the task's
    default, a :class:`~emdp_drive.ego_kernel.KinematicBicycle` with ``lf = lr`` = half the
    median of the agents' median lengths and the log's dt.
    """
    if ids is None:
        columns = np.flatnonzero(np.asarray(log.agent_type) == "vehicle")
    else:
        columns = np.array([log.index_of(i) for i in ids], np.int64)
    if columns.size == 0:
        return np.zeros(0)
    valid = log.valid[:, columns]
    tracks = _Tracks.of(valid)
    if kernel is None:
        length = tracks.pack(log.length[:, columns])
        counts = valid.sum(axis=0)
        sizes = np.where(tracks.present, length, np.nan)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # agents never valid: all NaN
            medians = np.nanmedian(sizes, axis=0)
        medians = medians[counts > 0]
        half = float(np.median(medians)) / 2 if medians.size else 2.5
        kernel = KinematicBicycle(BicycleParams(lf=half, lr=half, dt=log.dt))
    if abs(float(kernel.dt) - log.dt) > 1e-9:
        raise ConfigError(
            f"replay_errors: kernel dt {kernel.dt} s differs from the log dt {log.dt} s; build "
            "the kernel with BicycleParams(dt=log.dt)"
        )
    states = np.stack(
        [tracks.pack(getattr(log, name)[:, columns]) for name in ("x", "y", "heading", "speed")],
        axis=-1,
    )  # [P, M, 4] float64 from the log's own dtypes, as the demonstrations hold them
    depth = states.shape[0]
    error = np.zeros(columns.size)
    steps = np.zeros(columns.size, np.int64)
    state = states[0].copy()
    for k in range(depth - 1):
        target = states[k + 1]
        step = tracks.left[k] >= 1  # slot k + 1 is the next log step of the same run
        after = tracks.left[k] >= 2
        following = states[k + 2] if k + 2 < depth else target
        following = np.where(after[:, None], following, target)
        physical = kernel.track(state, target, following, ~after)
        # the task's path: normalised float32 policy action, then its physical scaling
        physical = kernel.scale_action(kernel.normalise_action(physical).astype(np.float32))
        moved = kernel.forward(state, physical)
        distance = np.hypot(moved[:, 0] - target[:, 0], moved[:, 1] - target[:, 1])
        error += np.where(step, distance, 0.0)
        steps += step
        state = np.where(step[:, None], moved, target)  # a new run starts at the logged state
    return error / np.maximum(steps, 1)


# -- cleaning ------------------------------------------------------------------------------------


def _kind_report(mask_agents: np.ndarray, steps: int, ids: np.ndarray, limit: int) -> dict:
    chosen = np.flatnonzero(mask_agents)
    return {
        "agents": int(chosen.size),
        "steps": int(steps),
        "ids": [str(i) for i in ids[chosen[:limit]]],
    }


def _static_heading(heading: np.ndarray, present: np.ndarray) -> np.ndarray:
    """``[N]`` one heading per agent: the axis of its headings (mean of doubled angles, blind to
    flips by pi), pointing the way most of them point; an agent whose headings are all equal
    keeps that value exactly."""
    weight = present.astype(np.float64)
    axis = 0.5 * np.arctan2(
        (np.sin(2 * heading) * weight).sum(0), (np.cos(2 * heading) * weight).sum(0)
    )
    along = ((np.cos(heading - axis[None]) >= 0) & present).sum(0)
    against = (present.sum(0)) - along
    chosen = wrap_angle(np.where(against > along, axis + np.pi, axis))
    first = heading[0]
    same = np.all((heading == first[None]) | ~present, axis=0)
    return np.where(same, first, chosen)


def _masked_median(values: np.ndarray, present: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # columns with no valid step
        median = np.nanmedian(np.where(present, values, np.nan), axis=0)
    return np.where(np.isfinite(median), median, 0.0)


def _overlaps(log: DrivingLog, limit: int) -> dict:
    """Pairs of valid agents whose boxes overlap at the same step, tested in chunks of steps
    over the agents present in each chunk (the memory of a few million pairs)."""
    valid = log.valid
    num_steps = valid.shape[0]
    per_step = valid.sum(axis=1)
    pair_steps = 0
    involved = np.zeros(log.num_vehicles, bool)
    pairs: set[tuple[int, int]] = set()
    start = 0
    while start < num_steps:
        stop = start + 1
        widest = max(int(per_step[start]), 1)
        while stop < num_steps:
            widest = max(widest, int(per_step[stop]))
            if (stop + 1 - start) * widest * widest > _PAIR_BUDGET:
                break
            stop += 1
        window = slice(start, stop)
        columns = np.flatnonzero(valid[window].any(axis=0))
        start = stop
        if columns.size < 2:
            continue
        first, second = np.triu_indices(columns.size, 1)
        a, b = columns[first], columns[second]
        both = valid[window][:, a] & valid[window][:, b]
        t_local, pair = np.nonzero(both)
        if t_local.size == 0:
            continue
        t = t_local + window.start
        i, j = a[pair], b[pair]
        reach = 0.5 * (
            np.hypot(log.length[t, i], log.width[t, i])
            + np.hypot(log.length[t, j], log.width[t, j])
        )
        near = np.hypot(log.x[t, i] - log.x[t, j], log.y[t, i] - log.y[t, j]) < reach
        t, i, j = t[near], i[near], j[near]
        hit = boxes_overlap(
            log.x[t, i],
            log.y[t, i],
            log.heading[t, i].astype(np.float64),
            log.length[t, i],
            log.width[t, i],
            log.x[t, j],
            log.y[t, j],
            log.heading[t, j].astype(np.float64),
            log.length[t, j],
            log.width[t, j],
        )
        pair_steps += int(hit.sum())
        involved[i[hit]] = True
        involved[j[hit]] = True
        pairs.update(zip(i[hit].tolist(), j[hit].tolist(), strict=True))
    listed = sorted(pairs)[:limit]
    return {
        "agents": int(involved.sum()),
        "steps": pair_steps,
        "pairs": len(pairs),
        "ids": [f"{log.ids[i]}|{log.ids[j]}" for i, j in listed],
    }


def _replay_summary(errors: np.ndarray, tolerance: float) -> dict:
    if errors.size == 0:
        return {"egos": 0, "passed": 0, "mean_error": 0.0, "max_error": 0.0}
    return {
        "egos": int(errors.size),
        "passed": int((errors <= tolerance).sum()),
        "mean_error": float(errors.mean()),
        "max_error": float(errors.max()),
    }


def clean_log(log: DrivingLog, config: CleaningConfig | None = None) -> DrivingLog:
    """A new log with speeds and headings repaired, static agents frozen, broken agents flagged
    (see the module docstring for each rule and :class:`CleaningConfig` for the thresholds).

    ``metadata["cleaning"]`` is a JSON-ready report: per kind (``"speed"``, ``"heading"``,
    ``"static"``, ``"broken"``, ``"overlaps"``) the number of ``agents`` and ``steps`` changed
    or flagged and the first ``ids``; ``"changed_steps"`` (valid slots whose values changed),
    ``"replay"`` (the expert replay check of the vehicles before and after cleaning: ``egos``,
    ``passed``, ``mean_error`` and ``max_error`` [m], ``max_error_kept`` over the egos not
    broken), ``"already_cleaned"`` and the ``"config"``. With ``config.mark``,
    ``metadata["static_agents"]`` and ``metadata["broken_agents"]`` list those ids.
    """
    config = CleaningConfig() if config is None else config
    if not isinstance(config, CleaningConfig):
        raise ConfigError(
            f"clean_log: 'config' must be a CleaningConfig or None, got {type(config).__name__}"
        )
    if not isinstance(log, DrivingLog):
        raise ConfigError(f"clean_log: 'log' must be a DrivingLog, got {type(log).__name__}")
    source = str(
        log.metadata.get("path") or log.metadata.get("file") or log.metadata.get("source", "log")
    )
    dt = float(log.dt)
    limit = config.max_ids
    tracks = _Tracks.of(log.valid)
    present = tracks.present
    kinds = np.asarray(log.agent_type)
    kinematic = np.isin(kinds, KINEMATIC_TYPES)[None, :]

    x = tracks.pack(log.x)
    y = tracks.pack(log.y)
    heading = tracks.pack(log.heading, np.float32).astype(np.float64)
    speed = tracks.pack(log.speed, np.float32).astype(np.float64)
    length = tracks.pack(log.length)
    width = tracks.pack(log.width)

    # static: every valid position within static_distance of the agent's median position
    count = present.sum(axis=0)
    median_x = _masked_median(x, present)
    median_y = _masked_median(y, present)
    radius = np.where(present, np.hypot(x - median_x, y - median_y), 0.0).max(axis=0, initial=0.0)
    static = (count >= 2) & (radius <= config.static_distance)
    moving = kinematic & ~static[None, :]

    # displacement speed and direction of the smoothed track
    half = max(0, math.floor((config.smoothing / dt - 1) / 2 + 0.5))  # 2 half + 1 steps
    smooth_x = _smooth(x, tracks, half)
    smooth_y = _smooth(y, tracks, half)
    vx, vy, known = _velocity(smooth_x, smooth_y, tracks, dt)
    displacement_speed = np.hypot(vx, vy)
    direction = np.arctan2(vy, vx)

    # speed
    speed_bad = (
        moving & known & (np.abs(np.abs(speed) - displacement_speed) > config.speed_tolerance)
    )
    new_speed = np.where(
        speed_bad, np.where(speed < 0, -displacement_speed, displacement_speed), speed
    )
    # heading: the direction of motion (turned by pi where the speed is negative)
    motion_heading = wrap_angle(np.where(new_speed < 0, direction + np.pi, direction))
    directed = moving & known & (displacement_speed >= config.min_heading_speed)
    heading_bad = directed & (
        np.abs(wrap_angle(heading - motion_heading)) > config.heading_tolerance
    )
    new_heading = np.where(heading_bad, motion_heading, heading)
    # a car turns only while it moves: where it is too slow for its direction to be known, its
    # heading is the one at the nearest step of the same run where it was known
    nearest = _nearest_known(directed, tracks)
    reference = np.take_along_axis(new_heading, np.maximum(nearest, 0), axis=0)
    slow_bad = (
        moving
        & ~directed
        & (nearest >= 0)
        & (np.abs(wrap_angle(heading - reference)) > config.heading_tolerance)
    )
    heading_bad |= slow_bad
    new_heading = np.where(slow_bad, reference, new_heading)

    # static agents: one pose, one box, standing still
    frozen = static[None, :] & present
    if static.any():
        rest_heading = _static_heading(heading, present)
        pose = {
            "x": median_x,
            "y": median_y,
            "heading": rest_heading,
            "speed": np.zeros_like(median_x),
            "length": _masked_median(length, present),
            "width": _masked_median(width, present),
        }
    else:
        pose = {}
    originals = {
        "x": x,
        "y": y,
        "heading": heading,
        "speed": speed,
        "length": length,
        "width": width,
    }
    repaired = {
        "x": x,
        "y": y,
        "heading": new_heading,
        "speed": new_speed,
        "length": length,
        "width": width,
    }
    for name, value in pose.items():
        repaired[name] = np.where(frozen, value[None, :], repaired[name])
    # what storage keeps: headings and speeds are float32 in a log
    storage = {name: getattr(log, name).dtype for name in originals}
    changed_slot = np.zeros(present.shape, bool)
    for name in originals:
        before = originals[name].astype(storage[name])
        after = repaired[name].astype(storage[name])
        changed_slot |= present & (before != after)
    static_changed = frozen & changed_slot

    # broken, by kinematics no car can do (vehicles and cyclists that are not static)
    inside = present & (tracks.left >= 1)  # slot k and k + 1 are consecutive steps
    raw_speed = np.hypot(_shift(x, 1) - x, _shift(y, 1) - y) / dt
    jump = moving & inside & (raw_speed > config.max_speed)
    accel = np.abs(_shift(displacement_speed, 1) - displacement_speed) / dt
    hard = moving & inside & known & _shift(known, 1) & (accel > config.max_accel)
    turning = directed & _shift(directed, 1) & inside
    yaw_rate = np.abs(wrap_angle(_shift(direction, 1) - direction)) / dt
    spin = turning & (yaw_rate > config.max_yaw_rate)
    kinematic_bad = jump | hard | spin
    broken = _per_agent(kinematic_bad)

    if config.repair and changed_slot.any():
        fields: dict[str, Any] = {
            name: tracks.unpack(repaired[name], getattr(log, name)) for name in originals
        }
        cleaned = replace(log, **fields)
    else:
        cleaned = log

    vehicles = np.flatnonzero(kinds == "vehicle")
    replay: dict[str, Any] = {"tolerance": config.replay_tolerance, "checked": False}
    replay_bad = np.zeros(log.num_vehicles, bool)
    if config.check_replay and vehicles.size:
        vehicle_ids = [str(log.ids[n]) for n in vehicles]
        errors = replay_errors(cleaned, vehicle_ids)
        before = errors if cleaned is log else replay_errors(log, vehicle_ids)
        replay_bad[vehicles] = errors > config.replay_tolerance
        kept = ~(replay_bad | broken)[vehicles]
        replay = {
            "tolerance": config.replay_tolerance,
            "checked": True,
            "before": _replay_summary(before, config.replay_tolerance),
            "after": _replay_summary(errors, config.replay_tolerance),
            "max_error_kept": float(errors[kept].max(initial=0.0)),
        }
    broken |= replay_bad

    report: dict[str, Any] = {
        "already_cleaned": "cleaning" in log.metadata,
        "repaired": bool(config.repair),
        "changed_steps": int(changed_slot.sum()) if config.repair else 0,
        "speed": _kind_report(_per_agent(speed_bad), int(speed_bad.sum()), log.ids, limit),
        "heading": _kind_report(_per_agent(heading_bad), int(heading_bad.sum()), log.ids, limit),
        "static": {
            **_kind_report(static, int(static_changed.sum()), log.ids, limit),
            "changed_agents": int(_per_agent(static_changed).sum()),
        },
        "broken": {
            **_kind_report(broken, int(count[broken].sum()), log.ids, limit),
            "kinematic": int(_per_agent(kinematic_bad).sum()),
            "jump_steps": int(jump.sum()),
            "accel_steps": int(hard.sum()),
            "yaw_rate_steps": int(spin.sum()),
            "replay": int(replay_bad.sum()),
        },
        "overlaps": _overlaps(cleaned, limit),
        "replay": replay,
        "config": asdict(config),
    }
    metadata = dict(log.metadata)
    metadata["cleaning"] = report
    if config.mark:
        metadata["static_agents"] = [str(i) for i in log.ids[static]]
        metadata["broken_agents"] = [str(i) for i in log.ids[broken]]
    out = replace(cleaned, metadata=metadata)
    try:
        out.validate(source)
    except LogFormatError as exc:  # a repair beyond the limits would be our bug: say where
        raise LogFormatError(f"{exc} (after clean_log; pass clean=False to read it raw)") from None
    return out
