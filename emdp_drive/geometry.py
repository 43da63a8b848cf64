"""Oriented boxes, separating-axis overlap and ego-frame transforms, batched with broadcasting.

A box is (x [m], y [m], heading [rad, CCW from +x], length [m], width [m]) about its centre.
All functions broadcast their array arguments against each other, so an ego ``[B, 1]`` against
replayed vehicles ``[B, N]`` gives ``[B, N]`` answers without a Python loop.
"""

from __future__ import annotations

import numpy as np

__all__ = ["box_corners", "boxes_overlap", "to_frame", "wrap_angle"]


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles [rad] wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def box_corners(
    x: np.ndarray, y: np.ndarray, heading: np.ndarray, length: np.ndarray, width: np.ndarray
) -> np.ndarray:
    """Corners ``[..., 4, 2]`` [m] of oriented boxes, counter-clockwise from the front-left."""
    x, y, heading, length, width = np.broadcast_arrays(x, y, heading, length, width)
    cos, sin = np.cos(heading), np.sin(heading)
    half_l, half_w = length / 2, width / 2
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], np.float64)  # (along, across)
    along = signs[:, 0] * half_l[..., None]
    across = signs[:, 1] * half_w[..., None]
    cx = x[..., None] + along * cos[..., None] - across * sin[..., None]
    cy = y[..., None] + along * sin[..., None] + across * cos[..., None]
    return np.stack([cx, cy], axis=-1)


def boxes_overlap(
    x1: np.ndarray,
    y1: np.ndarray,
    heading1: np.ndarray,
    length1: np.ndarray,
    width1: np.ndarray,
    x2: np.ndarray,
    y2: np.ndarray,
    heading2: np.ndarray,
    length2: np.ndarray,
    width2: np.ndarray,
) -> np.ndarray:
    """True where box 1 and box 2 overlap with positive depth (separating-axis theorem).

    Two rectangles are disjoint iff one of the four edge normals (two per box) separates their
    projections. Along unit axis ``u`` the centres are ``|d . u|`` apart and the boxes reach
    ``r1 + r2`` with ``r = (L/2)|u . e_long| + (W/2)|u . e_lat|``. Boxes that only touch
    (``|d . u| == r1 + r2``) do not overlap.
    """
    dx = np.asarray(x2, np.float64) - x1
    dy = np.asarray(y2, np.float64) - y1
    c1, s1 = np.cos(heading1), np.sin(heading1)
    c2, s2 = np.cos(heading2), np.sin(heading2)
    hl1, hw1 = np.asarray(length1) / 2, np.asarray(width1) / 2
    hl2, hw2 = np.asarray(length2) / 2, np.asarray(width2) / 2
    # |cos| and |sin| of the angle between the two boxes' long axes
    cos_rel = np.abs(c1 * c2 + s1 * s2)
    sin_rel = np.abs(s1 * c2 - c1 * s2)
    # axes of box 1: long (c1, s1) and lateral (-s1, c1)
    sep = np.abs(dx * c1 + dy * s1) >= hl1 + hl2 * cos_rel + hw2 * sin_rel
    sep |= np.abs(-dx * s1 + dy * c1) >= hw1 + hl2 * sin_rel + hw2 * cos_rel
    # axes of box 2
    sep |= np.abs(dx * c2 + dy * s2) >= hl2 + hl1 * cos_rel + hw1 * sin_rel
    sep |= np.abs(-dx * s2 + dy * c2) >= hw2 + hl1 * sin_rel + hw1 * cos_rel
    return ~sep


def to_frame(
    origin_x: np.ndarray,
    origin_y: np.ndarray,
    origin_heading: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """World points (x, y) [m] in the frame of a pose: +x forward along the heading, +y left."""
    dx = np.asarray(x, np.float64) - origin_x
    dy = np.asarray(y, np.float64) - origin_y
    cos, sin = np.cos(origin_heading), np.sin(origin_heading)
    return dx * cos + dy * sin, -dx * sin + dy * cos
