"""A log's replay: :func:`to_demonstrations` makes any of a log's vehicles the responsive ego
of a demonstration and replays all the others as they were logged.

Above the logs and their readers: a log is a :class:`~emdp_drive.driving_log.DrivingLog` (its
``.npz`` format there too), a path is read by :func:`~emdp_drive.sources.detect.load_log`, the
egos are chosen by :mod:`emdp_drive.egos`. Those names are importable from here as well.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ._atomic import atomic_savez
from .core import Demonstrations
from .driving_log import AGENT_TYPES, FORMAT_VERSION, LOG_BUILD_CELL_BYTES, DrivingLog, npy_header
from .egos import EgoSpec, check_ego_spec, check_keys_match, ego_columns
from .errors import ConfigError
from .fields import (
    REPLAY_CHANNELS,
    REPLAY_COS,
    REPLAY_FIELDS,
    REPLAY_HEADING,
    REPLAY_LENGTH,
    REPLAY_SIN,
    REPLAY_WIDTH,
    REPLAY_X,
    RESPONSIVE_FIELDS,
)
from .limits import require_memory
from .sources.detect import as_log, load_log

__all__ = [
    "AGENT_TYPES",
    "EPISODE_BYTES",
    "EPISODE_STEP_BYTES",
    "FORMAT_VERSION",
    "LOG_BUILD_CELL_BYTES",
    "REPLAY_CELL_BYTES",
    "REPLAY_FIELDS",
    "RESPONSIVE_FIELDS",
    "DemonstrationShape",
    "DrivingLog",
    "atomic_savez",
    "check_demonstration_memory",
    "load_log",
    "npy_header",
    "packed_replay",
    "to_demonstrations",
]

_CHANNELS = len(REPLAY_CHANNELS)
"""Channels of the packed replay block (8)."""


def packed_replay(demos: Demonstrations) -> np.ndarray | None:
    """The packed ``[S, T, N, 8]`` float64 block behind the replay of demonstrations made by
    :func:`to_demonstrations` (channels :data:`~emdp_drive.fields.REPLAY_CHANNELS`: those of
    :data:`REPLAY_FIELDS` without ``valid``, then cos and sin of the heading;
    ``demos.unresponsive`` holds views of it), or None for demonstrations packed otherwise. The
    compiled step reads the block in place."""
    block = demos.unresponsive.get("x")
    if not isinstance(block, np.ndarray) or block.ndim != 3:
        return None
    base = block.base
    if not isinstance(base, np.ndarray) or base.dtype != np.float64:
        return None
    if base.ndim == 4:
        return base if base.shape[-1] == _CHANNELS and base.flags.c_contiguous else None
    # to_demonstrations' cache-line-aligned block: a [S, T, N, 8] view into a flat buffer
    shape = (*block.shape, _CHANNELS)
    start = block.ctypes.data - base.ctypes.data - REPLAY_X * 8  # where the block begins
    count = math.prod(shape)
    if base.ndim != 1 or not base.flags.c_contiguous or start < 0 or start % 8:
        return None
    if start // 8 + count > base.size:
        return None
    packed = base[start // 8 : start // 8 + count].reshape(shape)
    return packed if packed[..., REPLAY_X].strides == block.strides else None


def _aligned_zeros(shape: tuple[int, ...], align: int = 64) -> np.ndarray:
    """float64 zeros of ``shape`` whose first element sits on an ``align``-byte boundary (a
    view into a slightly larger flat buffer), so that each 64-byte replay record is one cache
    line rather than two (NumPy aligns its buffers to 16 bytes)."""
    count = math.prod(shape)
    raw = np.zeros(count + align // 8, np.float64)
    skip = (-raw.ctypes.data % align) // 8
    return raw[skip : skip + count].reshape(shape)


REPLAY_CELL_BYTES = _CHANNELS * 8 + 1 + 8
"""Bytes [B] of one replay cell (one step of one vehicle column of one log, padded to the
longest log and the widest): the packed float64 record (x, y, heading, speed, length, width,
cos, sin), the valid flag, and the float64 temporary of the cos/sin fill."""
EPISODE_STEP_BYTES = len(RESPONSIVE_FIELDS) * 8
"""Bytes [B] of one step of one episode: the expert's float64 (x, y, heading, speed)."""
EPISODE_BYTES = 160
"""Bytes [B] of one episode besides its steps: its length and ``episode_info`` (40 B) and the
(log, column, start, stop) tuple that plans it while the arrays are filled (~120 B)."""


@dataclass(frozen=True, slots=True)
class DemonstrationShape:
    """The sizes of the demonstrations :func:`to_demonstrations` is about to allocate.

    Attributes:
        num_logs: S, the logs.
        num_steps: T, steps of the longest log.
        num_vehicles: N, vehicle columns of the widest log.
        num_episodes: E, episodes (windows) over all egos.
        max_length: L, steps of the longest episode.
        dt: the logs' step [s].
    """

    num_logs: int
    num_steps: int
    num_vehicles: int
    num_episodes: int
    max_length: int
    dt: float

    @property
    def replay_cells(self) -> int:
        """S x T x N, the cells of the replay block."""
        return self.num_logs * self.num_steps * self.num_vehicles

    @property
    def nbytes(self) -> int:
        """Bytes [B] the demonstrations take while they are built (an estimate on the high
        side): ``S T N x REPLAY_CELL_BYTES`` (73 B) ``+ E x (L x EPISODE_STEP_BYTES`` (32 B)
        ``+ EPISODE_BYTES`` (160 B)``)``."""
        episode = self.max_length * EPISODE_STEP_BYTES + EPISODE_BYTES
        return self.replay_cells * REPLAY_CELL_BYTES + self.num_episodes * episode

    def describe(self) -> str:
        """``"E episodes of up to L steps, S logs x T steps x N vehicles"``."""
        return (
            f"{self.num_episodes} episodes of up to {self.max_length} steps, "
            f"{self.num_logs} logs x {self.num_steps} steps x {self.num_vehicles} vehicles"
        )


def check_demonstration_memory(shape: DemonstrationShape) -> None:
    """The default memory check of :func:`to_demonstrations`: refuse demonstrations whose
    :attr:`DemonstrationShape.nbytes` exceed this machine's memory
    (:func:`~emdp_drive.limits.require_memory`)."""
    require_memory(
        shape.nbytes,
        f"to_demonstrations: {shape.describe()}",
        "use fewer logs or egos, a larger 'stride' or a smaller 'window'",
    )


def _windows(
    start: int, stop: int, window: int | None, stride: int | None, min_length: int
) -> range:
    """The windows ``[a, b)`` of the presence ``[start, stop)``: every ``stride`` steps, at
    most ``window`` long, at least ``min_length`` long (a range of starts, not yet a list)."""
    if window is None:
        return range(start, start + 1) if stop - start >= min_length else range(0)
    # min(a + window, stop) - a >= min_length: a <= stop - min_length (window >= min_length)
    if window < min_length:
        return range(0)
    return range(start, stop - min_length + 1, stride or window)


def to_demonstrations(
    logs: Sequence[DrivingLog | str | os.PathLike[str]] | DrivingLog | str | os.PathLike[str],
    ego: EgoSpec = None,
    *,
    window: int | None = None,
    stride: int | None = None,
    min_length: int = 2,
    memory_check: Callable[[DemonstrationShape], None] | None = None,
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

    ``memory_check`` is called with the :class:`DemonstrationShape` before any array (or the
    list of windows) is built and raises to refuse it; default
    :func:`check_demonstration_memory` (the demonstrations against this machine's memory).
    :class:`~emdp_drive.envs.task.DrivingTask` passes its own, which adds its slots' buffers.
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

    check_ego_spec(ego)
    check_keys_match(loaded, ego)
    presences: list[tuple[int, int, range, int]] = []  # (log, column, window starts, stop)
    num_episodes = max_len = 0
    for log_index, log in enumerate(loaded):
        columns = ego_columns(log, ego, index=log_index, count=len(loaded))
        for column in columns:
            for start, stop in log.presence_intervals(column):
                starts = _windows(start, stop, window, stride, min_length)
                if len(starts):
                    presences.append((log_index, column, starts, stop))
                    num_episodes += len(starts)
                    max_len = max(
                        max_len, stop - start if window is None else min(window, stop - start)
                    )
    if not num_episodes:
        raise ConfigError(
            f"to_demonstrations: no ego with at least {min_length} consecutive valid steps "
            f"(ego={ego!r}); a one-step log or a vehicle seen once cannot make an episode"
        )

    num_steps = max(log.num_steps for log in loaded)
    num_vehicles = max(log.num_vehicles for log in loaded)
    shape = DemonstrationShape(
        len(loaded), num_steps, num_vehicles, num_episodes, max_len, float(loaded[0].dt)
    )
    (check_demonstration_memory if memory_check is None else memory_check)(shape)
    episodes = [  # (log, column, start, stop)
        (log_index, column, a, stop if window is None else min(a + window, stop))
        for log_index, column, starts, stop in presences
        for a in starts
    ]
    # one packed float64 [S, T, N, 8] block (x, y, heading, speed, length, width, then cos and
    # sin of the heading for the compiled step) whose first six fields are exposed as views,
    # aligned so the compiled step reads a vehicle from one cache line
    packed = _aligned_zeros((len(loaded), num_steps, num_vehicles, _CHANNELS))
    packed[..., REPLAY_LENGTH] = 1.0  # finite box sizes for padding vehicles
    packed[..., REPLAY_WIDTH] = 1.0
    valid = np.zeros((len(loaded), num_steps, num_vehicles), bool)
    floats = [name for name in REPLAY_FIELDS if name != "valid"]
    for index, log in enumerate(loaded):
        for name in floats:
            channel = REPLAY_CHANNELS.index(name)
            packed[index, : log.num_steps, : log.num_vehicles, channel] = getattr(log, name)
        valid[index, : log.num_steps, : log.num_vehicles] = log.valid
    packed[..., REPLAY_COS] = np.cos(packed[..., REPLAY_HEADING])
    packed[..., REPLAY_SIN] = np.sin(packed[..., REPLAY_HEADING])
    unresponsive = {name: packed[..., REPLAY_CHANNELS.index(name)] for name in floats}
    unresponsive["valid"] = valid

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
