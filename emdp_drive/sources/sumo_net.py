"""SUMO road networks: the lanes of a ``net.xml`` as a :class:`~emdp_drive.road.RoadGeometry`.

Streamed like every reader here (no whole-file DOM); the facade :mod:`emdp_drive.sources.sumo`
re-exports :func:`read_sumo_net`.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits
from ..road import RoadGeometry
from ._dataset import pad_polylines
from ._stream import parse_float, stream_xml

__all__ = ["COORDINATE_LIMIT", "DEFAULT_LANE_WIDTH", "read_sumo_net"]

DEFAULT_LANE_WIDTH = 3.2
"""SUMO's lane width [m] when a ``<lane>`` of a net.xml has no ``width`` attribute."""

COORDINATE_LIMIT = DEFAULT_LIMITS.max_abs_position
"""|x|, |y| beyond this [m] are rejected as corrupt (Earth-sized maps stay far below)."""


# -- network lanes --------------------------------------------------------------------------------


def read_sumo_net(
    path: str | os.PathLike[str], *, internal: bool = True, limits: Limits = DEFAULT_LIMITS
) -> RoadGeometry:
    """The lanes of a SUMO ``net.xml`` (streamed) as a :class:`RoadGeometry`.

    Every ``<lane>`` of a vehicle edge becomes one polyline from its ``shape`` (x, y [m], z
    dropped) with its ``width`` [m] (:data:`DEFAULT_LANE_WIDTH` when absent) and its ``speed``
    limit [m/s] (0 = unknown when absent). Junction-internal
    lanes (``function="internal"``) are kept when ``internal`` (vehicles drive on them inside
    intersections); pedestrian crossings, walking areas and pedestrian-only lanes are dropped.
    Coordinates beyond ``limits.max_abs_position`` are refused; a gzipped network is inflated
    within ``limits``.
    """
    source = str(path)
    lanes: list[np.ndarray] = []
    widths: list[float] = []
    speeds: list[float] = []
    lane_ids: list[str] = []
    state = {"root": False, "edge_function": ""}

    def start(tag: str, attrs: dict[str, str], line: int) -> None:
        if not state["root"]:
            if tag != "net":
                raise LogFormatError(
                    f"{where(source, None, line)}root element is <{tag}>, not <net>; pass a SUMO "
                    "network (.net.xml written by netconvert or netgenerate)"
                )
            state["root"] = True
            return
        if tag == "edge":
            state["edge_function"] = attrs.get("function", "normal")
            return
        if tag != "lane":
            return
        function = state["edge_function"]
        if function in ("crossing", "walkingarea") or (function == "internal" and not internal):
            return
        if attrs.get("allow") == "pedestrian":
            return
        lane_id = attrs.get("id", f"lane@{line}")
        shape = attrs.get("shape")
        if shape is None:
            raise LogFormatError(
                f"{where(source, 'shape', line)}<lane id={lane_id!r}> has no shape; re-build "
                "the network with netconvert"
            )
        try:
            points = np.array(
                [[float(c) for c in point.split(",")[:2]] for point in shape.split()],
                np.float64,
            )
        except ValueError:
            raise LogFormatError(
                f"{where(source, 'shape', line)}<lane id={lane_id!r}> shape is not a list of "
                "'x,y' points; re-build the network with netconvert"
            ) from None
        if points.ndim != 2 or points.shape[0] < 2 or points.shape[1] != 2:
            raise LogFormatError(
                f"{where(source, 'shape', line)}<lane id={lane_id!r}> needs >= 2 'x,y' points"
            )
        if not np.all(np.abs(points) <= limits.max_abs_position):
            raise LogFormatError(
                f"{where(source, 'shape', line)}<lane id={lane_id!r}> has non-finite or huge "
                "coordinates"
            )
        width = parse_float(
            attrs,
            "width",
            source=source,
            line=line,
            element="lane",
            limit=1e3,
            fix="lane widths are positive numbers in metres",
            default=DEFAULT_LANE_WIDTH,
        )
        if width <= 0:
            raise LogFormatError(f"{where(source, 'width', line)}lane width must be > 0")
        speed = parse_float(
            attrs,
            "speed",
            source=source,
            line=line,
            element="lane",
            limit=150.0,
            fix="lane speeds are non-negative numbers in m/s",
            default=0.0,
        )
        lanes.append(points)
        widths.append(width)
        speeds.append(max(speed, 0.0))
        lane_ids.append(lane_id)

    def end(tag: str, line: int) -> None:
        if tag == "edge":
            state["edge_function"] = ""

    stream_xml(path, start, end, what="a SUMO network (<net>)", limits=limits)
    if not lanes:
        raise LogFormatError(f"{source}: the network has no vehicle lanes")
    centerline, point_valid = pad_polylines(lanes)
    return RoadGeometry(
        centerline=centerline,
        point_valid=point_valid,
        width=widths,
        lane_ids=lane_ids,
        speed_limit=speeds,
    )
