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


def _paint_cells(pixels, grid, levels, cell_rows, cell_cols, y_lo, x_lo):
    """Paint lit cells: pixel (y_lo + i, x_lo + j) takes cell (cell_rows[i], cell_cols[j])."""
    for b in range(pixels.shape[0]):
        for i in range(cell_rows.shape[0]):
            r = cell_rows[i]
            for j in range(cell_cols.shape[0]):
                c = cell_cols[j]
                if grid[b, r, c]:
                    pixels[b, y_lo + i, x_lo + j] = levels[b, r, c]


if AVAILABLE:
    paint_rects = numba.njit(cache=True)(_paint_rects)
    paint_cells = numba.njit(cache=True)(_paint_cells)
else:  # pragma: no cover
    paint_rects = None
    paint_cells = None
