"""Top-down RGB frames of a stitched driving state: road, replayed vehicles, ego, expert ghost."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .road import RoadGeometry

__all__ = ["TopDownView", "render_topdown"]

_BACKGROUND = np.array([34, 34, 38], np.float64)
_ROAD = np.array([90, 90, 96], np.float64)
_LANE_EDGE = np.array([150, 150, 150], np.float64)
_OTHER = np.array([70, 130, 220], np.float64)
_EGO = np.array([60, 200, 90], np.float64)
_GHOST = np.array([235, 60, 60], np.float64)


@dataclass(frozen=True, slots=True)
class TopDownView:
    """Camera of :func:`render_topdown`.

    Attributes:
        width_px: image width [px]; the ego's heading direction is not rotated (north-up view,
            +x to the right).
        height_px: image height [px].
        pixels_per_metre: zoom [px/m].
        ghost_alpha: opacity of the logged expert ego drawn over the scene (the paper's Fig. 1).
    """

    width_px: int = 400
    height_px: int = 200
    pixels_per_metre: float = 4.0
    ghost_alpha: float = 0.35


def _box_mask(px: np.ndarray, py: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """``[K, H, W]`` pixels inside each box (x, y, heading, length, width) ``[K, 5]``."""
    if boxes.shape[0] == 0:
        return np.zeros((0, *px.shape), bool)
    x, y, heading, length, width = (boxes[:, i, None, None] for i in range(5))
    dx, dy = px[None] - x, py[None] - y
    along = dx * np.cos(heading) + dy * np.sin(heading)
    across = -dx * np.sin(heading) + dy * np.cos(heading)
    return (np.abs(along) <= length / 2) & (np.abs(across) <= width / 2)


def render_topdown(
    ego: np.ndarray,
    ego_size: tuple[float, float],
    others: dict[str, np.ndarray],
    expert: np.ndarray | None = None,
    road: RoadGeometry | None = None,
    view: TopDownView | None = None,
) -> np.ndarray:
    """An ``[H, W, 3]`` uint8 image centred on the ego.

    Args:
        ego: ``[4]`` simulated ego (x [m], y [m], heading [rad], speed [m/s]).
        ego_size: (length [m], width [m]) of the ego.
        others: replayed vehicles, each ``[N]``: x, y, heading, length, width, valid.
        expert: ``[4]`` the logged expert ego at the same step, drawn as a faint ghost.
        road: lanes to draw under the vehicles.
        view: camera settings.
    """
    view = view or TopDownView()
    cols = (np.arange(view.width_px) + 0.5 - view.width_px / 2) / view.pixels_per_metre
    rows = (view.height_px / 2 - np.arange(view.height_px) - 0.5) / view.pixels_per_metre
    px, py = np.meshgrid(ego[0] + cols, ego[1] + rows)
    image = np.broadcast_to(_BACKGROUND, (view.height_px, view.width_px, 3)).copy()

    if road is not None:
        start, end, half = road.segments()
        reach = np.hypot(view.width_px, view.height_px) / view.pixels_per_metre
        near = (
            np.minimum(np.hypot(*(start - ego[:2]).T), np.hypot(*(end - ego[:2]).T)) < reach
        ) | (np.hypot(*(end - start).T) > reach)
        on_road = np.zeros(px.shape, bool)
        edge = np.zeros(px.shape, bool)
        line = 0.6 / view.pixels_per_metre  # lane edges about one pixel wide
        for s, e, h in zip(start[near], end[near], half[near], strict=True):  # segments, not cars
            seg = e - s
            u = np.clip(((px - s[0]) * seg[0] + (py - s[1]) * seg[1]) / max(seg @ seg, 1e-12), 0, 1)
            dist = np.hypot(px - s[0] - u * seg[0], py - s[1] - u * seg[1])
            on_road |= dist <= h
            edge |= (np.abs(dist - h) <= line) & (u > 0) & (u < 1)  # no end caps
        image[on_road] = _ROAD
        image[edge & on_road] = _LANE_EDGE

    valid = np.asarray(others["valid"], bool)
    boxes = np.stack(
        [
            np.asarray(others[k], np.float64)[valid]
            for k in ("x", "y", "heading", "length", "width")
        ],
        axis=-1,
    )
    if boxes.size:
        image[_box_mask(px, py, boxes).any(axis=0)] = _OTHER
    ego_box = np.array([[ego[0], ego[1], ego[2], ego_size[0], ego_size[1]]])
    image[_box_mask(px, py, ego_box)[0]] = _EGO
    if expert is not None:
        ghost_box = np.array([[expert[0], expert[1], expert[2], ego_size[0], ego_size[1]]])
        ghost = _box_mask(px, py, ghost_box)[0]
        image[ghost] = (1 - view.ghost_alpha) * image[ghost] + view.ghost_alpha * _GHOST
    return image.astype(np.uint8)
