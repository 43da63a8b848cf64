"""A log's replay: :func:`to_demonstrations` makes any of a log's vehicles the responsive ego
of a demonstration and replays all the others as they were logged.

Above the logs and their readers: a log is a :class:`~emdp_drive.driving_log.DrivingLog` (its
``.npz`` format there too), a path is read by :func:`~emdp_drive.sources.detect.load_log`, the
egos are chosen by :mod:`emdp_drive.egos`. Those names are importable from here as well.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np

from ._atomic import atomic_savez
from .core import Demonstrations
from .driving_log import AGENT_TYPES, FORMAT_VERSION, DrivingLog, npy_header
from .egos import EgoSpec, check_ego_spec, check_keys_match, ego_columns
from .errors import ConfigError
from .sources.detect import as_log, load_log

__all__ = [
    "AGENT_TYPES",
    "FORMAT_VERSION",
    "REPLAY_FIELDS",
    "RESPONSIVE_FIELDS",
    "DrivingLog",
    "atomic_savez",
    "load_log",
    "npy_header",
    "packed_replay",
    "to_demonstrations",
]

RESPONSIVE_FIELDS = ("x", "y", "heading", "speed")
"""Components of the ego's responsive state ``s_r`` in a driving demonstration, in order."""

REPLAY_FIELDS = ("x", "y", "heading", "speed", "length", "width", "valid")
"""Arrays of the replayed part ``s_u`` of a driving demonstration (each ``[T, N]``)."""


def packed_replay(demos: Demonstrations) -> np.ndarray | None:
    """The packed ``[S, T, N, 8]`` float64 block behind the replay of demonstrations made by
    :func:`to_demonstrations` (channels :data:`REPLAY_FIELDS` without ``valid``, then cos and
    sin of the heading; ``demos.unresponsive`` holds views of it), or None for demonstrations
    packed otherwise. The compiled step reads the block in place."""
    block = demos.unresponsive.get("x")
    if not isinstance(block, np.ndarray) or block.ndim != 3:
        return None
    base = block.base
    if not isinstance(base, np.ndarray) or base.dtype != np.float64:
        return None
    if base.ndim == 4:
        return base if base.shape[-1] == 8 and base.flags.c_contiguous else None
    # to_demonstrations' cache-line-aligned block: a [S, T, N, 8] view into a flat buffer
    shape, start = (*block.shape, 8), block.ctypes.data - base.ctypes.data
    count = math.prod(shape)
    if base.ndim != 1 or not base.flags.c_contiguous or start < 0 or start % 8:
        return None
    if start // 8 + count > base.size:
        return None
    packed = base[start // 8 : start // 8 + count].reshape(shape)
    return packed if packed[..., 0].strides == block.strides else None


def _aligned_zeros(shape: tuple[int, ...], align: int = 64) -> np.ndarray:
    """float64 zeros of ``shape`` whose first element sits on an ``align``-byte boundary (a
    view into a slightly larger flat buffer), so that each 64-byte replay record is one cache
    line rather than two (NumPy aligns its buffers to 16 bytes)."""
    count = math.prod(shape)
    raw = np.zeros(count + align // 8, np.float64)
    skip = (-raw.ctypes.data % align) // 8
    return raw[skip : skip + count].reshape(shape)


def to_demonstrations(
    logs: Sequence[DrivingLog | str | os.PathLike[str]] | DrivingLog | str | os.PathLike[str],
    ego: EgoSpec = None,
    *,
    window: int | None = None,
    stride: int | None = None,
    min_length: int = 2,
) -> Demonstrations:
    """Driving demonstrations from one or more logs.

    Each ego's maximal presence interval becomes one episode (split into windows of ``window``
    steps every ``stride`` steps when given; a shorter tail window is kept if it has at least
    ``min_length`` steps). ``ego`` is chosen per log (:func:`emdp_drive.egos.ego_columns`): None
    (each log's default ego, else column 0), ``"interest"`` (the dataset's own agents of
    interest), ``"moving"``, ``"all"`` (every road user present for at least ``min_length``
    steps), a vehicle id or column or a list of them (the same in every log), ``{log: ids}``, a
    list with one entry per log, or a predicate ``log -> ids | [N] bool``.

    Layout: responsive ``[E, T, 4]`` float64 = (x [m], y [m], heading [rad], speed [m/s]) of the
    ego; unresponsive = the logs' ``[T, N]`` arrays (:data:`REPLAY_FIELDS`), padded to a common
    ``[S, T_max, N_max]`` and shared by every episode of a log, with the ego's own column hidden
    by ``self_index``; the float fields are float64 views of one ``[S, T_max, N_max, 8]`` block; ``episode_info``: ``ego_length`` [E] [m], ``ego_width`` [E] [m],
    ``log_index`` [E], ``ego_column`` [E], ``start_step`` [E] (the log step of episode step 0).
    """
    items = [logs] if isinstance(logs, (DrivingLog, str, os.PathLike)) else list(logs)
    loaded: list[DrivingLog] = [as_log(item) for item in items]
    if not loaded:
        raise ConfigError(
            "to_demonstrations: 'logs' is empty; pass at least one DrivingLog or path"
        )
    for name, value in (("window", window), ("stride", stride), ("min_length", min_length)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, (int, np.integer))
        ):
            raise ConfigError(
                f"to_demonstrations: {name!r} must be an integer number of steps, got "
                f"{type(value).__name__} {value!r}"
            )
    if min_length < 2:
        raise ConfigError(f"to_demonstrations: 'min_length' must be >= 2, got {min_length}")
    if window is not None and window < 2:
        raise ConfigError(f"to_demonstrations: 'window' must be >= 2 steps, got {window}")
    stride = window if stride is None else stride
    if stride is not None and stride < 1:
        raise ConfigError(f"to_demonstrations: 'stride' must be >= 1, got {stride}")
    dts = {round(log.dt, 9) for log in loaded}
    if len(dts) > 1:
        raise ConfigError(
            f"to_demonstrations: logs have different dt {sorted(dts)}; resample them to one dt "
            "with DrivingLog.resample"
        )

    episodes: list[tuple[int, int, int, int]] = []  # (log, column, start, stop)
    check_ego_spec(ego)
    check_keys_match(loaded, ego)
    for log_index, log in enumerate(loaded):
        columns = ego_columns(log, ego, index=log_index, count=len(loaded))
        for column in columns:
            for start, stop in log.presence_intervals(column):
                if window is None:
                    pieces = [(start, stop)]
                else:
                    assert stride is not None
                    pieces = [(a, min(a + window, stop)) for a in range(start, stop - 1, stride)]
                episodes.extend((log_index, column, a, b) for a, b in pieces if b - a >= min_length)
    if not episodes:
        raise ConfigError(
            f"to_demonstrations: no ego with at least {min_length} consecutive valid steps "
            f"(ego={ego!r}); a one-step log or a vehicle seen once cannot make an episode"
        )

    num_steps = max(log.num_steps for log in loaded)
    num_vehicles = max(log.num_vehicles for log in loaded)
    # one packed float64 [S, T, N, 8] block (x, y, heading, speed, length, width, then cos and
    # sin of the heading for the compiled step) whose first six fields are exposed as views,
    # aligned so the compiled step reads a vehicle from one cache line
    packed = _aligned_zeros((len(loaded), num_steps, num_vehicles, len(REPLAY_FIELDS) + 1))
    packed[..., 4:6] = 1.0  # finite box sizes for padding vehicles
    valid = np.zeros((len(loaded), num_steps, num_vehicles), bool)
    for index, log in enumerate(loaded):
        for k, name in enumerate(REPLAY_FIELDS[:-1]):
            packed[index, : log.num_steps, : log.num_vehicles, k] = getattr(log, name)
        valid[index, : log.num_steps, : log.num_vehicles] = log.valid
    packed[..., 6] = np.cos(packed[..., 2])
    packed[..., 7] = np.sin(packed[..., 2])
    unresponsive = {name: packed[..., k] for k, name in enumerate(REPLAY_FIELDS[:-1])}
    unresponsive["valid"] = valid

    max_len = max(b - a for _, _, a, b in episodes)
    responsive = np.zeros((len(episodes), max_len, len(RESPONSIVE_FIELDS)), np.float64)
    lengths = np.zeros(len(episodes), np.int64)
    info: dict[str, np.ndarray] = {
        key: np.zeros(len(episodes), dtype)
        for key, dtype in (
            ("ego_length", np.float32),
            ("ego_width", np.float32),
            ("log_index", np.int64),
            ("ego_column", np.int64),
            ("start_step", np.int64),
        )
    }
    for e, (log_index, column, start, stop) in enumerate(episodes):
        log = loaded[log_index]
        span = slice(start, stop)
        n = stop - start
        for k, name in enumerate(RESPONSIVE_FIELDS):
            responsive[e, :n, k] = getattr(log, name)[span, column]
            responsive[e, n:, k] = responsive[e, n - 1, k]  # finite padding, never read
        lengths[e] = n
        info["ego_length"][e] = float(np.median(log.length[span, column]))
        info["ego_width"][e] = float(np.median(log.width[span, column]))
        info["log_index"][e] = log_index
        info["ego_column"][e] = column
        info["start_step"][e] = start
    return Demonstrations(
        responsive=responsive,
        lengths=lengths,
        unresponsive=unresponsive,
        source=info["log_index"],
        offset=info["start_step"],
        episode_info=info,
        self_index=info["ego_column"],
    )
