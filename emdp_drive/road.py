"""Road geometry carried with a log: lane centre lines and widths, for off-road checks and drawing."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import LogFormatError, where

__all__ = ["LANE_FIELDS", "LaneSegments", "RoadGeometry", "lane_features"]

LANE_FIELDS = ("x0", "y0", "dx", "dy", "inv_len_sq", "half_width", "heading", "speed_limit")
"""Channels of :attr:`LaneSegments.packed`: segment start [m], direction (end - start) [m],
1 / squared length [1/m^2], half the lane width [m], direction [rad, CCW from +x], the lane's
speed limit [m/s] (0 = unknown)."""


@dataclass(frozen=True, slots=True)
class RoadGeometry:
    """Lanes as padded polylines.

    Attributes:
        centerline: ``[L, P, 2]`` float64 lane centre line points (x, y) [m]; padding repeats
            finite values and is masked by ``point_valid``.
        point_valid: ``[L, P]`` bool, which points of each lane exist (a prefix of each row).
        width: ``[L]`` float32 lane width [m].
        lane_ids: ``[L]`` str lane names from the source (e.g. SUMO lane ids).
        speed_limit: ``[L]`` float32 legal speed of each lane [m/s]; 0 where the source does
            not say (None when built means unknown everywhere).
    """

    centerline: np.ndarray
    point_valid: np.ndarray
    width: np.ndarray
    lane_ids: np.ndarray
    speed_limit: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "centerline", np.asarray(self.centerline, np.float64))
        object.__setattr__(self, "point_valid", np.asarray(self.point_valid, bool))
        object.__setattr__(self, "width", np.asarray(self.width, np.float32))
        object.__setattr__(self, "lane_ids", np.asarray(self.lane_ids, dtype=str))
        limit = (
            np.zeros(self.width.shape, np.float32) if self.speed_limit is None else self.speed_limit
        )
        object.__setattr__(self, "speed_limit", np.asarray(limit, np.float32))
        self.validate()

    @property
    def num_lanes(self) -> int:
        return int(self.centerline.shape[0])

    def validate(self, source: str | None = None) -> None:
        """Raise :class:`LogFormatError` when shapes or values are inconsistent."""
        lanes = self.centerline.shape[0]
        if self.centerline.ndim != 3 or self.centerline.shape[2] != 2:
            raise LogFormatError(
                f"{where(source, 'road.centerline')}must have shape [L, P, 2], got "
                f"{self.centerline.shape}"
            )
        if self.point_valid.shape != self.centerline.shape[:2]:
            raise LogFormatError(f"{where(source, 'road.point_valid')}must have shape [L, P]")
        if self.width.shape != (lanes,) or self.lane_ids.shape != (lanes,):
            raise LogFormatError(
                f"{where(source, 'road.width')}width and lane_ids must have shape [L]"
            )
        if not np.all(np.isfinite(self.centerline)) or not np.all(np.isfinite(self.width)):
            raise LogFormatError(f"{where(source, 'road')}non-finite lane points or widths")
        if np.any(self.point_valid.sum(axis=1) < 2):
            raise LogFormatError(f"{where(source, 'road.point_valid')}every lane needs >= 2 points")
        if np.any(self.width <= 0):
            raise LogFormatError(f"{where(source, 'road.width')}lane widths must be > 0")
        limit = self.speed_limit
        assert limit is not None  # set in __post_init__
        if limit.shape != (lanes,):
            raise LogFormatError(f"{where(source, 'road.speed_limit')}must have shape [L]")
        if not np.all(np.isfinite(limit)) or np.any(limit < 0) or np.any(limit > 150):
            raise LogFormatError(
                f"{where(source, 'road.speed_limit')}lane speed limits must be in [0, 150] m/s "
                "(0 = unknown)"
            )

    def segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All valid lane segments: start ``[S, 2]``, end ``[S, 2]`` [m] and half width ``[S]`` [m]."""
        start, end, half, _limit = self._segments()
        return start, end, half

    def _segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`segments` and each segment's lane speed limit ``[S]`` [m/s]."""
        seg_valid = self.point_valid[:, 1:] & self.point_valid[:, :-1]
        start = self.centerline[:, :-1][seg_valid]
        end = self.centerline[:, 1:][seg_valid]
        half = np.broadcast_to(self.width[:, None] / 2, seg_valid.shape)[seg_valid]
        limit = np.asarray(self.speed_limit, np.float64)
        per_segment = np.broadcast_to(limit[:, None], seg_valid.shape)[seg_valid]
        return start, end, half.astype(np.float64), per_segment

    def distance_outside(self, points: np.ndarray) -> np.ndarray:
        """How far each point ``[..., 2]`` [m] lies outside every lane (0 inside some lane).

        A point is on a lane when its distance to the lane's centre line is at most half the
        lane width; the result is ``min over segments (dist - half_width)`` clipped at 0.
        Exact: per tile of :data:`NEAR_MARGIN` the segments near the tile's points are tried
        first, and only points farther than :data:`NEAR_MARGIN` from all of them are measured
        against every segment.
        """
        start, end, half = self.segments()
        pts = np.asarray(points, np.float64)
        flat = pts.reshape(-1, 2)
        if flat.shape[0] == 0:
            return np.zeros(pts.shape[:-1])
        seg_low = np.minimum(start, end) - half[:, None]
        seg_high = np.maximum(start, end) + half[:, None]
        out = np.full(flat.shape[0], np.inf)
        # the points by tiles of NEAR_MARGIN: a segment outside a tile's box of points grown by
        # the margin is more than the margin (after its half width) from every point in it, so
        # a nearer segment's answer is the exact minimum; a long path tries, tile by tile, only
        # the segments near it instead of all those near its whole bounding box
        tiles = np.floor(flat / NEAR_MARGIN).astype(np.int64)
        _, tile_of, counts = np.unique(tiles, axis=0, return_inverse=True, return_counts=True)
        order = np.argsort(tile_of.reshape(-1), kind="stable")
        for members in np.split(order, np.cumsum(counts)[:-1]):
            group = flat[members]
            low, high = group.min(axis=0), group.max(axis=0)
            near = np.all(seg_high >= low - NEAR_MARGIN, axis=1) & np.all(
                seg_low <= high + NEAR_MARGIN, axis=1
            )
            if near.any():
                out[members] = _outside(group, start[near], end[near], half[near])
        far = out > NEAR_MARGIN
        if far.any():
            out[far] = _outside(flat[far], start, end, half)
        return np.maximum(out, 0.0).reshape(pts.shape[:-1])


NEAR_MARGIN = 30.0
"""[m] the reach of the first, local pass of :meth:`RoadGeometry.distance_outside`."""


def _outside(
    points: np.ndarray, start: np.ndarray, end: np.ndarray, half: np.ndarray
) -> np.ndarray:
    """``[P]`` min over segments of (distance to the segment - half width) [m], in chunks of
    points so memory stays near 32 MB whatever the map."""
    seg = end - start  # [S, 2]
    seg_len2 = np.maximum(np.einsum("sd,sd->s", seg, seg), 1e-12)
    out = np.empty(points.shape[0])
    chunk = max(1, 2_000_000 // max(len(start), 1))
    for at in range(0, points.shape[0], chunk):
        pts = points[at : at + chunk, None, :]  # [p, 1, 2]
        u = np.clip(np.einsum("psd,sd->ps", pts - start, seg) / seg_len2, 0.0, 1.0)
        closest = start + u[..., None] * seg
        gap = pts - closest
        dist = np.sqrt(gap[..., 0] ** 2 + gap[..., 1] ** 2) - half
        out[at : at + chunk] = dist.min(axis=-1)
    return out


@dataclass(frozen=True, slots=True)
class LaneSegments:
    """The lane centre-line segments of R roads, packed for the observation's lane features.

    Attributes:
        packed: ``[R, G, 8]`` float64, the channels of :data:`LANE_FIELDS` of each road's
            segments (rows past ``count[r]`` repeat the road's first segment).
        count: ``[R]`` int64 number of segments of each road (>= 1).
    """

    packed: np.ndarray
    count: np.ndarray

    @classmethod
    def from_roads(cls, roads: Sequence[RoadGeometry]) -> LaneSegments:
        """Pack the valid segments of every road (zero-length segments are dropped)."""
        per_road = []
        for road in roads:
            start, end, half, limit = road._segments()
            step = end - start
            length_sq = np.einsum("sd,sd->s", step, step)
            keep = length_sq > 1e-12
            per_road.append(
                np.stack(
                    [
                        start[keep, 0],
                        start[keep, 1],
                        step[keep, 0],
                        step[keep, 1],
                        1.0 / length_sq[keep],
                        half[keep],
                        np.arctan2(step[keep, 1], step[keep, 0]),
                        limit[keep],
                    ],
                    axis=-1,
                )
            )
        if not per_road or any(len(rows) == 0 for rows in per_road):
            raise LogFormatError("road: every road needs a lane segment of non-zero length")
        count = np.array([len(rows) for rows in per_road], np.int64)
        packed = np.empty((len(per_road), int(count.max()), len(LANE_FIELDS)))
        for r, rows in enumerate(per_road):  # construction, once per task
            packed[r] = rows[0]
            packed[r, : len(rows)] = rows
        return cls(packed, count)


LANE_BLOCK_BYTES = 32 * 2**20
"""The most bytes of gathered segments :func:`lane_features` holds at once (it takes a large
road's segments in blocks, so a city of thousands of segments costs no [B, G, 8] copy)."""


def lane_features(
    ego: np.ndarray, lanes: LaneSegments, road: np.ndarray, *, block: int | None = None
) -> np.ndarray:
    """``[B, 4]`` float64 (offset [m], heading [rad], half width [m], speed limit [m/s], 0 =
    unknown) of the ego ``[B, 4]`` on the nearest lane centre line of its road ``road`` [B]
    (indices into ``lanes``).

    The offset is the distance to the nearest point of any segment, positive when the ego is
    left of the lane's direction; the heading is the lane's direction there minus the ego's,
    wrapped to [-pi, pi); the first nearest segment wins ties. The segments are searched
    ``block`` at a time (default: as many as :data:`LANE_BLOCK_BYTES` of ``[B, block, 8]``
    allow); the answer does not depend on it.
    """
    batch, segments = road.shape[0], lanes.packed.shape[1]
    if block is None:
        block = max(64, LANE_BLOCK_BYTES // max(1, batch * lanes.packed.shape[2] * 8))
    count = lanes.count[road][:, None]  # [B, 1]
    best = np.zeros(batch, np.int64)
    best_sq = np.full(batch, np.inf)
    rows = np.arange(batch)
    for first in range(0, segments, block):
        seg = lanes.packed[road, first : first + block]  # [B, g, 8]
        dist_sq = _segment_dist_sq(ego, seg)
        columns = first + np.arange(seg.shape[1])
        dist_sq = np.where(columns < count, dist_sq, np.inf)
        local = np.argmin(dist_sq, axis=1)  # the first minimum of the block
        local_sq = dist_sq[rows, local]
        better = local_sq < best_sq  # strictly: an earlier block keeps its ties
        best = np.where(better, first + local, best)
        best_sq = np.where(better, local_sq, best_sq)
    seg = lanes.packed[road, best][:, None]  # [B, 1, 8]: the same numbers as in the search
    px = ego[:, 0:1] - seg[..., 0]
    py = ego[:, 1:2] - seg[..., 1]
    dx, dy = seg[..., 2], seg[..., 3]
    dist_sq = _segment_dist_sq(ego, seg)[:, 0]
    cross = dx[:, 0] * py[:, 0] - dy[:, 0] * px[:, 0]
    offset = np.where(cross > 0, 1.0, -1.0) * np.sqrt(dist_sq)
    heading = seg[:, 0, 6] - ego[:, 2]
    heading = heading - 2 * np.pi * np.floor((heading + np.pi) / (2 * np.pi))
    return np.stack([offset, heading, seg[:, 0, 5], seg[:, 0, 7]], axis=-1)


def _segment_dist_sq(ego: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """``[B, g]`` squared distance [m^2] from each ego ``[B, >=2]`` to segments ``[B, g, 8]``."""
    px = ego[:, 0:1] - seg[..., 0]
    py = ego[:, 1:2] - seg[..., 1]
    dx, dy = seg[..., 2], seg[..., 3]
    u = np.clip((px * dx + py * dy) * seg[..., 4], 0.0, 1.0)
    ox, oy = px - u * dx, py - u * dy
    return ox * ox + oy * oy
