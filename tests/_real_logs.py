"""Real recordings shared by the source tests, made once per test process.

SUMO and highway-env runs are short (a few seconds of CPU in all) and cached with
``functools.cache``; the FCD files SUMO wrote are kept in a temporary folder removed at exit, so
tests can compare the converted log with SUMO's own numbers. Also: a small oriented-box
separating-axis test and the inverse-then-forward replay of one vehicle.
"""

from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from emdp_drive.ego_kernel import BicycleParams, KinematicBicycle
from emdp_drive.log_replay import DrivingLog

SUMO_SECONDS = {"highway": 40.0, "onramp": 40.0, "grid": 30.0}
"""Recorded seconds per shipped scenario."""
HIGHWAY_ENV_SECONDS = 10.0
HIGHWAY_ENV_CONFIG = {"vehicles_count": 15}


@functools.cache
def cache_dir() -> Path:
    folder = Path(tempfile.mkdtemp(prefix="emdp_real_logs_"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


@functools.cache
def sumo_recording(scenario: str = "highway", seed: int = 0) -> tuple[DrivingLog, Path]:
    """(log, path of SUMO's FCD) of a real SUMO run of a shipped scenario."""
    from emdp_drive.sources.sumo import record_sumo

    fcd = cache_dir() / f"{scenario}_{seed}.fcd.xml"
    log = record_sumo(scenario, SUMO_SECONDS[scenario], seed, fcd_out=fcd)
    return log, fcd


def sumo_log(scenario: str = "highway", seed: int = 0) -> DrivingLog:
    return sumo_recording(scenario, seed)[0]


@functools.cache
def raw_fcd(path: Path) -> dict[str, np.ndarray]:
    """SUMO's own values, read independently of the reader under test (small files only):
    ``step [R], id [R], x, y (front bumper), angle [deg], speed`` per ``<vehicle>`` record."""
    records: dict[str, list] = {k: [] for k in ("step", "id", "x", "y", "angle", "speed")}
    root = ET.parse(path).getroot()
    for step, timestep in enumerate(root.iter("timestep")):
        for vehicle in timestep.iter("vehicle"):
            records["step"].append(step)
            records["id"].append(vehicle.get("id"))
            for key in ("x", "y", "angle", "speed"):
                records[key].append(float(vehicle.get(key)))
    return {k: np.asarray(v) for k, v in records.items()}


@functools.cache
def highway_env_log(
    env_id: str = "highway-v0", seed: int = 0, seconds: float = HIGHWAY_ENV_SECONDS
) -> DrivingLog:
    from emdp_drive.sources.highway_env import record_highway_env

    config = HIGHWAY_ENV_CONFIG if env_id == "highway-v0" else {}
    return record_highway_env(env_id, seconds, seed, config=config)


# -- kinematics -----------------------------------------------------------------------------------


def bicycle_for(log: DrivingLog, column: int) -> KinematicBicycle:
    """The kernel for one vehicle: lf = lr = L/2, dt = log.dt, generous limits (the logs' own
    accelerations and steering are what we replay, not what we limit)."""
    length = float(np.median(log.length[log.valid[:, column], column]))
    return KinematicBicycle(
        BicycleParams(
            lf=length / 2, lr=length / 2, dt=log.dt, max_accel=10.0, max_brake=10.0, max_steer=1.2
        )
    )


def states(log: DrivingLog, column: int) -> np.ndarray:
    """``[T, 4]`` (x, y, heading, speed) of one vehicle, float64."""
    return np.stack(
        [
            log.x[:, column],
            log.y[:, column],
            log.heading[:, column].astype(np.float64),
            log.speed[:, column].astype(np.float64),
        ],
        axis=-1,
    )


def one_step_replay(log: DrivingLog, column: int, match: str = "position") -> dict[str, np.ndarray]:
    """For every pair of consecutive valid steps: the inverse kernel's action from the logged
    state to the next logged state, then one forward step. Returns per-step ``position_error``
    [m], ``heading_error`` [rad], the logged speed change ``speed_change`` [m/s] and
    ``reachable``."""
    kernel = bicycle_for(log, column)
    state = states(log, column)
    pair = log.valid[:-1, column] & log.valid[1:, column]
    now, nxt = state[:-1][pair], state[1:][pair]
    inverse = kernel.inverse(now, nxt, match=match)
    stepped = kernel.forward(now, inverse.action)
    heading_error = np.abs((stepped[:, 2] - nxt[:, 2] + np.pi) % (2 * np.pi) - np.pi)
    return {
        "position_error": np.hypot(stepped[:, 0] - nxt[:, 0], stepped[:, 1] - nxt[:, 1]),
        "heading_error": heading_error,
        "speed_change": np.abs(nxt[:, 3] - now[:, 3]),
        "reachable": inverse.reachable,
    }


def closed_loop_replay(log: DrivingLog, column: int) -> np.ndarray:
    """The expert replay of one vehicle in the eMDP: from its first logged state, each step's
    action is the inverse kernel from the *simulated* state to the next logged position
    (``match="position"``), stepped forward. ``[T, 4]`` simulated states over its first
    presence interval (rows outside it repeat the logged ones).

    The speed target is the logged *displacement* speed of the following step,
    ``|p[t+2] - p[t+1]| / dt``: SUMO's default (Euler) update moves a vehicle by its *new*
    speed, ``p[t+1] = p[t] + v[t+1] dt``, while the kernel moves by the current one, so
    tracking SUMO's speed column would leave the replay lagging by ``(v_end - v_start) dt``.
    """
    kernel = bicycle_for(log, column)
    logged = states(log, column)
    start, stop = log.presence_intervals(column)[0]
    displacement = np.hypot(np.diff(logged[:, 0]), np.diff(logged[:, 1])) / log.dt
    simulated = logged.copy()
    simulated[start, 3] = displacement[start]
    for t in range(start, stop - 1):
        target_speed = displacement[t + 1] if t + 2 < stop else logged[t + 1, 3]
        action = kernel.inverse(
            simulated[t : t + 1],
            logged[t + 1 : t + 2],
            match="position",
            next_speed=np.array([target_speed]),
        )
        simulated[t + 1] = kernel.forward(simulated[t : t + 1], action.action)[0]
    return simulated


# -- oriented boxes -------------------------------------------------------------------------------


def box_corners(x, y, heading, length, width) -> np.ndarray:
    """``[..., 4, 2]`` corners [m] of oriented boxes centred at (x, y)."""
    x, y, heading, length, width = (
        np.asarray(a, np.float64) for a in (x, y, heading, length, width)
    )
    cos, sin = np.cos(heading)[..., None], np.sin(heading)[..., None]
    along = np.array([0.5, 0.5, -0.5, -0.5]) * length[..., None]
    across = np.array([0.5, -0.5, -0.5, 0.5]) * width[..., None]
    return np.stack(
        [x[..., None] + cos * along - sin * across, y[..., None] + sin * along + cos * across],
        axis=-1,
    )


def boxes_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Separating-axis test of corner sets ``[..., 4, 2]``: True where the boxes share area
    (touching edges count as separate)."""
    separated = np.zeros(np.broadcast_shapes(a.shape[:-2], b.shape[:-2]), bool)
    for box in (a, b):
        for k in range(2):
            edge = box[..., k + 1, :] - box[..., k, :]
            axis = np.stack([-edge[..., 1], edge[..., 0]], axis=-1)[..., None, :]
            pa = (a * axis).sum(-1)
            pb = (b * axis).sum(-1)
            separated |= (pa.max(-1) <= pb.min(-1)) | (pb.max(-1) <= pa.min(-1))
    return ~separated


def overlapping_pairs(log: DrivingLog, *, reference: bool = False) -> np.ndarray:
    """``[K, 3]`` (step, i, j) of every pair of valid vehicles whose boxes overlap, by
    :func:`emdp_drive.geometry.boxes_overlap` (``reference=True``: by the corner-projection
    test above, written independently)."""
    i, j = np.triu_indices(log.num_vehicles, 1)
    both = log.valid[:, i] & log.valid[:, j]
    if reference:
        corners = box_corners(log.x, log.y, log.heading, log.length, log.width)  # [T, N, 4, 2]
        hit = boxes_overlap(corners[:, i], corners[:, j])
    else:
        from emdp_drive.geometry import boxes_overlap as project_overlap

        pose = [log.x, log.y, log.heading.astype(np.float64), log.length, log.width]
        hit = project_overlap(*(a[:, i] for a in pose), *(a[:, j] for a in pose))
    steps, pairs = np.nonzero(hit & both)
    return np.stack([steps, i[pairs], j[pairs]], axis=-1)
