"""Lanelet2 maps: the UTM projection against known values, lanelets as lanes, the readers that
take a map (INTERACTION, levelX). The maps are written here from the Lanelet2 OSM layout."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import ConfigError, EmdpError, LogFormatError
from emdp_drive.sources.lanelet2 import read_lanelet2, utm, utm_zone


def test_utm_matches_reference_values():
    east, north = utm(np.array([0.0, 0.0, 45.0, -33.0]), np.array([3.0, 0.0, 3.0, 3.0]), 31)
    assert east[0] == pytest.approx(500000.0) and north[0] == pytest.approx(0.0)
    assert east[1] == pytest.approx(166021.4431, abs=1e-3)  # 0 N 0 E in zone 31
    assert north[2] == pytest.approx(0.9996 * 4984944.378, abs=0.01)  # the meridian arc to 45 N
    assert east[3] == pytest.approx(500000.0) and north[3] > 6e6  # south: false northing
    left, _ = utm(np.array([10.0]), np.array([2.0]), 31)
    right, _ = utm(np.array([10.0]), np.array([4.0]), 31)
    assert left[0] + right[0] == pytest.approx(1e6)  # symmetric about the central meridian
    assert utm_zone(0.0, 0.0) == 31 and utm_zone(48.1, 11.6) == 32 and utm_zone(0, 179.9) == 60


def _map(path: Path, nodes: dict[int, str], ways: dict[int, tuple[list[int], str]], lanelets):
    lines = ['<?xml version="1.0"?>', '<osm version="0.6">']
    lines += [f'  <node id="{i}" {attrs}/>' for i, attrs in nodes.items()]
    for way_id, (refs, kind) in ways.items():
        lines.append(f'  <way id="{way_id}">')
        lines += [f'    <nd ref="{r}"/>' for r in refs]
        lines.append(f'    <tag k="type" v="{kind.split(":")[0]}"/>')
        if ":" in kind:
            lines.append(f'    <tag k="subtype" v="{kind.split(":")[1]}"/>')
        lines.append("  </way>")
    for relation_id, left, right, tags in lanelets:
        lines.append(f'  <relation id="{relation_id}">')
        lines.append(f'    <member type="way" role="left" ref="{left}"/>')
        lines.append(f'    <member type="way" role="right" ref="{right}"/>')
        lines.append('    <tag k="type" v="lanelet"/>')
        lines += [f'    <tag k="{k}" v="{v}"/>' for k, v in tags.items()]
        lines.append("  </relation>")
    lines.append("</osm>")
    path.write_text("\n".join(lines) + "\n")
    return path


def _two_lanes(path: Path, coords) -> Path:
    """Two 3.5 m lanes along +x from x = 0 to 60 m, boundaries y = 0, 3.5, 7 (the outer
    right bound drawn backwards: a lanelet runs along its left bound)."""
    nodes, k = {}, 1
    ids = {}
    for row, y in enumerate((0.0, 3.5, 7.0)):
        for column, x in enumerate((0.0, 30.0, 60.0)):
            nodes[k] = coords(x, y)
            ids[row, column] = k
            k += 1
    ways = {
        10: ([ids[0, c] for c in range(3)][::-1], "line_thin:solid"),
        11: ([ids[1, c] for c in range(3)], "line_thin:dashed"),
        12: ([ids[2, c] for c in range(3)], "curbstone"),
    }
    lanelets = [(100, 11, 10, {"speed_limit": "50"}), (101, 12, 11, {})]
    return _map(path, nodes, ways, lanelets)


def test_lanelets_become_lanes_with_centres_widths_and_limits(tmp_path):
    path = _two_lanes(tmp_path / "map.osm_xy", lambda x, y: f'x="{x}" y="{y}"')
    lanelets = read_lanelet2(path)
    road = lanelets.road
    assert road is not None and lanelets.lanelet_ids == ["100", "101"]
    np.testing.assert_allclose(road.width, [3.5, 3.5], atol=1e-9)
    np.testing.assert_allclose(road.centerline[0][road.point_valid[0]][:, 1], 1.75, atol=1e-9)
    np.testing.assert_allclose(road.centerline[1][road.point_valid[1]][:, 1], 5.25, atol=1e-9)
    centre = road.centerline[0][road.point_valid[0]]
    assert centre[0, 0] == pytest.approx(0.0) and centre[-1, 0] == pytest.approx(60.0)
    np.testing.assert_allclose(road.speed_limit, [50 / 3.6, 0.0], rtol=1e-6)
    assert sorted(lanelets.polylines.kind.tolist()) == [
        "curbstone",
        "line_thin:dashed",
        "line_thin:solid",
    ]
    tagged = _two_lanes(
        tmp_path / "tags.osm",
        lambda x, y: (
            f'lat="0" lon="0"><tag k="local_x" v="{x}"/><tag k="local_y" v="{y}"/></node><node id="-1" lat="0" lon="0"'
        ),
    )
    with pytest.raises(ConfigError, match="origin"):  # the stray lat/lon-only node needs one
        read_lanelet2(tagged)


def test_latitude_longitude_are_projected_about_the_origin(tmp_path):
    metres_per_degree = 2 * math.pi * 6378137.0 / 360  # at the equator

    def coords(x, y):
        return f'lat="{y / metres_per_degree:.12f}" lon="{x / metres_per_degree:.12f}"'

    path = _two_lanes(tmp_path / "map.osm", coords)
    with pytest.raises(ConfigError, match=r"origin=\(lat, lon\)"):
        read_lanelet2(path)
    road = read_lanelet2(path, origin=(0.0, 0.0)).road
    assert road is not None
    centre = road.centerline[0][road.point_valid[0]]
    # UTM zone 31 at 3 degrees from its meridian: scale 0.9996 * (1 + 3 deg^2 / 2) ~ 1.00097
    assert centre[0, 0] == pytest.approx(0.0, abs=1e-6)
    assert centre[-1, 0] == pytest.approx(60.0 * 1.00097, rel=5e-4)
    # a degree of latitude is 110,574 m at the equator (a degree of longitude 111,319 m)
    assert centre[0, 1] == pytest.approx(1.75 * 110574.3 / metres_per_degree * 1.00097, rel=5e-4)
    shifted = read_lanelet2(path, origin=(0.0, 0.0), utm_origin=(166000.0, 0.0)).road
    assert shifted is not None
    assert shifted.centerline[0, 0, 0] == pytest.approx(21.4431, abs=1e-3)


def test_broken_maps_are_named(tmp_path):
    bad = tmp_path / "bad.osm"
    bad.write_text("<osm><node id='1' x='0' y='0'/><way id='2'><nd ref='9'/></way></osm>")
    with pytest.raises(LogFormatError, match="way 2.*node 9"):
        read_lanelet2(bad)
    bad.write_text(
        "<osm><node id='1' x='0' y='0'/><node id='2' x='1' y='0'/>"
        "<way id='3'><nd ref='1'/><nd ref='2'/></way>"
        "<relation id='4'><member type='way' role='left' ref='3'/>"
        "<tag k='type' v='lanelet'/></relation></osm>"
    )
    with pytest.raises(LogFormatError, match="relation 4.*right bound"):
        read_lanelet2(bad)
    bad.write_text("<gpx/>")
    with pytest.raises(LogFormatError, match="not <osm>"):
        read_lanelet2(bad)
    bad.write_text("<osm><node id='1' x='nan' y='0'/></osm>")
    with pytest.raises(LogFormatError, match="node 1 x"):
        read_lanelet2(bad)
    bad.write_text("<osm><node")
    with pytest.raises(LogFormatError, match="not valid XML"):
        read_lanelet2(bad)


def test_interaction_and_levelx_take_their_maps(tmp_path):
    import test_sources_interaction as interaction
    import test_sources_levelx as levelx
    from _datasets import scene

    from emdp_drive.sources.interaction import read_interaction
    from emdp_drive.sources.levelx import read_levelx

    osm = _two_lanes(tmp_path / "map.osm_xy", lambda x, y: f'x="{x}" y="{y}"')
    tracks = interaction.write_recording(tmp_path, scene(num_steps=20))
    log = read_interaction(tracks, map=osm)
    assert log.road is not None and log.road.num_lanes == 2
    assert log.metadata["map_file"] == "map.osm_xy"

    folder = tmp_path / "levelx"
    folder.mkdir()
    recording = levelx.write_recording(folder, scene(num_steps=30, dt=0.04))
    with pytest.raises(LogFormatError, match="latlocation"):
        read_levelx(recording, map=osm)  # highD's meta has no location: named
    meta = folder / "01_recordingMeta.csv"
    header, row = meta.read_text().strip().split("\n")
    meta.write_text(f"{header},latLocation,lonLocation,xUtmOrigin,yUtmOrigin\n{row},0,0,0,0\n")
    log = read_levelx(recording, map=osm)
    assert log.road is not None and log.road.num_lanes == 2


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_mutated_maps_load_or_are_refused(tmp_path, data):
    """Byte-mutated Lanelet2 files: only our errors escape; what loads is finite."""
    path = _two_lanes(tmp_path / "seed.osm_xy", lambda x, y: f'x="{x}" y="{y}"')
    raw = bytearray(path.read_bytes())
    for _ in range(data.draw(st.integers(1, 6))):
        position = data.draw(st.integers(0, len(raw) - 1))
        choice = data.draw(st.sampled_from(["set", "delete", "insert"]))
        if choice == "set":
            raw[position] = data.draw(st.integers(0, 255))
        elif choice == "delete":
            del raw[position : position + data.draw(st.integers(1, 12))]
        else:
            raw[position:position] = data.draw(
                st.sampled_from([b"<", b'"', b"nan", b"1e400", b"-"])
            )
    path.write_bytes(bytes(raw))
    try:
        lanelets = read_lanelet2(path, origin=(0.0, 0.0))
    except EmdpError:
        return
    assert np.isfinite(lanelets.polylines.points).all()
    if lanelets.road is not None:
        assert np.isfinite(lanelets.road.centerline).all() and (lanelets.road.width > 0).all()
