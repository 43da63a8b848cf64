"""Compiled painters for :class:`emdp_drive.games.render.Canvas` (numba; optional).

They paint exactly what the NumPy paths paint (later rectangles on top, half-open bounds);
the render tests compare the two on random inputs. :func:`jit` compiles the games' fused
per-step kernels (drawing, and the player kernels of the costlier ports) the same way: each
has a NumPy fallback with the same results, taken when numba is missing, and
``tests/test_games_compiled.py`` checks them against each other.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover - only on machines without the "fast" extra
    numba = None
    AVAILABLE = False

__all__ = [
    "AVAILABLE",
    "fill_box",
    "fill_centred",
    "fill_sized",
    "jit",
    "paint_cells",
    "paint_digits",
    "paint_rects",
    "paint_rects_clipped",
]


def _paint_rects(pixels, left, top, right, bottom, drawn, values):
    """``pixels`` [B, S, S] uint8; bounds and ``drawn`` [B, K]; ``values`` [K] uint8."""
    for b in range(pixels.shape[0]):
        for k in range(left.shape[1]):
            if not drawn[b, k]:
                continue
            value = values[k]
            for y in range(top[b, k], bottom[b, k]):
                for x in range(left[b, k], right[b, k]):
                    pixels[b, y, x] = value


def _paint_cells(pixels, grid, levels, origin_y, origin_x, cell_h, cell_w, y_lo, y_hi, x_lo, x_hi):
    """Paint each lit cell of ``grid`` [B, H, W] as a ``cell_h`` x ``cell_w`` block whose
    top-left pixel is ``(origin_y + r cell_h, origin_x + c cell_w)``, clipped to the window
    ``[y_lo, y_hi) x [x_lo, x_hi)``; visits cells, not pixels, so sparse grids are cheap."""
    height, width = grid.shape[1], grid.shape[2]
    for b in range(pixels.shape[0]):
        for r in range(height):
            top = max(origin_y + r * cell_h, y_lo)
            bottom = min(origin_y + (r + 1) * cell_h, y_hi)
            if top >= bottom:
                continue
            for c in range(width):
                if not grid[b, r, c]:
                    continue
                left = max(origin_x + c * cell_w, x_lo)
                right = min(origin_x + (c + 1) * cell_w, x_hi)
                value = levels[b, r, c]
                for y in range(top, bottom):
                    for x in range(left, right):
                        pixels[b, y, x] = value


def _paint_rects_clipped(pixels, left, top, right, bottom, drawn, values):
    """Like ``_paint_rects`` but clips the bounds [B, K] (any int dtype, broadcast views
    allowed) to the frame itself, so the caller needs no NumPy pre-pass."""
    size_y, size_x = pixels.shape[1], pixels.shape[2]
    for b in range(pixels.shape[0]):
        for k in range(left.shape[1]):
            if not drawn[b, k]:
                continue
            y0 = min(max(top[b, k], 0), size_y)
            y1 = min(max(bottom[b, k], 0), size_y)
            x0 = min(max(left[b, k], 0), size_x)
            x1 = min(max(right[b, k], 0), size_x)
            value = values[k]
            for y in range(y0, y1):
                for x in range(x0, x1):
                    pixels[b, y, x] = value


def _paint_digits(pixels, numbers, font, x, y, value, num_digits, scale):
    """Draw ``numbers`` [B] int64 (already clipped to ``0..10**num_digits - 1``) as
    right-aligned 3×5 glyphs of ``font`` [10, 5, 3] bool, glyph ``d`` at column
    ``x + 4 d scale``, leading zeros blank, each lit glyph cell a ``scale``² block clipped to
    the frame: the pixels ``Canvas.draw_digits`` paints through ``fill_cells``."""
    size_y, size_x = pixels.shape[1], pixels.shape[2]
    for b in range(pixels.shape[0]):
        number = numbers[b]
        power = 1
        for _ in range(num_digits - 1):
            power *= 10
        for d in range(num_digits):
            digit = (number // power) % 10
            if number >= power or power == 1:
                for r in range(5):
                    top = max(y + r * scale, 0)
                    bottom = min(y + (r + 1) * scale, size_y)
                    if top >= bottom:
                        continue
                    for c in range(3):
                        if not font[digit, r, c]:
                            continue
                        column = d * 4 + c
                        left = max(x + column * scale, 0)
                        right = min(x + (column + 1) * scale, size_x)
                        for py in range(top, bottom):
                            for px in range(left, right):
                                pixels[b, py, px] = value
            power //= 10


def _fill_box(pixels, b, x0, y0, x1, y1, value):
    """Paint the half-open box ``[x0, x1) x [y0, y1)`` [pixels] of frame ``b`` of ``pixels``
    [B, H, W] with ``value``, clipped to the frame (for the games' fused draw kernels)."""
    size_y, size_x = pixels.shape[1], pixels.shape[2]
    y0, y1 = min(max(y0, 0), size_y), min(max(y1, 0), size_y)
    x0, x1 = min(max(x0, 0), size_x), min(max(x1, 0), size_x)
    for y in range(y0, y1):
        for x in range(x0, x1):
            pixels[b, y, x] = value


def _fill_sized(pixels, b, x0, y0, width, height, value):
    """:func:`_fill_box` of the ``width × height`` box at ``(x0, y0)`` [pixels]. Inlined with
    constant sizes, a box inside the frame gets fixed-count loops (several times faster for
    the small objects of the games); boxes over an edge are clipped."""
    if x0 >= 0 and y0 >= 0 and x0 + width <= pixels.shape[2] and y0 + height <= pixels.shape[1]:
        for dy in range(height):
            for dx in range(width):
                pixels[b, y0 + dy, x0 + dx] = value
    else:
        fill_box(pixels, b, x0, y0, x0 + width, y0 + height, value)


def _fill_centred(pixels, b, cx, cy, half_w, half_h, value):
    """:func:`_fill_sized` of the ``(2 half_w + 1) × (2 half_h + 1)`` box centred on the pixel
    ``(cx, cy)``."""
    fill_sized(pixels, b, cx - half_w, cy - half_h, 2 * half_w + 1, 2 * half_h + 1, value)


if AVAILABLE:
    fill_box = numba.njit(cache=True, inline="always")(_fill_box)
    fill_sized = numba.njit(cache=True, inline="always")(_fill_sized)
    fill_centred = numba.njit(cache=True, inline="always")(_fill_centred)
    paint_rects = numba.njit(cache=True)(_paint_rects)
    paint_rects_clipped = numba.njit(cache=True)(_paint_rects_clipped)
    paint_cells = numba.njit(cache=True)(_paint_cells)
    paint_digits = numba.njit(cache=True)(_paint_digits)
else:  # pragma: no cover
    fill_box = None
    fill_sized = None
    fill_centred = None
    paint_rects = None
    paint_rects_clipped = None
    paint_cells = None
    paint_digits = None


def jit(function: Callable[..., Any], inline: bool = False) -> Callable[..., Any] | None:
    """``function`` compiled with ``numba.njit(cache=True)`` (``inline``: inlined into the
    compiled callers, for small helpers), or None without numba (callers then take their
    NumPy path)."""
    if not AVAILABLE:
        return None
    return numba.njit(cache=True, inline="always" if inline else "never")(function)
