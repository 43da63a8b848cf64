"""Lanelet2 maps (``.osm``), the maps of INTERACTION and of inD / rounD / exiD, as roads.

A Lanelet2 map is OpenStreetMap XML: ``<node id lat lon>`` points (or local ``x``/``y``
attributes in INTERACTION's ``.osm_xy`` files, or ``local_x``/``local_y`` tags), ``<way>``
polylines of node references with ``type``/``subtype`` tags (``line_thin dashed``, ``curbstone``,
``virtual``...), and ``<relation>`` elements tagged ``type=lanelet`` whose ``left`` and ``right``
member ways bound one lane. :func:`read_lanelet2` reads

- every lanelet as a lane of a :class:`~emdp_drive.road.RoadGeometry`: its centre line is the
  mean of its two bounds, each resampled to the same number of points by arc length (the
  right bound reversed when it runs against the left one), its width the mean distance between
  the resampled bounds [m], its speed limit the ``speed_limit`` tag [km/h -> m/s] if present;
- every way as a :class:`~emdp_drive.sources.maps.MapPolylines` row (kind ``type[:subtype]``).

Coordinates: local ``x``/``y`` when the file has them; otherwise latitude/longitude [deg] are
projected with the Universal Transverse Mercator projection (WGS84, Krüger's series to the
sixth order: millimetres within a zone) in the zone of ``origin`` and shifted so that the origin
is (0, 0), which is Lanelet2's ``UtmProjector(Origin(lat, lon))``: INTERACTION's maps use
``origin=(0.0, 0.0)``. For inD / rounD / exiD pass ``utm_origin=(xUtmOrigin, yUtmOrigin)`` and
``origin=(latLocation, lonLocation)`` from the recording meta (the zone comes from the
location; the shift from the UTM origin), so the map lands in the tracks' frame.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits
from ..road import RoadGeometry
from ._dataset import COORDINATE_LIMIT, lanes_to_road, resample_polyline
from ._stream import CHUNK_BYTES, check_input_file, check_token_length, file_size
from .maps import MapPolylines

__all__ = ["Lanelet2Map", "read_lanelet2", "utm"]

# WGS84
DOM_COST = 16
"""Bytes of memory per byte of an ``.osm`` file once ElementTree has parsed it (a bound for the
size check; a parsed OSM file takes about ten times its size)."""

_A = 6378137.0
_F = 1.0 / 298.257223563
_K0 = 0.9996


def _krueger() -> tuple[float, list[float]]:
    n = _F / (2.0 - _F)
    rectifying = _A / (1.0 + n) * (1.0 + n**2 / 4.0 + n**4 / 64.0 + n**6 / 256.0)
    alpha = [
        n / 2 - 2 * n**2 / 3 + 5 * n**3 / 16 + 41 * n**4 / 180 - 127 * n**5 / 288
        + 7891 * n**6 / 37800,
        13 * n**2 / 48 - 3 * n**3 / 5 + 557 * n**4 / 1440 + 281 * n**5 / 630
        - 1983433 * n**6 / 1935360,
        61 * n**3 / 240 - 103 * n**4 / 140 + 15061 * n**5 / 26880 + 167603 * n**6 / 181440,
        49561 * n**4 / 161280 - 179 * n**5 / 168 + 6601661 * n**6 / 7257600,
        34729 * n**5 / 80640 - 3418889 * n**6 / 1995840,
        212378941 * n**6 / 319334400,
    ]  # fmt: skip
    return rectifying, alpha


_RECTIFYING, _ALPHA = _krueger()
_E = math.sqrt(_F * (2.0 - _F))  # first eccentricity


def utm_zone(lat: float, lon: float) -> int:
    """The UTM zone (1..60) of a point [deg] (the standard 6-degree zones, without the
    Norway / Svalbard exceptions)."""
    return math.floor((lon + 180.0) / 6.0) % 60 + 1


def utm(lat: np.ndarray, lon: np.ndarray, zone: int) -> tuple[np.ndarray, np.ndarray]:
    """(easting, northing) [m] of latitudes / longitudes [deg] in UTM ``zone`` (false
    easting 500 km; false northing 10,000 km south of the equator, decided per point)."""
    lat = np.radians(np.asarray(lat, np.float64))
    lon = np.radians(np.asarray(lon, np.float64))
    central = math.radians(6.0 * zone - 183.0)
    dlon = lon - central
    t = np.sinh(np.arctanh(np.sin(lat)) - _E * np.arctanh(_E * np.sin(lat)))
    xi = np.arctan2(t, np.cos(dlon))
    eta = np.arctanh(np.sin(dlon) / np.sqrt(1.0 + t * t))
    x, y = eta.copy(), xi.copy()
    for j, a in enumerate(_ALPHA, start=1):
        x += a * np.cos(2 * j * xi) * np.sinh(2 * j * eta)
        y += a * np.sin(2 * j * xi) * np.cosh(2 * j * eta)
    easting = 500000.0 + _K0 * _RECTIFYING * x
    northing = _K0 * _RECTIFYING * y
    northing = np.where(lat < 0, northing + 10_000_000.0, northing)
    return easting, northing


@dataclass(frozen=True)
class Lanelet2Map:
    """A Lanelet2 map: ``road`` (its lanelets as lanes, or None without lanelets),
    ``polylines`` (every way), ``lanelet_ids`` and ``source`` (the file)."""

    road: RoadGeometry | None
    polylines: MapPolylines
    lanelet_ids: list[str]
    source: str


def _number(text: str | None, source: str, label: str) -> float:
    try:
        value = float(text) if text is not None else math.nan
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise LogFormatError(f"{where(source, label)}{text!r} is not a number; fix the map")
    return value


def _parse_tree(path: str | os.PathLike[str], source: str, limits: Limits) -> ET.Element:
    """The XML tree of ``path``, parsed incrementally so that elements nested deeper than
    ``limits.max_xml_depth`` and a tag longer than ``limits.max_line_length`` bytes are refused
    while reading (expat keeps every open element and re-scans an unfinished tag per chunk)."""
    what = "a Lanelet2 map (.osm)"
    parser = ET.XMLPullParser(events=("start", "end"))
    depth, since_tag, root = 0, 0, None

    def drain() -> None:
        nonlocal depth, root
        for event, element in parser.read_events():
            if event == "start":
                depth += 1
                if depth > limits.max_xml_depth:
                    raise LogFormatError(
                        f"{source}: elements nested more than Limits.max_xml_depth="
                        f"{limits.max_xml_depth} deep; expected {what}"
                    )
            else:
                depth -= 1
                root = element

    with open(path, "rb") as handle:
        while chunk := handle.read(CHUNK_BYTES):
            since_tag = check_token_length(chunk, since_tag, source, limits, None, what)
            parser.feed(chunk)
            drain()
    parser.close()
    drain()
    if root is None:
        raise ET.ParseError("no element found")
    return root


def read_lanelet2(
    path: str | os.PathLike[str],
    *,
    origin: tuple[float, float] | None = None,
    utm_origin: tuple[float, float] | None = None,
    points_per_lane: int = 20,
    limits: Limits = DEFAULT_LIMITS,
) -> Lanelet2Map:
    """Read a Lanelet2 ``.osm`` / ``.osm_xy`` map (see the module docstring).

    Args:
        origin: (latitude, longitude) [deg] of the map frame's origin (INTERACTION: (0, 0));
            needed when the nodes carry only latitude / longitude.
        utm_origin: (easting, northing) [m] subtracted instead of the origin's own UTM
            coordinates (levelX's ``xUtmOrigin``, ``yUtmOrigin``).
        points_per_lane: points of each lane's centre line.
        limits: coordinates beyond ``limits.max_abs_position`` are refused, and the map is
            parsed as a tree in memory (~:data:`DOM_COST` bytes per byte of file), so a file
            over ``limits.max_decompressed_bytes / DOM_COST`` bytes is refused before parsing.
    """
    source = str(path)
    check_input_file(path, "a Lanelet2 map (.osm)")
    size = file_size(path)
    if size * DOM_COST > limits.max_decompressed_bytes:
        raise LogFormatError(
            f"{source}: a map of {size} bytes would take about {size * DOM_COST} bytes parsed, "
            f"beyond Limits.max_decompressed_bytes={limits.max_decompressed_bytes}; raise the "
            "limit if the map is real"
        )
    if not 2 <= int(points_per_lane) <= 1000:
        raise ConfigError(
            f"read_lanelet2: 'points_per_lane' must be in 2..1000, got {points_per_lane}"
        )
    try:
        root = _parse_tree(path, source, limits)
    except ET.ParseError as exc:
        raise LogFormatError(
            f"{source}: not valid XML ({exc}); the map file is cut or corrupt"
        ) from None
    if root.tag != "osm":
        raise LogFormatError(
            f"{source}: the XML root is <{root.tag}>, not <osm>; not a Lanelet2 map"
        )
    ids: list[str] = []
    local: list[tuple[float, float]] = []
    geo: list[tuple[float, float]] = []
    for node in root.iter("node"):
        node_id = node.get("id")
        label = f"node {node_id}"
        tags = {t.get("k"): t.get("v") for t in node.iter("tag")}
        if node.get("x") is not None and node.get("y") is not None:
            local.append(
                (
                    _number(node.get("x"), source, label + " x"),
                    _number(node.get("y"), source, label + " y"),
                )
            )
        elif "local_x" in tags and "local_y" in tags:
            local.append(
                (
                    _number(tags["local_x"], source, label + " local_x"),
                    _number(tags["local_y"], source, label + " local_y"),
                )
            )
        else:
            lat = _number(node.get("lat"), source, label + " lat")
            lon = _number(node.get("lon"), source, label + " lon")
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                raise LogFormatError(f"{where(source, label)}lat/lon ({lat}, {lon}) out of range")
            geo.append((lat, lon))
            local.append((math.nan, math.nan))
        ids.append(str(node_id))
    if not ids:
        raise LogFormatError(f"{source}: no <node> elements; not a Lanelet2 map")
    xy = np.array(local, np.float64)
    if geo:
        if origin is None:
            raise ConfigError(
                f"{source}: the nodes carry latitude/longitude only; pass origin=(lat, lon) of "
                "the map frame (INTERACTION: (0.0, 0.0); levelX: the recording's latLocation, "
                "lonLocation with utm_origin=(xUtmOrigin, yUtmOrigin)), or use the .osm_xy file"
            )
        lat0, lon0 = float(origin[0]), float(origin[1])
        zone = utm_zone(lat0, lon0)
        missing = np.isnan(xy[:, 0])
        geo_array = np.array(geo, np.float64)
        east, north = utm(geo_array[:, 0], geo_array[:, 1], zone)
        if utm_origin is None:
            east0, north0 = utm(np.array([lat0]), np.array([lon0]), zone)
            shift = (float(east0[0]), float(north0[0]))
        else:
            shift = (float(utm_origin[0]), float(utm_origin[1]))
        xy[missing, 0] = east - shift[0]
        xy[missing, 1] = north - shift[1]
    bound = min(COORDINATE_LIMIT, limits.max_abs_position)
    if not np.all(np.abs(xy) <= bound):
        raise LogFormatError(f"{source}: node coordinates beyond ±{bound:g} m")
    index = {node_id: i for i, node_id in enumerate(ids)}

    ways: dict[str, np.ndarray] = {}
    kinds: list[str] = []
    way_ids: list[str] = []
    for way in root.iter("way"):
        way_id = str(way.get("id"))
        refs = [nd.get("ref") for nd in way.iter("nd")]
        unknown = [r for r in refs if r not in index]
        if unknown:
            raise LogFormatError(
                f"{where(source, f'way {way_id}')}refers to node {unknown[0]}, which the map "
                "lacks; the file is cut or edited"
            )
        if not refs:
            continue
        ways[way_id] = xy[[index[r] for r in refs]]
        tags = {t.get("k"): t.get("v") for t in way.iter("tag")}
        kind = tags.get("type", "unknown") or "unknown"
        if tags.get("subtype"):
            kind += f":{tags['subtype']}"
        kinds.append(kind)
        way_ids.append(way_id)
    if not ways:
        raise LogFormatError(f"{source}: no <way> elements; not a Lanelet2 map")
    polylines = MapPolylines.from_lists(list(ways.values()), kinds, way_ids)

    centres, widths, limits, lanelet_ids = [], [], [], []
    count = int(points_per_lane)
    for relation in root.iter("relation"):
        tags = {t.get("k"): t.get("v") for t in relation.iter("tag")}
        if tags.get("type") != "lanelet":
            continue
        relation_id = str(relation.get("id"))
        members = {m.get("role"): m.get("ref") for m in relation.iter("member")}
        bounds = []
        for role in ("left", "right"):
            ref = members.get(role)
            if ref not in ways:
                raise LogFormatError(
                    f"{where(source, f'relation {relation_id}')}lanelet without its {role} "
                    f"bound (way {ref}); fix the map"
                )
            bounds.append(ways[str(ref)])
        left, right = bounds
        if left.shape[0] < 2 or right.shape[0] < 2:
            continue  # a degenerate bound: no lane
        # bounds usually run the same way; a right bound drawn backwards is reversed
        if np.linalg.norm(left[0] - right[-1]) < np.linalg.norm(left[0] - right[0]):
            right = right[::-1]
        left_points = resample_polyline(left, count)
        right_points = resample_polyline(right, count)
        centres.append((left_points + right_points) / 2.0)
        widths.append(float(np.linalg.norm(left_points - right_points, axis=1).mean()))
        limit = tags.get("speed_limit")
        try:
            limits.append(float(str(limit).split()[0]) / 3.6 if limit else math.nan)
        except ValueError:
            limits.append(math.nan)
        lanelet_ids.append(relation_id)
    road = None
    if centres:
        known = [value for value in limits if math.isfinite(value)]
        road = lanes_to_road(
            centres,
            lanelet_ids,
            widths=[max(w, 0.5) for w in widths],
            speed_limits=[v if math.isfinite(v) else 0.0 for v in limits] if known else None,
        )
    return Lanelet2Map(road=road, polylines=polylines, lanelet_ids=lanelet_ids, source=source)
