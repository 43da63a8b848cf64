"""Animated images: the one GIF writer of the package (report clips, the demo, examples).

GIF stores each frame's delay in hundredths of a second, and browsers show delays under 20 ms
at 100 ms, so the delay is given in milliseconds (``frame_ms``), rounded to 10 ms and at least
20 ms; ``loop=0`` loops for ever (the NETSCAPE extension). imageio's ``duration=0.2`` means
0.2 ms in imageio 2.28+ (the demo's old bug: no delay, no loop); Pillow is used directly.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ._atomic import atomic_write_bytes
from .errors import ConfigError

__all__ = ["MIN_FRAME_MS", "frame_ms_for", "gif_bytes", "write_gif"]

MIN_FRAME_MS = 20
"""Shortest frame delay [ms] browsers honour (shorter delays are shown at 100 ms)."""


def frame_ms_for(dt: float, stride: int = 1) -> int:
    """The delay [ms] that plays frames ``stride`` simulation steps of ``dt`` [s] apart in real
    time."""
    return max(MIN_FRAME_MS, round(1000.0 * float(dt) * int(stride)))


def gif_bytes(frames: Sequence[np.ndarray], *, frame_ms: float, loop: int | None = 0) -> bytes:
    """Encode ``frames`` (each ``[H, W, 3]`` uint8 RGB, all the same shape) as an animated GIF.

    Args:
        frames: at least one frame.
        frame_ms: delay of every frame [ms] (rounded to 10 ms, at least :data:`MIN_FRAME_MS`).
        loop: times to repeat; 0 = for ever (default), None = play once.
    """
    from PIL import Image

    if len(frames) == 0:
        raise ConfigError("gif_bytes: no frames to write")
    if not (np.isfinite(frame_ms) and frame_ms > 0):
        raise ConfigError(f"gif_bytes: 'frame_ms' must be > 0 ms, got {frame_ms}")
    shape = np.shape(frames[0])
    images = []
    for index, frame in enumerate(frames):
        array = np.asarray(frame)
        if array.shape != shape or array.ndim != 3 or array.shape[2] != 3:
            raise ConfigError(
                f"gif_bytes: frame {index} has shape {array.shape}; every frame must be "
                f"[H, W, 3] like frame 0 {shape}"
            )
        images.append(Image.fromarray(array.astype(np.uint8, copy=False), "RGB"))
    delay = max(MIN_FRAME_MS, round(float(frame_ms) / 10.0) * 10)
    options = {} if loop is None else {"loop": int(loop)}
    buffer = io.BytesIO()
    images[0].save(
        buffer,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=delay,
        disposal=1,
        optimize=False,
        **options,
    )
    return buffer.getvalue()


def write_gif(
    path: str | os.PathLike[str],
    frames: Sequence[np.ndarray],
    *,
    frame_ms: float,
    loop: int | None = 0,
) -> Path:
    """Write :func:`gif_bytes` of ``frames`` to ``path`` atomically; returns the path."""
    return atomic_write_bytes(Path(path), gif_bytes(frames, frame_ms=frame_ms, loop=loop))
