"""Compiled painters for :class:`emdp_drive.games.render.Canvas` (numba; optional).

They paint exactly what the NumPy paths paint (later rectangles on top, half-open bounds
already clipped by the caller); the render tests compare the two on random inputs.
"""

from __future__ import annotations

try:
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover - only on machines without the "fast" extra
    numba = None
    AVAILABLE = False

__all__ = ["AVAILABLE", "paint_cells", "paint_rects"]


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


if AVAILABLE:
    paint_rects = numba.njit(cache=True)(_paint_rects)
    paint_cells = numba.njit(cache=True)(_paint_cells)
else:  # pragma: no cover
    paint_rects = None
    paint_cells = None
