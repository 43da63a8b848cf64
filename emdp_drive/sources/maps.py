"""Map polylines beyond lane centre lines (road edges, lane markings, crosswalks, boundaries),
read from the datasets that have them, as one padded struct of arrays.

:class:`~emdp_drive.road.RoadGeometry` (what a log carries and the env uses) holds lanes only;
:class:`MapPolylines` keeps the rest of a dataset's map for drawing and for checks a user writes
(e.g. distance to the nearest ``road_edge``). It is not saved with a log.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits

__all__ = ["MapPolylines", "read_argoverse_polylines", "read_waymo_polylines"]


@dataclass(frozen=True, slots=True)
class MapPolylines:
    """M map polylines padded to P points.

    Attributes:
        points: ``[M, P, 2]`` float64 (x, y) [m]; padding repeats the last point.
        point_valid: ``[M, P]`` bool, which points exist (a prefix of each row).
        kind: ``[M]`` str, the dataset's feature type (``road_edge``, ``road_line``,
            ``crosswalk``, ``lane``, ``left_lane_boundary``...).
        ids: ``[M]`` str, the feature ids from the source.
    """

    points: np.ndarray
    point_valid: np.ndarray
    kind: np.ndarray
    ids: np.ndarray

    @classmethod
    def from_lists(
        cls, polylines: Sequence[np.ndarray], kinds: Sequence[str], ids: Sequence[str]
    ) -> MapPolylines:
        """Pad ``[P_i, 2]`` polylines (each with >= 1 point) into one struct."""
        count = max((len(p) for p in polylines), default=1)
        points = np.zeros((len(polylines), count, 2))
        valid = np.zeros((len(polylines), count), bool)
        for index, line in enumerate(polylines):  # once per feature at conversion time
            points[index, : len(line)] = line
            points[index, len(line) :] = line[-1]
            valid[index, : len(line)] = True
        return cls(points, valid, np.asarray(list(kinds), dtype=str), np.asarray(list(ids), str))

    @property
    def num_polylines(self) -> int:
        return int(self.points.shape[0])

    def of_kind(self, *kinds: str) -> MapPolylines:
        """The polylines whose ``kind`` is one of ``kinds``."""
        keep = np.isin(self.kind, kinds)
        return MapPolylines(
            self.points[keep], self.point_valid[keep], self.kind[keep], self.ids[keep]
        )


def read_waymo_polylines(
    path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS
) -> MapPolylines:
    """Every ``roads`` feature of a Waymo Open Motion JSON (lanes, road lines, road edges,
    crosswalks, stop signs, speed bumps...) as :class:`MapPolylines`; errors and ``limits`` as
    :func:`~emdp_drive.sources.waymo.read_waymo_json`."""
    from .waymo import _load_json, _points

    source = str(path)
    scenario = _load_json(path, source, limits)
    roads = scenario.get("roads", []) if isinstance(scenario, dict) else None
    if not isinstance(roads, list):
        raise LogFormatError(f"{where(source, 'roads')}must be a list of map features")
    lines, kinds, ids = [], [], []
    for index, feature in enumerate(roads):
        if not isinstance(feature, dict):
            raise LogFormatError(f"{where(source, f'roads[{index}]')}is not an object")
        x, y = _points(
            feature.get("geometry"), None, source, f"roads[{index}].geometry", ("x", "y")
        )
        if x.size == 0:
            continue
        points = np.stack([x, y], -1)
        if not np.all(np.abs(points) <= 1e8):
            raise LogFormatError(f"{where(source, f'roads[{index}].geometry')}non-finite points")
        lines.append(points)
        kinds.append(str(feature.get("type", "unknown")))
        ids.append(str(feature.get("id", feature.get("map_element_id", index))))
    return MapPolylines.from_lists(lines, kinds, ids)


def read_argoverse_polylines(
    path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS
) -> MapPolylines:
    """The lane boundaries (``left_lane_boundary`` / ``right_lane_boundary``), crosswalk edges
    (``crosswalk_edge``) and drivable-area outlines (``drivable_area``) of an Argoverse 2
    ``log_map_archive_*.json`` as :class:`MapPolylines`; the JSON is read within ``limits``."""
    from ._stream import read_json_file
    from .argoverse import _boundary

    source = str(path)
    archive = read_json_file(
        path, limits=limits, what="an Argoverse 2 map archive (JSON)",
        fix="re-download the map archive",
    )  # fmt: skip
    if not isinstance(archive, dict):
        raise LogFormatError(f"{source}: the map archive must be a JSON object")
    lines, kinds, ids = [], [], []
    sections = (
        ("lane_segments", ("left_lane_boundary", "right_lane_boundary")),
        ("pedestrian_crossings", ("edge1", "edge2")),
        ("drivable_areas", ("area_boundary",)),
    )
    for section, keys in sections:
        entries = archive.get(section, {})
        if not isinstance(entries, dict):
            raise LogFormatError(f"{where(source, section)}must map ids to features")
        for key, feature in entries.items():
            if not isinstance(feature, dict):
                raise LogFormatError(f"{where(source, f'{section}[{key}]')}is not an object")
            for name in keys:
                lines.append(_boundary(feature.get(name), source, f"{section}[{key}].{name}"))
                kinds.append(
                    {"edge1": "crosswalk_edge", "edge2": "crosswalk_edge"}.get(
                        name, "drivable_area" if name == "area_boundary" else name
                    )
                )
                ids.append(str(key))
    return MapPolylines.from_lists(lines, kinds, ids)
