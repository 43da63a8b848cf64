"""The batched frame renderer shared by the game ports: 80×80 grey canvases and RGB helpers.

Every drawing call works on all B frames at once, with no Python loop over frames or
rectangles. Painting order is "later rectangle wins", exactly like drawing them one after the
other. Small rectangles (paddles, balls, players) are painted sparsely: each one's pixels are
enumerated in a fixed window and scattered, overlaps resolved by sorting on (pixel, rectangle).
Large ones use a row interval mask ``[B, K, S]`` times a column interval mask ``[B, K, S]``,
broadcast to ``[B, K, S, S]`` and reduced to the topmost rectangle per pixel. With numba (the
"fast" extra) the primitives run compiled instead (:mod:`emdp_drive.games._paint`), and each
port's ``draw`` takes a fused compiled kernel when its canvas is compiled; both paint exactly
the pixels of these NumPy paths (``tests/test_games_compiled.py``).

Pixel convention: ``pixels[b, y, x]``, ``y`` down the rows, ``x`` along the columns, bounds
half-open (``x0 <= x < x1``). Games map their own object coordinates to pixels.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import ConfigError
from . import _paint

__all__ = [
    "DIGIT_FONT",
    "Canvas",
    "overlay_rgb",
    "to_rgb",
    "upscale",
]

FRAME = 80

# 3×5 pixel glyphs for 0-9 ('#' = lit), used for the score counters.
_GLYPHS = (
    ("###", "#.#", "#.#", "#.#", "###"),
    (".#.", "##.", ".#.", ".#.", "###"),
    ("###", "..#", "###", "#..", "###"),
    ("###", "..#", "###", "..#", "###"),
    ("#.#", "#.#", "###", "..#", "..#"),
    ("###", "#..", "###", "..#", "###"),
    ("###", "#..", "###", "#.#", "###"),
    ("###", "..#", ".#.", ".#.", ".#."),
    ("###", "#.#", "###", "#.#", "###"),
    ("###", "#.#", "###", "..#", "###"),
)
DIGIT_FONT = np.array([[[c == "#" for c in row] for row in glyph] for glyph in _GLYPHS], bool)
"""``[10, 5, 3]`` bool: the lit pixels of each decimal digit (rows, columns)."""


_TRUE = np.ones((1, 1), bool)


def _as_bk(value: np.ndarray, batch: int) -> np.ndarray:
    array = np.asarray(value)
    if array.ndim == 0:
        array = np.full((batch, 1), array)
    elif array.ndim == 1:
        array = array[:, None]
    return array


class Canvas:
    """B grey frames of ``size × size`` pixels that games draw their state into.

    Args:
        batch_size: B.
        size: side of each frame [pixels].
        backend: ``"auto"`` (numba when installed), ``"numba"`` or ``"numpy"``; both paint the
            same pixels.
        out: a C-contiguous ``[B, size, size]`` uint8 array to draw into (e.g. one slot of a
            frame-stack ring), kept as ``pixels``; None allocates one.

    Attributes:
        pixels: ``[B, size, size]`` uint8 grey levels, row-major (``pixels[b, y, x]``).
    """

    def __init__(
        self,
        batch_size: int,
        size: int = FRAME,
        backend: str = "auto",
        out: np.ndarray | None = None,
    ) -> None:
        if int(batch_size) < 1 or int(size) < 1:
            raise ConfigError(f"Canvas: batch_size and size must be >= 1, got {batch_size}, {size}")
        if backend not in ("auto", "numba", "numpy"):
            raise ConfigError(
                f"Canvas: 'backend' must be 'auto', 'numba' or 'numpy', got {backend!r}"
            )
        if backend == "numba" and not _paint.AVAILABLE:
            raise ConfigError("Canvas: backend='numba' needs numba: pip install 'emdp_drive[fast]'")
        # the compiled painters (numba) when available; the NumPy paths paint the same pixels
        self.compiled = backend != "numpy" and _paint.AVAILABLE
        self.size = int(size)
        shape = (int(batch_size), self.size, self.size)
        if out is None:
            self.pixels = np.zeros(shape, np.uint8)
        else:
            if out.shape != shape or out.dtype != np.uint8 or not out.flags.c_contiguous:
                raise ConfigError(
                    f"Canvas: 'out' must be a C-contiguous {shape} uint8 array, got "
                    f"{out.shape} {out.dtype}"
                )
            self.pixels = out
        self._axis = np.arange(self.size)

    @property
    def batch_size(self) -> int:
        """B, the number of frames."""
        return int(self.pixels.shape[0])

    def clear(self, value: int | np.ndarray = 0) -> None:
        """Set every frame to ``value``: a grey level, or a ``[size, size]`` background image."""
        self.pixels[...] = np.asarray(value, np.uint8)

    def fill_rects(
        self,
        x0: np.ndarray,
        y0: np.ndarray,
        x1: np.ndarray,
        y1: np.ndarray,
        value: int | np.ndarray,
        mask: np.ndarray | None = None,
    ) -> None:
        """Paint K axis-aligned rectangles into every frame, later rectangles on top.

        Args:
            x0, y0, x1, y1: ``[B, K]`` (or ``[B]`` for K=1, or scalars) integer pixel bounds,
                half-open (columns ``x0 <= x < x1``, rows ``y0 <= y < y1``); anything outside
                the frame is clipped, empty rectangles paint nothing.
            value: uint8 grey level, a scalar or ``[K]`` (one per rectangle).
            mask: ``[B, K]`` bool, rectangles to draw (None: all).
        """
        batch = self.batch_size
        bounds = [_as_bk(v, batch) for v in (x0, y0, x1, y1)]
        if mask is not None:
            bounds.append(_as_bk(mask, batch))
        try:
            shape = np.broadcast_shapes(*(b.shape for b in bounds))
            arrays = [np.broadcast_to(b, shape) for b in bounds]  # read-only views
        except ValueError:
            raise ConfigError(
                "Canvas.fill_rects: x0, y0, x1, y1 (and mask) must broadcast to [B, K]; got "
                + ", ".join(str(np.shape(b)) for b in bounds)
            ) from None
        if arrays[0].shape[0] != batch:
            raise ConfigError(f"Canvas.fill_rects: leading axis must be B={batch}")
        left, top, right, bottom = (np.asarray(a, np.int64) for a in arrays[:4])
        num_rects = left.shape[1]
        values = np.asarray(value)
        if values.ndim > 1 or (values.ndim == 1 and values.shape[0] != num_rects):
            raise ConfigError(
                f"Canvas.fill_rects: 'value' must be a scalar or [K]={num_rects}, got {values.shape}"
            )
        values = np.broadcast_to(values.astype(np.uint8), (num_rects,))
        if self.compiled:  # clipping included: no NumPy pre-pass over the bounds
            drawn = arrays[4].astype(bool, copy=False) if mask is not None else _TRUE
            _paint.paint_rects_clipped(
                self.pixels,
                left,
                top,
                right,
                bottom,
                np.broadcast_to(drawn, shape),
                np.ascontiguousarray(values),
            )
            return
        drawn = arrays[4].astype(bool) if mask is not None else np.ones(left.shape, bool)
        size = self.size
        left, right = np.clip(left, 0, size), np.clip(right, 0, size)
        top, bottom = np.clip(top, 0, size), np.clip(bottom, 0, size)
        width, height = right - left, bottom - top
        drawn &= (width > 0) & (height > 0)
        if not np.any(drawn):
            return
        max_w, max_h = int(width[drawn].max()), int(height[drawn].max())
        if num_rects * max_w * max_h * 4 <= size * size:
            self._paint_sparse(left, top, width, height, drawn, values, max_w, max_h)
        else:
            self._paint_dense(left, top, right, bottom, drawn, values)

    def _paint_sparse(self, left, top, width, height, drawn, values, max_w, max_h) -> None:
        """Small rectangles: enumerate each one's pixels in a ``max_h × max_w`` window."""
        size = self.size
        batch, num_rects = left.shape
        dy = np.arange(max_h)[:, None]
        dx = np.arange(max_w)[None, :]
        inside = (dy < height[..., None, None]) & (dx < width[..., None, None])
        inside &= drawn[..., None, None]  # [B, K, H, W]
        frame = np.arange(batch)[:, None, None, None] * (size * size)
        flat = frame + (top[..., None, None] + dy) * size + (left[..., None, None] + dx)
        pixel = flat[inside]
        target = self.pixels.reshape(-1)
        if np.all(values == values[0]):
            target[pixel] = values[0]
            return
        rect = np.broadcast_to(np.arange(num_rects)[None, :, None, None], inside.shape)[inside]
        # where rectangles overlap the later one wins: sort by (pixel, rect), keep each last
        order = np.lexsort((rect, pixel))
        pixel, rect = pixel[order], rect[order]
        last = np.append(pixel[1:] != pixel[:-1], True)
        target[pixel[last]] = values[rect[last]]

    def _paint_dense(self, left, top, right, bottom, drawn, values) -> None:
        """Large rectangles: row and column interval masks, combined by broadcasting."""
        axis = self._axis
        batch, num_rects = left.shape
        # 1-based index of the topmost rectangle covering each pixel (0: none)
        topmost = np.zeros(self.pixels.shape, np.int32)
        chunk = max(1, (1 << 24) // (batch * self.size * self.size))
        for start in range(0, num_rects, chunk):  # bounded memory; a single chunk in practice
            part = slice(start, start + chunk)
            rows = (top[:, part, None] <= axis) & (axis < bottom[:, part, None])
            rows &= drawn[:, part, None]
            cols = (left[:, part, None] <= axis) & (axis < right[:, part, None])
            index = np.arange(start + 1, start + 1 + rows.shape[1], dtype=np.int32)
            weighted = rows * index[None, :, None]
            np.maximum(
                topmost, (weighted[:, :, :, None] * cols[:, :, None, :]).max(axis=1), out=topmost
            )
        covered = topmost > 0
        lut = np.concatenate([np.zeros(1, np.uint8), values])
        self.pixels[covered] = lut[topmost[covered]]

    def fill_cells(
        self,
        grid_mask: np.ndarray,
        cell_px: int | tuple[int, int],
        origin: tuple[int, int],
        value: int | np.ndarray,
    ) -> None:
        """Paint the lit cells of a grid (trails, bricks, glyphs) as solid blocks.

        Args:
            grid_mask: ``[B, H, W]`` bool, the cells to paint.
            cell_px: pixels per cell, an int or ``(height, width)``.
            origin: ``(x, y)`` pixel of the top-left corner of cell ``[0, 0]``; cells falling
                outside the frame are clipped.
            value: uint8 grey level, a scalar or an array broadcastable to ``[B, H, W]`` (e.g.
                ``[H, 1]`` for one level per row of bricks).
        """
        grid = np.asarray(grid_mask, bool)
        if grid.ndim != 3 or grid.shape[0] != self.batch_size:
            raise ConfigError(
                f"Canvas.fill_cells: 'grid_mask' must be [B={self.batch_size}, H, W], got {grid.shape}"
            )
        cell_h, cell_w = (cell_px, cell_px) if np.ndim(cell_px) == 0 else tuple(cell_px)  # type: ignore[misc]
        cell_h, cell_w = int(cell_h), int(cell_w)
        if cell_h < 1 or cell_w < 1:
            raise ConfigError(f"Canvas.fill_cells: 'cell_px' must be >= 1, got {cell_px}")
        origin_x, origin_y = (int(v) for v in origin)
        _, height, width = grid.shape
        # Clip in cell-pixel space: the painted block spans [origin, origin + extent).
        x_lo, x_hi = max(origin_x, 0), min(origin_x + width * cell_w, self.size)
        y_lo, y_hi = max(origin_y, 0), min(origin_y + height * cell_h, self.size)
        if x_lo >= x_hi or y_lo >= y_hi:
            return
        cell_cols = (np.arange(x_lo, x_hi) - origin_x) // cell_w
        cell_rows = (np.arange(y_lo, y_hi) - origin_y) // cell_h
        levels = np.broadcast_to(np.asarray(value, np.uint8), grid.shape)
        if self.compiled:
            _paint.paint_cells(
                self.pixels,
                grid,
                levels,
                origin_y,
                origin_x,
                cell_h,
                cell_w,
                y_lo,
                y_hi,
                x_lo,
                x_hi,
            )
            return
        lit = grid[:, cell_rows[:, None], cell_cols[None, :]]
        levels = levels[:, cell_rows[:, None], cell_cols[None, :]]
        window = self.pixels[:, y_lo:y_hi, x_lo:x_hi]
        np.copyto(window, levels, where=lit)

    def draw_digits(
        self,
        numbers: np.ndarray,
        x: int,
        y: int,
        value: int,
        num_digits: int = 2,
        scale: int = 1,
    ) -> None:
        """Draw the non-negative integers ``numbers`` [B] right-aligned in ``num_digits`` 3×5
        glyphs (1 pixel apart, leading zeros blank) with the top-left corner at pixel (x, y)."""
        numbers = np.clip(np.asarray(numbers, np.int64), 0, 10**num_digits - 1)
        level = np.asarray(value)
        if (
            self.compiled
            and level.ndim == 0
            and numbers.shape == (self.batch_size,)
            and int(scale) >= 1
        ):
            _paint.paint_digits(
                self.pixels,
                numbers,
                DIGIT_FONT,
                int(x),
                int(y),
                np.asarray(value, np.uint8)[()],
                int(num_digits),
                int(scale),
            )
            return
        powers = 10 ** np.arange(num_digits - 1, -1, -1)
        digits = (numbers[:, None] // powers) % 10  # [B, D], most significant first
        shown = (numbers[:, None] >= powers) | (powers == 1)
        glyphs = DIGIT_FONT[digits] & shown[:, :, None, None]  # [B, D, 5, 3]
        spaced = np.zeros(glyphs.shape[:2] + (5, 4), bool)
        spaced[..., :3] = glyphs
        grid = spaced.transpose(0, 2, 1, 3).reshape(len(numbers), 5, num_digits * 4)
        self.fill_cells(grid, scale, (x, y), value)


def to_rgb(grey: np.ndarray) -> np.ndarray:
    """``[..., H, W]`` uint8 grey -> ``[..., H, W, 3]`` uint8 RGB (equal channels)."""
    grey = np.asarray(grey, np.uint8)
    return np.repeat(grey[..., None], 3, axis=-1)


def upscale(image: np.ndarray, factor: int) -> np.ndarray:
    """Nearest-neighbour upscaling of ``[..., H, W, C]`` by an integer ``factor`` >= 1."""
    if int(factor) < 1:
        raise ConfigError(f"upscale: 'factor' must be >= 1, got {factor}")
    factor = int(factor)
    return np.repeat(np.repeat(image, factor, axis=-3), factor, axis=-2)


def overlay_rgb(
    grey: np.ndarray,
    layer: np.ndarray,
    color: Sequence[int] = (255, 0, 0),
    alpha: float = 0.5,
) -> np.ndarray:
    """Tint a grey frame where ``layer`` is lit (the expert's player 1 in the paper's videos).

    Args:
        grey: ``[..., H, W]`` uint8 frame (the stitched state).
        layer: ``[..., H, W]`` uint8, brightness of the overlaid object (0 = nothing there).
        color: RGB of the tint.
        alpha: opacity of the tint at full layer brightness, in [0, 1].

    Returns:
        ``[..., H, W, 3]`` uint8: ``rgb = (1 - a) * grey + a * color`` with
        ``a = alpha * layer / 255`` per pixel (integer result rounded down).
    """
    if not 0.0 <= alpha <= 1.0:
        raise ConfigError(f"overlay_rgb: 'alpha' must be in [0, 1], got {alpha}")
    rgb = to_rgb(grey).astype(np.float64)
    weight = alpha * (np.asarray(layer, np.float64) / 255.0)[..., None]
    tinted = (1.0 - weight) * rgb + weight * np.asarray(color, np.float64)
    return np.floor(tinted + 1e-9).astype(np.uint8)
