"""Top-down frames: the fast raster against a full-frame reference, the camera, the ghost, the
legend by agent type, the header text, the scale bar, the collision marker, the nose, the
extent caps, bad input."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from emdp_drive.errors import ConfigError
from emdp_drive.render import (
    AGENT_COLOURS,
    COLLISION_COLOUR,
    Camera,
    TopDownView,
    frame_camera,
    render_topdown,
    scale_bar_metres,
)
from emdp_drive.road import RoadGeometry

EGO_SIZE = (4.5, 1.8)
BACKGROUND = np.array([34, 34, 38])
GHOST_RED = np.array([255, 70, 70])


def _highway(lanes: int = 3, lane_width: float = 3.5, heading: float = 0.0) -> RoadGeometry:
    """Straight lanes 400 m long through the origin, along ``heading``."""
    direction = np.array([math.cos(heading), math.sin(heading)])
    normal = np.array([-direction[1], direction[0]])
    centre = [
        np.stack([-200 * direction, 200 * direction]) + (k - (lanes - 1) / 2) * lane_width * normal
        for k in range(lanes)
    ]
    return RoadGeometry(
        centerline=np.stack(centre),
        point_valid=np.ones((lanes, 2), bool),
        width=np.full(lanes, lane_width),
        lane_ids=[f"lane{k}" for k in range(lanes)],
    )


def _others(positions: list[tuple[float, float]], heading: float = 0.0) -> dict[str, np.ndarray]:
    n = len(positions)
    xy = np.array(positions, np.float64).reshape(n, 2)
    return {
        "x": xy[:, 0],
        "y": xy[:, 1],
        "heading": np.full(n, heading),
        "speed": np.full(n, 20.0),
        "length": np.full(n, 4.5),
        "width": np.full(n, 1.8),
        "valid": np.ones(n, bool),
    }


def _colour_count(image: np.ndarray, colour, tolerance: int = 6) -> int:
    return int((np.abs(image.astype(int) - np.asarray(colour)).sum(-1) <= tolerance).sum())


def _reference(ego, others, expert, road, view, camera):
    """The slow reference: every pixel tested against every primitive (the pre-issue-16
    renderer's full-frame masks, in camera coordinates)."""
    h, w, ppm = view.height_px, view.width_px, camera.pixels_per_metre
    px = ((np.arange(w) + 0.5 - w / 2) / ppm)[None, :].repeat(h, 0)
    py = ((h / 2 - np.arange(h) - 0.5) / ppm)[:, None].repeat(w, 1)
    image = np.broadcast_to(BACKGROUND.astype(np.float64), (h, w, 3)).copy()
    if road is not None:
        start, end, half = road.segments()
        a0, l0 = camera.to_camera(start[:, 0], start[:, 1])
        a1, l1 = camera.to_camera(end[:, 0], end[:, 1])
        on_road, edge = np.zeros((h, w), bool), np.zeros((h, w), bool)
        line = 0.6 / ppm
        for k in range(len(half)):
            sa, sl = a1[k] - a0[k], l1[k] - l0[k]
            u = np.clip(((px - a0[k]) * sa + (py - l0[k]) * sl) / (sa * sa + sl * sl), 0, 1)
            dist = np.hypot(px - a0[k] - u * sa, py - l0[k] - u * sl)
            on_road |= dist <= half[k]
            edge |= (np.abs(dist - half[k]) <= line) & (u > 0) & (u < 1)
        image[on_road] = [90, 90, 96]
        image[edge & on_road] = [150, 150, 150]

    def box(x, y, heading, length, width, colour, alpha=1.0, outline_px=0.0):
        along, left = camera.to_camera(x, y)
        length, width = max(length, 3 / ppm), max(width, 3 / ppm)
        c, s = math.cos(heading - camera.heading), math.sin(heading - camera.heading)
        dx, dy = px - along, py - left
        forward, side = dx * c + dy * s, -dx * s + dy * c
        u = np.abs(forward) - length / 2
        v = np.abs(side) - width / 2
        inside = (u <= 0) & (v <= 0)
        colour = np.asarray(colour, np.float64)
        fill = np.broadcast_to(colour, (h, w, 3)).copy()
        if outline_px:
            inside &= np.maximum(u, v) > -outline_px / ppm
        else:  # the nose: a triangle from the front's middle to min(L/3, W) behind it
            depth = min(length / 3, width)
            behind = length / 2 - forward
            nose = (behind <= depth) & (np.abs(side) <= 0.5 * width * behind / depth)
            fill[nose] = 0.45 * colour + 0.55 * 255.0
        image[inside] = (1 - alpha) * image[inside] + alpha * fill[inside]

    for k in np.flatnonzero(others["valid"]):
        box(
            *(others[f][k] for f in ("x", "y", "heading", "length", "width")),
            AGENT_COLOURS["vehicle"],
        )
    box(expert[0], expert[1], expert[2], *EGO_SIZE, GHOST_RED, alpha=view.ghost_alpha)
    box(ego[0], ego[1], ego[2], *EGO_SIZE, [60, 200, 90])
    box(expert[0], expert[1], expert[2], *EGO_SIZE, GHOST_RED, outline_px=2.0)
    return image.astype(np.uint8)


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_fast_raster_matches_the_full_frame_reference(heading):
    road = _highway(heading=heading)
    direction = np.array([math.cos(heading), math.sin(heading)])
    normal = np.array([-direction[1], direction[0]])
    spots = [12 * direction + 3.5 * normal, -15 * direction, 30 * direction - 3.5 * normal]
    others = _others([tuple(p) for p in spots], heading)
    others["valid"][1] = False  # an absent vehicle is not drawn
    ego = np.array([*(2 * direction + 0.8 * normal), heading + 0.1, 20.0])
    expert = np.array([*(4 * direction), heading, 20.0])
    view = TopDownView(annotate=False)
    camera = frame_camera(ego, EGO_SIZE, others, expert, road, view)
    frame = render_topdown(ego, EGO_SIZE, others, expert, road, view)
    reference = _reference(ego, others, expert, road, view, camera)
    assert frame.shape == (200, 400, 3) and frame.dtype == np.uint8
    mismatch = np.abs(frame.astype(int) - reference.astype(int)).max(axis=-1) > 1
    assert mismatch.sum() == 0, f"{mismatch.sum()} pixels differ from the reference"


def test_camera_frames_the_road_instead_of_empty_space():
    """Before: a fixed 4 px/m north-up camera; a 3-lane road filled ~20 % of the frame."""
    road = _highway()
    others = _others([(15.0, 3.5), (-12.0, -3.5)])
    ego = np.array([0.0, 0.0, 0.0, 25.0])
    expert = np.array([1.5, 0.0, 0.0, 25.0])

    def empty(view):
        frame = render_topdown(ego, EGO_SIZE, others, expert, road, view)
        return _colour_count(frame, BACKGROUND) / (view.width_px * view.height_px)

    before = empty(TopDownView(pixels_per_metre=4.0, follow_heading=False, annotate=False))
    assert before > 0.75
    assert empty(TopDownView(annotate=False)) < 0.6  # the 2:1 gymnasium frame, 50 m long
    assert empty(TopDownView(width_px=480, height_px=120, annotate=False)) < 0.35
    view = TopDownView(annotate=False)
    camera = frame_camera(ego, EGO_SIZE, others, expert, road, view)
    assert 400 / camera.pixels_per_metre >= view.min_span_m - 1e-9  # the look-ahead is kept
    assert camera.x == pytest.approx(0.75) and camera.y == pytest.approx(0.0, abs=1e-9)
    assert 3 * 3.5 <= camera.band_m <= 3 * 3.5 + 2, "the road and the cars beside it"


def test_camera_keeps_a_distant_expert_in_the_frame_and_turns_with_its_heading():
    heading = math.pi / 2  # a road going north
    road = _highway(heading=heading)
    ego = np.array([0.0, -40.0, heading, 20.0])
    expert = np.array([0.0, 40.0, heading, 20.0])
    frame = render_topdown(ego, EGO_SIZE, _others([]), expert, road, TopDownView(annotate=False))
    assert _colour_count(frame, [60, 200, 90]) > 20, "the ego is in the frame"
    assert _colour_count(frame, GHOST_RED) > 10, "the expert is in the frame"
    green_cols = np.flatnonzero((np.abs(frame.astype(int) - [60, 200, 90]).sum(-1) < 6).any(0))
    red_cols = np.flatnonzero((np.abs(frame.astype(int) - GHOST_RED).sum(-1) < 6).any(0))
    assert green_cols.mean() < 200 < red_cols.mean(), "north (the heading) points right"
    road_rows = (np.abs(frame.astype(int) - [90, 90, 96]).sum(-1) < 6).mean(axis=1)
    assert road_rows.max() > 0.8, "the road runs across the frame"


def test_ghost_outline_stays_visible_when_the_ego_covers_the_expert():
    """Before: a 35 % tint under the ego, invisible whenever the ego tracked the expert."""
    state = np.array([0.0, 0.0, 0.0, 10.0])
    frame = render_topdown(state, EGO_SIZE, _others([]), state.copy(), None, TopDownView())
    scene = frame[14:-14]
    ghost_px = _colour_count(scene, GHOST_RED)
    ppm = frame_camera(state, EGO_SIZE, _others([]), state, None, TopDownView()).pixels_per_metre
    perimeter = 2 * (EGO_SIZE[0] + EGO_SIZE[1]) * ppm
    assert ghost_px > perimeter, "an opaque outline around the whole box"
    assert tuple(frame[100, 200]) == (60, 200, 90), "the ego's inside is the ego's colour"


def test_legend_and_colours_follow_the_agent_types():
    others = _others([(10.0, 0.0), (-10.0, 3.5), (20.0, -3.5)])
    ego = np.array([0.0, 0.0, 0.0, 10.0])
    kinds = ["vehicle", "pedestrian", "cyclist"]
    typed = render_topdown(ego, EGO_SIZE, others, ego, _highway(), agent_type=kinds)
    plain = render_topdown(ego, EGO_SIZE, others, ego, _highway())
    footer = slice(-14, None)
    for kind in ("pedestrian", "cyclist"):
        assert _colour_count(typed[14:-14], AGENT_COLOURS[kind], 2) > 0, f"a {kind} is drawn"
        assert _colour_count(typed[footer], AGENT_COLOURS[kind], 2) > 0, f"{kind} in the legend"
        assert _colour_count(plain, AGENT_COLOURS[kind], 2) == 0
    assert _colour_count(plain[footer], AGENT_COLOURS["vehicle"], 2) > 0
    assert _colour_count(plain[footer], GHOST_RED, 2) > 0, "the expert ghost in the legend"
    # the types of the padding columns of a batch default to vehicles
    short = render_topdown(ego, EGO_SIZE, others, ego, None, agent_type=["pedestrian"])
    assert _colour_count(short, AGENT_COLOURS["pedestrian"], 2) > 0


def test_header_shows_the_time_and_the_distance():
    ego = np.array([0.0, 0.0, 0.0, 10.0])
    expert = np.array([3.0, 0.0, 0.0, 10.0])
    at_one = render_topdown(ego, EGO_SIZE, _others([]), expert, None, log_time=1.0)
    at_two = render_topdown(ego, EGO_SIZE, _others([]), expert, None, log_time=2.0)
    changed = np.flatnonzero((at_one != at_two).any(axis=(1, 2)))
    assert changed.size and changed.max() < 14, "only the header's text changes"
    farther = render_topdown(
        ego, EGO_SIZE, _others([]), expert + [1.0, 0, 0, 0], None, log_time=1.0
    )
    assert (farther[:14] != at_one[:14]).any(), "the distance is written"
    assert (at_one[:14] > 200).any(), "light text on the dark bar"


@pytest.mark.parametrize(
    ("ppm", "target_px", "metres"),
    [(8.0, 96, 10.0), (4.0, 80, 20.0), (10.0, 96, 5.0), (1.0, 96, 50.0)],
)
def test_scale_bar_is_a_round_length(ppm, target_px, metres):
    assert scale_bar_metres(ppm, target_px) == metres
    assert metres * ppm <= target_px < 2.5 * metres * ppm


def test_scale_bar_is_drawn_to_scale():
    ego = np.array([0.0, 0.0, 0.0, 10.0])
    view = TopDownView(pixels_per_metre=8.0)
    frame = render_topdown(ego, EGO_SIZE, _others([]), None, None, view)
    bar_row = frame[200 - 7]
    white = np.flatnonzero((bar_row > 200).all(axis=-1))
    runs = np.split(white, np.flatnonzero(np.diff(white) > 1) + 1)
    assert max(len(run) for run in runs) in (80, 81), "10 m at 8 px/m, ticks included"


def test_without_pillow_the_scene_is_drawn_and_a_warning_says_why(monkeypatch):
    import emdp_drive.render as render

    render._warn_no_pillow.cache_clear()
    monkeypatch.setitem(sys.modules, "PIL", None)
    ego = np.array([0.0, 0.0, 0.0, 10.0])
    with pytest.warns(UserWarning, match="Pillow is not installed"):
        bare = render_topdown(ego, EGO_SIZE, _others([(10.0, 0.0)]), ego, _highway())
    scene = render_topdown(
        ego, EGO_SIZE, _others([(10.0, 0.0)]), ego, _highway(), TopDownView(annotate=False)
    )
    np.testing.assert_array_equal(bare, scene)
    render._warn_no_pillow.cache_clear()


def test_a_fixed_camera_is_used_as_given():
    ego = np.array([0.0, 0.0, 0.0, 10.0])
    camera = Camera(20.0, 0.0, 0.0, 4.0)
    frame = render_topdown(ego, EGO_SIZE, _others([]), None, None, camera=camera)[14:-14]
    cols = np.flatnonzero((np.abs(frame.astype(int) - [60, 200, 90]).sum(-1) < 6).any(0))
    assert cols.mean() == pytest.approx(200 - 20 * 4, abs=1)


def test_bad_views_and_agent_types_are_config_errors():
    ego = np.array([0.0, 0.0, 0.0, 10.0])
    with pytest.raises(ConfigError, match="agent_type"):
        render_topdown(ego, EGO_SIZE, _others([(1.0, 0.0)]), agent_type=["vehicle", "vehicle"])
    with pytest.raises(ConfigError, match="unknown agent types"):
        render_topdown(ego, EGO_SIZE, _others([(1.0, 0.0)]), agent_type=["truck"])
    with pytest.raises(ConfigError, match="width_px"):
        TopDownView(width_px=0)
    with pytest.raises(ConfigError, match="pixels_per_metre"):
        TopDownView(pixels_per_metre=-1.0)
    with pytest.raises(ConfigError, match="ghost_alpha"):
        TopDownView(ghost_alpha=2.0)


COLLISION = np.array(COLLISION_COLOUR)


def _texts(monkeypatch) -> list[str]:
    """Every string the annotations draw (recorded from Pillow's ``ImageDraw.text``)."""
    from PIL import ImageDraw

    drawn: list[str] = []
    original = ImageDraw.ImageDraw.text

    def record(self, xy, text, *args, **kwargs):
        drawn.append(str(text))
        return original(self, xy, text, *args, **kwargs)

    monkeypatch.setattr(ImageDraw.ImageDraw, "text", record)
    return drawn


def test_collision_outlines_the_ego_and_the_box_it_overlaps(monkeypatch):
    """Before: a collision frame looked like any other (the boxes just touched)."""
    ego = np.array([0.0, 0.0, 0.0, 10.0])
    apart = render_topdown(ego, EGO_SIZE, _others([(8.0, 0.0)]), ego, _highway())
    assert _colour_count(apart, COLLISION, 2) == 0
    texts = _texts(monkeypatch)
    crash = render_topdown(ego, EGO_SIZE, _others([(3.5, 0.5)]), ego, _highway())
    scene = crash[14:-14]
    camera = frame_camera(ego, EGO_SIZE, _others([(3.5, 0.5)]), ego, _highway(), TopDownView())
    ppm = camera.pixels_per_metre
    marked = np.argwhere(np.abs(scene.astype(int) - COLLISION).sum(-1) <= 2)
    cols = marked[:, 1]
    ego_front = 200 + (EGO_SIZE[0] / 2 - camera.x) * ppm
    assert _colour_count(scene, COLLISION, 2) > 2 * (EGO_SIZE[0] + EGO_SIZE[1]) * ppm
    assert cols.max() > ego_front + ppm, "the other box's outline, beyond the ego's front"
    assert _colour_count(crash[-14:], COLLISION, 2) > 0, "a legend entry"
    assert "collision" in texts[-10:]


def test_legend_lists_only_what_the_frame_shows(monkeypatch):
    """Before: every kind of the log's columns, drawn or not."""
    others = _others([(10.0, 0.0), (600.0, 0.0), (12.0, 3.5)])
    others["valid"][2] = False  # a cyclist not present at this step
    ego = np.array([0.0, 0.0, 0.0, 10.0])
    texts = _texts(monkeypatch)
    frame = render_topdown(
        ego, EGO_SIZE, others, ego, _highway(), agent_type=["vehicle", "pedestrian", "cyclist"]
    )
    footer = frame[-14:]
    assert _colour_count(footer, AGENT_COLOURS["vehicle"], 2) > 0
    assert _colour_count(footer, AGENT_COLOURS["pedestrian"], 2) == 0, "600 m away: not shown"
    assert _colour_count(footer, AGENT_COLOURS["cyclist"], 2) == 0, "absent: not shown"
    assert "logged expert" in texts and "expert" not in texts
    assert "pedestrian" not in texts and "cyclist" not in texts
    texts.clear()
    render_topdown(ego, EGO_SIZE, _others([]), None, None)
    assert "ego" in texts and "logged expert" not in texts and "vehicle" not in texts


def test_a_nose_shows_the_direction_of_travel():
    ego = np.array([0.0, 0.0, 0.0, 10.0])
    view = TopDownView(annotate=False, follow_heading=False, pixels_per_metre=10.0)
    nose = 0.45 * np.array([60, 200, 90]) + 0.55 * 255

    def nose_cols(heading):
        frame = render_topdown(ego + [0, 0, heading, 0], EGO_SIZE, _others([]), None, None, view)
        return np.argwhere(np.abs(frame.astype(float) - nose).sum(-1) < 4)[:, 1]

    east, west = nose_cols(0.0), nose_cols(math.pi)
    assert east.size > 20 and west.size > 20
    assert east.min() > 200 and west.max() < 200, "the light triangle sits at the front"


def test_title_and_times_in_the_header(monkeypatch):
    ego = np.array([0.0, 0.0, 0.0, 10.0])
    expert = np.array([3.0, 0.0, 0.0, 10.0])
    texts = _texts(monkeypatch)
    view = TopDownView(width_px=800, height_px=400)
    render_topdown(
        ego, EGO_SIZE, _others([]), expert, None, view,
        log_time=12.5, scenario_start=10.0, title="ngsim trajectories.csv",
    )  # fmt: skip
    header = texts[0]
    assert header.startswith("ngsim trajectories.csv")
    assert "t 2.5 s (log 12.5 s)" in header and "ego to logged expert 3.00 m" in header


def test_a_far_expert_leaves_the_frame_and_an_arrow_points_to_it():
    ego = np.array([0.0, 0.0, 0.0, 20.0])
    expert = np.array([300.0, 0.0, 0.0, 20.0])
    view = TopDownView()
    camera = frame_camera(ego, EGO_SIZE, _others([]), expert, _highway(), view)
    assert 400 / camera.pixels_per_metre <= view.max_length_m + 1e-9, "not zoomed out to 300 m"
    along, _ = camera.to_camera(ego[0], ego[1])
    assert abs(along) <= view.max_length_m / 4 + 1e-9, "the ego stays in the middle half"
    frame = render_topdown(ego, EGO_SIZE, _others([]), expert, _highway(), view)
    red = np.argwhere(np.abs(frame[14:-14].astype(int) - GHOST_RED).sum(-1) <= 2)
    assert red.size and red[:, 1].min() > 360, "a red arrow on the right edge, towards it"


def test_a_whole_recording_site_is_not_squeezed_into_one_frame():
    """Before: NGSIM and highD frames (traffic over a whole site, no lanes) fitted a 160 m band
    into 212 rows: vehicles 6 px long."""
    rng = np.random.default_rng(0)
    spots = [tuple(p) for p in rng.uniform([-60, -80], [60, 80], (60, 2))]
    ego = np.array([0.0, 0.0, 0.0, 15.0])
    for view in (TopDownView(), TopDownView(width_px=480, height_px=240)):
        camera = frame_camera(ego, EGO_SIZE, _others(spots), ego, None, view)
        assert camera.pixels_per_metre >= min(
            view.scene_height_px / view.max_span_m, view.width_px / view.max_length_m
        )
        assert camera.pixels_per_metre >= 3.0, "a 4.5 m car is at least 13 px long"


def test_frames_name_their_source(monkeypatch, tmp_path):
    """Before: nothing in a frame said where the log came from (SUMO, NGSIM, ...)."""
    from dataclasses import replace

    from emdp_drive.envs import EgoReplayEnv, EgoReplayVecEnv
    from emdp_drive.render import log_title
    from emdp_drive.synthetic import lane_change_log

    log = lane_change_log(duration=4.0, seed=0)
    sumo = replace(log, metadata={**log.metadata, "source": "sumo", "path": "/data/highway.npz"})
    assert log_title(sumo, "car.3") == "sumo · highway.npz · ego 'car.3'"
    assert log_title(ego_id="ego", source="ngsim", file="a/us101.csv", name="us101:ego") == (
        "us101:ego · ngsim"
    )
    texts = _texts(monkeypatch)
    wide = TopDownView(width_px=800, height_px=400)
    env = EgoReplayEnv(sumo, render_mode="rgb_array", view=wide)
    env.reset(seed=0)
    env.render()
    assert texts[0].startswith("sumo · highway.npz · ego 'ego'"), texts[0]
    texts.clear()
    venv = EgoReplayVecEnv(sumo, num_envs=2, render_mode="rgb_array")
    venv.view = wide
    venv.reset()
    venv.get_images()
    assert sum(t.startswith("sumo · highway.npz · ego ") for t in texts) == 2, texts


@pytest.mark.parametrize("width", [300, 400, 800])
def test_the_header_is_never_cut_at_the_frame_edge(width):
    """Before: at 400 px the header ran off the right edge ("ego 15.0 m/"): crisp text is drawn
    a few per cent wider than Pillow's ``textlength`` says."""
    ego = np.array([0.0, 0.0, 0.0, 15.0])
    expert = np.array([3.0, 0.0, 0.0, 15.0])
    view = TopDownView(width_px=width, height_px=200)
    image = render_topdown(
        ego, EGO_SIZE, _others([]), expert, None, view,
        log_time=312.4, scenario_start=300.0, title="ngsim · trajectories-0750am.csv · ego '1234'",
    )  # fmt: skip
    header = image[: view.strip_px].astype(int)
    assert not (header[:, -4:] > 120).any(), "no text in the last 4 columns"
    assert (header[:, : width // 2] > 120).any(), "the header has text"


def test_compiled_road_masks_give_the_numpy_loops_pixels():
    """The compiled road raster tests only the pixels a segment can reach per row; the NumPy
    loop tests each segment's whole box: the masks must be the same, pixel for pixel."""
    from emdp_drive import _raster

    rng = np.random.default_rng(3)
    height, width, ppm = 120, 240, 9.0
    count = 300
    a0, l0 = rng.uniform(-15, 15, count), rng.uniform(-8, 8, count)
    angle, length = rng.uniform(-np.pi, np.pi, count), rng.exponential(4.0, count)
    length[:20] = 0.0  # points
    a1, l1 = a0 + length * np.cos(angle), l0 + length * np.sin(angle)
    a1[20:40], l1[40:60] = a0[20:40], l0[40:60]  # vertical and horizontal
    half = rng.uniform(0.5, 2.5, count)
    line = 0.6 / ppm
    pad = half + line
    windows = np.stack(
        [
            np.maximum(np.floor(height / 2 - (np.maximum(l0, l1) + pad) * ppm), 0),
            np.minimum(np.ceil(height / 2 - (np.minimum(l0, l1) - pad) * ppm), height),
            np.maximum(np.floor((np.minimum(a0, a1) - pad) * ppm + width / 2), 0),
            np.minimum(np.ceil((np.maximum(a0, a1) + pad) * ppm + width / 2), width),
        ],
        axis=1,
    ).astype(np.int64)
    args = (a0, l0, a1, l1, half, windows, line, ppm, height, width)
    road, edge = _raster.road_masks(*args)
    road_ref, edge_ref = _raster.road_masks_numpy(*args)
    assert road_ref.sum() > 1000 and edge_ref.sum() > 100
    assert np.array_equal(road, road_ref) and np.array_equal(edge, edge_ref)
