"""Road rasterisation for :mod:`emdp_drive.render`: lane segments as capsules and their edges.

:func:`road_masks` marks, on an ``[H, W]`` pixel grid in camera metres, the pixels within a
segment's half-width of it (road) and those within ``line`` [m] of that boundary along the
segment's length (lane edge, no end caps). Each segment is tested only over the pixels of its
own padded bounding box. With numba (the ``fast`` extra) one compiled loop does it; without,
a NumPy loop over the segments gives the same pixels (the tests compare the two).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

numba: Any
try:
    import numba
except ImportError:  # pragma: no cover - exercised only on machines without numba
    numba = None

__all__ = ["road_masks", "road_masks_numpy"]


def road_masks_numpy(
    a0: np.ndarray, l0: np.ndarray, a1: np.ndarray, l1: np.ndarray, half: np.ndarray,
    windows: np.ndarray, line: float, ppm: float, height: int, width: int,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(road, edge) ``[H, W]`` bool masks of the segments ``(a0, l0) -> (a1, l1)`` [m, camera
    frame: along to the right, left up] of half-width ``half`` [m], each tested over its pixel
    ``windows`` row ``[r_lo, r_hi, c_lo, c_hi]`` (int, ``[S, 4]``)."""
    on_road = np.zeros((height, width), bool)
    edge = np.zeros((height, width), bool)
    for k in range(a0.shape[0]):  # segments, not road users
        r_lo, r_hi, c_lo, c_hi = (int(v) for v in windows[k])
        if r_lo >= r_hi or c_lo >= c_hi:
            continue
        px = ((np.arange(c_lo, c_hi) + 0.5 - width / 2) / ppm)[None, :]
        py = ((height / 2 - np.arange(r_lo, r_hi) - 0.5) / ppm)[:, None]
        sa, sl = a1[k] - a0[k], l1[k] - l0[k]
        u = np.clip(((px - a0[k]) * sa + (py - l0[k]) * sl) / max(sa * sa + sl * sl, 1e-12), 0, 1)
        dist = np.hypot(px - a0[k] - u * sa, py - l0[k] - u * sl)
        on_road[r_lo:r_hi, c_lo:c_hi] |= dist <= half[k]
        edge[r_lo:r_hi, c_lo:c_hi] |= (np.abs(dist - half[k]) <= line) & (u > 0) & (u < 1)
    return on_road, edge


def _road_masks_loop(
    a0: np.ndarray, l0: np.ndarray, a1: np.ndarray, l1: np.ndarray, half: np.ndarray,
    windows: np.ndarray, line: float, ppm: float, height: int, width: int,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """:func:`road_masks_numpy` as one loop over segments and pixels (compiled by numba).

    Per pixel row only the columns that can be within ``reach`` = half-width + ``line`` (+ a
    pixel) of the segment are tested: those of the segment's part whose lateral coordinate is
    within ``reach`` of the row, widened by ``reach``; the other pixels of the window fail both
    tests, so the masks are the same while a diagonal segment costs its length, not its box."""
    on_road = np.zeros((height, width), np.bool_)
    edge = np.zeros((height, width), np.bool_)
    for k in range(a0.shape[0]):
        sa = a1[k] - a0[k]
        sl = l1[k] - l0[k]
        norm = max(sa * sa + sl * sl, 1e-12)
        h = half[k]
        reach = h + line + 1.0 / ppm
        for r in range(windows[k, 0], windows[k, 1]):
            py = (height / 2 - r - 0.5) / ppm
            dy = py - l0[k]
            if abs(sl) > 1e-12:  # the part of the segment within reach of this row, in t
                t_a, t_b = (dy - reach) / sl, (dy + reach) / sl
                t_lo, t_hi = max(min(t_a, t_b), 0.0), min(max(t_a, t_b), 1.0)
                if t_lo > t_hi:
                    continue
            elif abs(dy) <= reach:
                t_lo, t_hi = 0.0, 1.0
            else:
                continue
            along_lo = a0[k] + min(t_lo * sa, t_hi * sa) - reach
            along_hi = a0[k] + max(t_lo * sa, t_hi * sa) + reach
            c_lo = max(windows[k, 2], math.floor(along_lo * ppm + width / 2))
            c_hi = min(windows[k, 3], math.ceil(along_hi * ppm + width / 2) + 1)
            for c in range(c_lo, c_hi):
                px = (c + 0.5 - width / 2) / ppm
                dx = px - a0[k]
                u = min(max((dx * sa + dy * sl) / norm, 0.0), 1.0)
                dist = math.hypot(dx - u * sa, dy - u * sl)
                if dist <= h:
                    on_road[r, c] = True
                if abs(dist - h) <= line and 0.0 < u < 1.0:
                    edge[r, c] = True
    return on_road, edge


_compiled: Any
if numba is not None:
    _compiled = numba.njit(cache=True, nogil=True)(_road_masks_loop)
else:  # pragma: no cover
    _compiled = None


def road_masks(
    a0: np.ndarray, l0: np.ndarray, a1: np.ndarray, l1: np.ndarray, half: np.ndarray,
    windows: np.ndarray, line: float, ppm: float, height: int, width: int,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """:func:`road_masks_numpy`, compiled when numba is installed."""
    if _compiled is None:  # pragma: no cover
        return road_masks_numpy(a0, l0, a1, l1, half, windows, line, ppm, height, width)
    as_float = [np.ascontiguousarray(v, np.float64) for v in (a0, l0, a1, l1, half)]
    return _compiled(
        *as_float, np.ascontiguousarray(windows, np.int64), float(line), float(ppm),
        int(height), int(width),
    )  # fmt: skip
