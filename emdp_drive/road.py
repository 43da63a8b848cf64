"""Road geometry carried with a log: lane centre lines and widths, for off-road checks and drawing."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import LogFormatError, where

__all__ = ["RoadGeometry"]


@dataclass(frozen=True, slots=True)
class RoadGeometry:
    """Lanes as padded polylines.

    Attributes:
        centerline: ``[L, P, 2]`` float64 lane centre line points (x, y) [m]; padding repeats
            finite values and is masked by ``point_valid``.
        point_valid: ``[L, P]`` bool, which points of each lane exist (a prefix of each row).
        width: ``[L]`` float32 lane width [m].
        lane_ids: ``[L]`` str lane names from the source (e.g. SUMO lane ids).
    """

    centerline: np.ndarray
    point_valid: np.ndarray
    width: np.ndarray
    lane_ids: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "centerline", np.asarray(self.centerline, np.float64))
        object.__setattr__(self, "point_valid", np.asarray(self.point_valid, bool))
        object.__setattr__(self, "width", np.asarray(self.width, np.float32))
        object.__setattr__(self, "lane_ids", np.asarray(self.lane_ids, dtype=str))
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

    def segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All valid lane segments: start ``[S, 2]``, end ``[S, 2]`` [m] and half width ``[S]`` [m]."""
        seg_valid = self.point_valid[:, 1:] & self.point_valid[:, :-1]
        start = self.centerline[:, :-1][seg_valid]
        end = self.centerline[:, 1:][seg_valid]
        half = np.broadcast_to(self.width[:, None] / 2, seg_valid.shape)[seg_valid]
        return start, end, half.astype(np.float64)

    def distance_outside(self, points: np.ndarray) -> np.ndarray:
        """How far each point ``[..., 2]`` [m] lies outside every lane (0 inside some lane).

        A point is on a lane when its distance to the lane's centre line is at most half the
        lane width; the result is ``min over segments (dist - half_width)`` clipped at 0.
        """
        start, end, half = self.segments()
        pts = np.asarray(points, np.float64)[..., None, :]  # [..., 1, 2]
        seg = end - start  # [S, 2]
        seg_len2 = np.maximum(np.einsum("sd,sd->s", seg, seg), 1e-12)
        u = np.clip(np.einsum("...sd,sd->...s", pts - start, seg) / seg_len2, 0.0, 1.0)
        closest = start + u[..., None] * seg
        dist = np.linalg.norm(pts - closest, axis=-1) - half
        return np.maximum(dist.min(axis=-1), 0.0)
