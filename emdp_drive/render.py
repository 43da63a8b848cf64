"""Top-down RGB frames of a stitched driving state: road, replayed traffic, ego, logged expert.

A frame has three layers. The *scene* (road, replayed road users coloured by
:data:`~emdp_drive.driving_log.AGENT_TYPES`, the ego, the logged expert as a ghost; every filled box
has a light nose triangle at its front, so the direction of travel shows; the ego and every box it
overlaps are outlined in :data:`COLLISION_COLOUR`) is rasterised with NumPy, box by box inside
each box's pixel bounds, so it needs no other package. The *annotations* (a header with an optional
title, the time and the ego-to-logged-expert distance, a "collision" label at the ego, an arrow at
the frame's edge towards a logged expert out of view, a footer with a legend of what the frame
shows and a scale bar) need Pillow's embedded default font; without Pillow they are left out, with
one warning. The *camera* (:class:`Camera`) is chosen from the scene by :func:`frame_camera`:
centred on the ego/expert pair (on the ego, shifted towards the expert, when the pair is far
apart), rotated so the expert's heading points right, zoomed so
the road and the traffic beside the pair fill the frame's height, never wider than
``max_span_m`` across nor longer than ``max_length_m`` along: a whole recording site (NGSIM,
highD) is not squeezed into one frame.
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._raster import road_masks
from .driving_log import AGENT_TYPES, DrivingLog
from .errors import ConfigError
from .geometry import boxes_overlap
from .road import RoadGeometry

__all__ = [
    "AGENT_COLOURS",
    "COLLISION_COLOUR",
    "Camera",
    "TopDownView",
    "frame_camera",
    "log_title",
    "render_topdown",
    "scale_bar_metres",
]

_BACKGROUND = np.array([34, 34, 38], np.float64)
_ROAD = np.array([90, 90, 96], np.float64)
_LANE_EDGE = np.array([150, 150, 150], np.float64)
_EGO = np.array([60, 200, 90], np.float64)
_GHOST = np.array([255, 70, 70], np.float64)
_TEXT = (235, 235, 235)
COLLISION_COLOUR: tuple[int, int, int] = (255, 225, 0)
"""RGB of the outline around the ego and every box it overlaps, and of the "collision" label."""
_NOSE_WHITE = 0.55  # the nose triangle: the box colour this far towards white

AGENT_COLOURS: dict[str, tuple[int, int, int]] = {
    "vehicle": (70, 130, 220),
    "pedestrian": (245, 175, 40),
    "cyclist": (190, 100, 230),
    "other": (200, 200, 200),
}
"""RGB of the replayed road users by :data:`~emdp_drive.driving_log.AGENT_TYPES`."""

_STRIP_PX = 14  # header / footer height [px] of frames up to 280 px: one line of an 11 px font
_MIN_BOX_PX = 3.0  # a pedestrian at 4 px/m is still a visible dot


@dataclass(frozen=True, slots=True)
class TopDownView:
    """Camera and overlays of :func:`render_topdown`.

    Attributes:
        width_px: image width [px].
        height_px: image height [px].
        pixels_per_metre: zoom [px/m]; None (default) chooses it per frame from the scene
            (:func:`frame_camera`), between ``min_pixels_per_metre`` and ``max_pixels_per_metre``.
        follow_heading: rotate the world so the expert's heading (the ego's without an expert)
            points right; False draws north-up (+x right, +y up).
        min_span_m: the shortest stretch [m] shown along the heading (the look-ahead and
            -behind, together); the auto zoom never shows less.
        max_span_m: the widest band [m] across the heading the auto zoom fits (caps the road at
            junctions and the traffic of a whole recording site).
        max_length_m: the longest stretch [m] along the heading the auto zoom fits; an ego
            farther than this from the logged expert is followed alone (an arrow at the edge
            points to the expert).
        margin_m: free space [m] kept around the ego and the expert.
        min_pixels_per_metre: lower bound of the auto zoom [px/m].
        max_pixels_per_metre: upper bound of the auto zoom [px/m].
        ghost_alpha: opacity of the expert ghost's fill; its outline is always opaque and drawn
            over the ego, so the ghost stays visible when the ego covers it.
        annotate: draw the header (log time, ego-to-expert distance, ego speed) and the footer
            (legend, scale bar); needs Pillow.
    """

    width_px: int = 400
    height_px: int = 200
    pixels_per_metre: float | None = None
    follow_heading: bool = True
    min_span_m: float = 50.0
    max_span_m: float = 40.0
    max_length_m: float = 120.0
    margin_m: float = 3.0
    min_pixels_per_metre: float = 1.0
    max_pixels_per_metre: float = 12.0
    ghost_alpha: float = 0.45
    annotate: bool = True

    def __post_init__(self) -> None:
        for name in ("width_px", "height_px"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 16:
                raise ConfigError(f"TopDownView: field {name!r} must be an integer >= 16 px")
        positive = ["min_span_m", "max_span_m", "max_length_m"]
        positive += ["min_pixels_per_metre", "max_pixels_per_metre"]
        if self.pixels_per_metre is not None:
            positive.append("pixels_per_metre")
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"TopDownView: field {name!r} must be > 0, got {value}")
        if self.min_pixels_per_metre > self.max_pixels_per_metre:
            raise ConfigError(
                "TopDownView: 'min_pixels_per_metre' must not exceed 'max_pixels_per_metre'"
            )
        if not (np.isfinite(self.margin_m) and self.margin_m >= 0):
            raise ConfigError(f"TopDownView: field 'margin_m' must be >= 0, got {self.margin_m}")
        if not 0.0 <= self.ghost_alpha <= 1.0:
            raise ConfigError(
                f"TopDownView: 'ghost_alpha' must be in [0, 1], got {self.ghost_alpha}"
            )

    @property
    def strip_px(self) -> int:
        """Height [px] of the header and of the footer: 14 px, 5 % of taller frames."""
        return max(_STRIP_PX, round(0.05 * self.height_px))

    @property
    def scene_height_px(self) -> int:
        """Rows between the header and the footer (the whole height without annotations)."""
        return self.height_px - (2 * self.strip_px if self.annotate else 0)


@dataclass(frozen=True, slots=True)
class Camera:
    """Where a frame looks.

    Attributes:
        x, y: world point [m] drawn at the centre of the frame.
        heading: world direction [rad] drawn pointing right (0 = north-up).
        pixels_per_metre: zoom [px/m].
        band_m: the width [m] across the heading the scene needs (the ego/expert pair, the road
            and the road users near them; :func:`frame_camera`), e.g. to size a clip's frames.
    """

    x: float
    y: float
    heading: float
    pixels_per_metre: float
    band_m: float = 0.0

    def to_camera(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points [m] -> (along, left) [m] in the camera frame (along points right)."""
        c, s = math.cos(self.heading), math.sin(self.heading)
        dx, dy = np.asarray(x, np.float64) - self.x, np.asarray(y, np.float64) - self.y
        return dx * c + dy * s, -dx * s + dy * c


def _others_arrays(others: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {k: np.asarray(others[k], np.float64) for k in ("x", "y", "heading", "length", "width")}
    out["valid"] = np.asarray(others["valid"], bool)
    return out


def _types(agent_type: Sequence[str] | np.ndarray | None, count: int) -> np.ndarray:
    """``[count]`` agent types: ``agent_type`` padded with "vehicle" (the replay's padding
    columns of a batch of logs are never valid)."""
    kinds = np.full(count, "vehicle", dtype=object)
    if agent_type is None:
        return kinds
    given = np.asarray(agent_type, dtype=str)
    if given.ndim != 1 or given.size > count:
        raise ConfigError(
            f"render_topdown: 'agent_type' must be [M] with M <= {count} (the replayed columns), "
            f"got shape {given.shape}"
        )
    unknown = sorted(set(given.tolist()) - set(AGENT_TYPES))
    if unknown:
        raise ConfigError(
            f"render_topdown: unknown agent types {unknown[:5]} in 'agent_type'; use "
            f"{', '.join(AGENT_TYPES)}"
        )
    kinds[: given.size] = given
    return kinds


def frame_camera(
    ego: np.ndarray,
    ego_size: tuple[float, float],
    others: Mapping[str, np.ndarray],
    expert: np.ndarray | None = None,
    road: RoadGeometry | None = None,
    view: TopDownView | None = None,
) -> Camera:
    """The camera :func:`render_topdown` uses for this scene (arguments as there).

    Centre: the midpoint of the ego and the expert, but at most a quarter of ``max_length_m``
    along and of ``max_span_m`` across the heading from the ego (a distant expert leaves the
    frame; the ego never gets near its edge). Stretch along the heading: the pair's, at least ``min_span_m``, at most
    ``max_length_m``. Band across it: the pair's boxes (plus ``margin_m``) joined with the road
    and the replayed road users within the visible stretch, symmetric about the centre, at most
    ``max_span_m`` (unless the ego's own box needs more). Zoom: the band fills the rows between
    header and footer, unless that would show less than the stretch along the heading; a fixed
    ``pixels_per_metre`` overrides it.
    """
    view = view or TopDownView()
    ego = np.asarray(ego, np.float64)
    anchor = ego if expert is None else np.asarray(expert, np.float64)
    heading = float(anchor[2]) if view.follow_heading else 0.0
    # half extents of the ego's box in the camera frame (the ghost has the same box)
    turned = float(ego[2]) - heading
    length, width = float(ego_size[0]), float(ego_size[1])
    reach_along = 0.5 * (length * abs(math.cos(turned)) + width * abs(math.sin(turned)))
    reach = 0.5 * (length * abs(math.sin(turned)) + width * abs(math.cos(turned)))
    reach_along, reach = reach_along + view.margin_m, reach + view.margin_m
    # the expert in the ego's camera frame; the centre goes halfway to it, but no farther from
    # the ego than a quarter of the longest view, so the ego stays in the frame's middle half
    on_ego = Camera(float(ego[0]), float(ego[1]), heading, 1.0)
    to_along, to_left = on_ego.to_camera(anchor[0], anchor[1])
    free_along = min(view.max_length_m / 4, max(view.max_length_m / 2 - reach_along, 0.0))
    free_left = min(view.max_span_m / 4, max(view.max_span_m / 2 - reach, 0.0))
    shift_along = float(np.clip(to_along / 2, -free_along, free_along))
    shift_left = float(np.clip(to_left / 2, -free_left, free_left))
    c, s = math.cos(heading), math.sin(heading)
    mid = np.array(
        [ego[0] + shift_along * c - shift_left * s, ego[1] + shift_along * s + shift_left * c]
    )
    probe = Camera(float(mid[0]), float(mid[1]), heading, 1.0)
    pair = ego[None, :2] if expert is None else np.stack([ego[:2], anchor[:2]])
    along, left = probe.to_camera(pair[:, 0], pair[:, 1])
    needed_along = float(np.abs(along).max()) + reach_along
    half_along = max(view.min_span_m / 2, min(needed_along, view.max_length_m / 2))
    low, high = float(left.min()) - reach, float(left.max()) + reach
    if road is not None:
        start, end, half = road.segments()
        if start.shape[0]:
            a0, l0 = probe.to_camera(start[:, 0], start[:, 1])
            a1, l1 = probe.to_camera(end[:, 0], end[:, 1])
            # clip each segment to |along| <= half_along (parametric); lateral is linear in u
            span = a1 - a0
            with np.errstate(divide="ignore", invalid="ignore"):
                u_lo = np.where(span != 0, (-half_along - a0) / span, -np.inf)
                u_hi = np.where(span != 0, (half_along - a0) / span, np.inf)
            u_first = np.clip(np.minimum(u_lo, u_hi), 0, 1)
            u_last = np.clip(np.maximum(u_lo, u_hi), 0, 1)
            inside = (u_last > u_first) | ((span == 0) & (np.abs(a0) <= half_along))
            if inside.any():
                lat_a = l0 + u_first * (l1 - l0)
                lat_b = l0 + u_last * (l1 - l0)
                lows = np.minimum(lat_a, lat_b)[inside] - half[inside]
                highs = np.maximum(lat_a, lat_b)[inside] + half[inside]
                low = min(low, float(lows.min()))
                high = max(high, float(highs.max()))
    arrays = _others_arrays(others)
    if arrays["valid"].any():
        o_along, o_left = probe.to_camera(
            arrays["x"][arrays["valid"]], arrays["y"][arrays["valid"]]
        )
        near = np.abs(o_along) <= half_along
        if near.any():
            size = 0.5 * np.hypot(arrays["length"], arrays["width"])[arrays["valid"]][near]
            low = min(low, float((o_left[near] - size).min()))
            high = max(high, float((o_left[near] + size).max()))
    # the frame is centred on the pair, so the band it must show is symmetric about it; the
    # ego's own box is always in it
    ego_band = 2 * (abs(float(probe.to_camera(ego[0], ego[1])[1])) + reach)
    band = max(min(2 * max(-low, high), view.max_span_m), ego_band)
    if view.pixels_per_metre is not None:
        zoom = float(view.pixels_per_metre)
    else:
        zoom = min(view.scene_height_px / band, view.width_px / (2 * half_along))
        zoom = float(np.clip(zoom, view.min_pixels_per_metre, view.max_pixels_per_metre))
    return Camera(float(mid[0]), float(mid[1]), heading, zoom, band)


class _Canvas:
    """A float RGB image and its pixel grid in camera metres; every primitive is rasterised
    only inside its own pixel bounds."""

    def __init__(self, view: TopDownView, camera: Camera) -> None:
        self.view, self.camera = view, camera
        self.image = np.broadcast_to(_BACKGROUND, (view.height_px, view.width_px, 3)).copy()
        self.ppm = camera.pixels_per_metre

    def _window(
        self, along: np.ndarray, left: np.ndarray, pad_m: float
    ) -> tuple[slice, slice, np.ndarray, np.ndarray] | None:
        """Pixel rows/cols covering the points (+ ``pad_m``) and their camera coordinates."""
        view, ppm = self.view, self.ppm
        c_lo = math.floor((float(along.min()) - pad_m) * ppm + view.width_px / 2)
        c_hi = math.ceil((float(along.max()) + pad_m) * ppm + view.width_px / 2)
        r_lo = math.floor(view.height_px / 2 - (float(left.max()) + pad_m) * ppm)
        r_hi = math.ceil(view.height_px / 2 - (float(left.min()) - pad_m) * ppm)
        c_lo, r_lo = max(c_lo, 0), max(r_lo, 0)
        c_hi, r_hi = min(c_hi, view.width_px), min(r_hi, view.height_px)
        if c_lo >= c_hi or r_lo >= r_hi:
            return None
        cols = (np.arange(c_lo, c_hi) + 0.5 - view.width_px / 2) / ppm
        rows = (view.height_px / 2 - np.arange(r_lo, r_hi) - 0.5) / ppm
        return slice(r_lo, r_hi), slice(c_lo, c_hi), cols[None, :], rows[:, None]

    def box(
        self,
        along: float,
        left: float,
        heading: float,
        length: float,
        width: float,
        colour: np.ndarray,
        alpha: float = 1.0,
        outline_px: float = 0.0,
        nose: bool = True,
    ) -> bool:
        """Fill (``alpha`` < 1 blends) or, with ``outline_px`` > 0, stroke an oriented box; a
        filled box gets a light nose triangle at its front (apex at the front's middle, base
        across the box ``min(length / 3, width)`` behind it). True when any of it is in view."""
        floor = _MIN_BOX_PX / self.ppm
        length, width = max(length, floor), max(width, floor)
        reach = 0.5 * math.hypot(length, width)
        window = self._window(np.array([along]), np.array([left]), reach + 1.0 / self.ppm)
        if window is None:
            return False
        rows, cols, px, py = window
        c, s = math.cos(heading), math.sin(heading)
        dx, dy = px - along, py - left
        forward, side = dx * c + dy * s, -dx * s + dy * c
        u = np.abs(forward) - length / 2
        v = np.abs(side) - width / 2
        inside = (u <= 0) & (v <= 0)
        if not inside.any():
            return False
        patch = self.image[rows, cols]
        if outline_px > 0:
            inside &= np.maximum(u, v) > -outline_px / self.ppm
            patch[inside] = (1 - alpha) * patch[inside] + alpha * colour
            return True
        fill = np.broadcast_to(colour, patch.shape).copy()
        if nose:
            depth = min(length / 3, width)
            behind = length / 2 - forward  # [m] from the front edge
            fill[inside & (behind <= depth) & (np.abs(side) <= 0.5 * width * behind / depth)] = (
                1 - _NOSE_WHITE
            ) * colour + _NOSE_WHITE * 255.0
        patch[inside] = (1 - alpha) * patch[inside] + alpha * fill[inside]
        return True

    def road(self, road: RoadGeometry) -> None:
        start, end, half = road.segments()
        if start.shape[0] == 0:
            return
        a0, l0 = self.camera.to_camera(start[:, 0], start[:, 1])
        a1, l1 = self.camera.to_camera(end[:, 0], end[:, 1])
        line = 0.6 / self.ppm  # lane edges about one pixel wide
        # only the segments whose padded box meets the frame (a city map holds thousands):
        # the same test as _window's, over all segments at once
        view, ppm = self.view, self.ppm
        pad = half + line
        c_lo = (np.minimum(a0, a1) - pad) * ppm + view.width_px / 2
        c_hi = (np.maximum(a0, a1) + pad) * ppm + view.width_px / 2
        r_lo = view.height_px / 2 - (np.maximum(l0, l1) + pad) * ppm
        r_hi = view.height_px / 2 - (np.minimum(l0, l1) - pad) * ppm
        seen = (c_hi > 0) & (c_lo < view.width_px) & (r_hi > 0) & (r_lo < view.height_px)
        keep = np.flatnonzero(seen)
        # each visible segment's pixel bounds, as _window gives them: [r_lo, r_hi, c_lo, c_hi]
        windows = np.stack(
            [
                np.maximum(np.floor(r_lo[keep]), 0),
                np.minimum(np.ceil(r_hi[keep]), view.height_px),
                np.maximum(np.floor(c_lo[keep]), 0),
                np.minimum(np.ceil(c_hi[keep]), view.width_px),
            ],
            axis=1,
        ).astype(np.int64)
        on_road, edge = road_masks(
            a0[keep], l0[keep], a1[keep], l1[keep], half[keep], windows, line, ppm,
            view.height_px, view.width_px,
        )  # fmt: skip
        self.image[on_road] = _ROAD
        self.image[edge & on_road] = _LANE_EDGE


def log_title(
    log: DrivingLog | None = None,
    ego_id: str | None = None,
    *,
    source: str | None = None,
    file: str | os.PathLike[str] | None = None,
    name: str | None = None,
) -> str:
    """A frame's header title: ``"sumo · highway.npz · ego 'car.3'"``, the log's source
    (``metadata['source']``), its file (``metadata['path']``, else its ``metadata['scenario']``)
    and the ego. ``source``, ``file`` and ``name`` (shown first, e.g. a scenario's) replace or
    add to what ``log`` says; parts already in ``name`` are not repeated."""
    meta = {} if log is None else log.metadata
    source = source if source is not None else str(meta.get("source") or "") or None
    if file is None and meta.get("path"):
        file = str(meta["path"])
    where = Path(file).name if file is not None else None
    if where is None and meta.get("scenario"):
        where = str(meta["scenario"])
    parts = [] if name is None else [name]
    if source:
        parts.append(source)
    if where and not (name and Path(where).stem in name):
        parts.append(where)
    if ego_id is not None and not (name and str(ego_id) in name):
        parts.append(f"ego {str(ego_id)!r}")
    return " · ".join(parts)


def render_topdown(
    ego: np.ndarray,
    ego_size: tuple[float, float],
    others: Mapping[str, np.ndarray],
    expert: np.ndarray | None = None,
    road: RoadGeometry | None = None,
    view: TopDownView | None = None,
    *,
    agent_type: Sequence[str] | np.ndarray | None = None,
    log_time: float | None = None,
    scenario_start: float | None = None,
    title: str | None = None,
    camera: Camera | None = None,
) -> np.ndarray:
    """An ``[H, W, 3]`` uint8 image of the scene around the ego and the logged expert.

    Args:
        ego: ``[4]`` simulated ego (x [m], y [m], heading [rad], speed [m/s]).
        ego_size: (length [m], width [m]) of the ego (the expert ghost has the same size).
        others: replayed road users, each ``[N]``: x, y, heading, length, width, valid.
        expert: ``[4]`` the logged expert ego at the same step, drawn as a ghost (a red
            outline over a translucent fill).
        road: lanes to draw under the road users.
        view: size, camera rules and overlays (:class:`TopDownView`).
        agent_type: ``[M]`` (M <= N) the kind of the first M replayed columns
            (:data:`~emdp_drive.driving_log.AGENT_TYPES`, e.g. ``DrivingLog.agent_type``); the
            rest and the default are "vehicle".
        log_time: the step's time [s] in the log's clock, shown in the header when given.
        scenario_start: the scenario's first step in the log's clock [s]; with ``log_time``
            the header shows the time since the start first, then the log time.
        title: shown first in the header (e.g. the log's source and file, or the scenario).
        camera: a fixed camera (e.g. one zoom for every frame of a clip); default
            :func:`frame_camera` of this scene.

    The ego and every valid road user whose box overlaps the ego's (the separating-axis test
    of the collision termination, :func:`~emdp_drive.geometry.boxes_overlap`) are outlined in
    :data:`COLLISION_COLOUR`; the legend lists only what the frame shows.
    """
    view = view or TopDownView()
    ego = np.asarray(ego, np.float64)
    arrays = _others_arrays(others)
    kinds = _types(agent_type, arrays["valid"].shape[0])
    camera = camera or frame_camera(ego, ego_size, others, expert, road, view)
    canvas = _Canvas(view, camera)
    if road is not None:
        canvas.road(road)

    length, width = float(ego_size[0]), float(ego_size[1])
    size = np.array([length, width])
    hit = arrays["valid"] & boxes_overlap(
        ego[0], ego[1], ego[2], size[0], size[1],
        arrays["x"], arrays["y"], arrays["heading"], arrays["length"], arrays["width"],
    )  # fmt: skip
    shown: set[str] = set()
    boxes: dict[int, tuple[float, float, float, float, float]] = {}
    valid = np.flatnonzero(arrays["valid"])
    if valid.size:
        o_along, o_left = camera.to_camera(arrays["x"][valid], arrays["y"][valid])
        for k, index in enumerate(valid):  # boxes in view only; each in its own pixel bounds
            boxes[int(index)] = (
                float(o_along[k]),
                float(o_left[k]),
                float(arrays["heading"][index]) - camera.heading,
                float(arrays["length"][index]),
                float(arrays["width"][index]),
            )
            colour = np.asarray(AGENT_COLOURS[str(kinds[index])], np.float64)
            if canvas.box(*boxes[int(index)], colour):
                shown.add(str(kinds[index]))
    ghost = None
    ghost_in_view = False
    if expert is not None:
        e_along, e_left = camera.to_camera(expert[0], expert[1])
        ghost = (float(e_along), float(e_left), float(expert[2]) - camera.heading, length, width)
        ghost_in_view = canvas.box(*ghost, _GHOST, alpha=view.ghost_alpha)
    g_along, g_left = camera.to_camera(ego[0], ego[1])
    own = (float(g_along), float(g_left), float(ego[2]) - camera.heading, length, width)
    canvas.box(*own, _EGO)
    if ghost is not None:  # the outline over the ego: visible however well the ego tracks
        canvas.box(*ghost, _GHOST, outline_px=2.0)
    collided = bool(hit.any())
    if collided:  # over everything: the pair of boxes that touch
        stroke = max(2.0, 0.006 * view.height_px)
        marker = np.asarray(COLLISION_COLOUR, np.float64)
        for index in np.flatnonzero(hit):
            canvas.box(*boxes[int(index)], marker, outline_px=stroke)
        canvas.box(*own, marker, outline_px=stroke)
    image = canvas.image.astype(np.uint8)
    if view.annotate:
        drawn = _Drawn(shown, ghost, ghost_in_view, own if collided else None)
        image = _annotate(image, view, camera, ego, expert, drawn, log_time, scenario_start, title)
    return image


@dataclass(frozen=True, slots=True)
class _Drawn:
    """What the scene layer drew, for the annotations: the agent kinds in view, the ghost's
    camera box and whether it is in view, the ego's camera box when it collides."""

    kinds: set[str]
    ghost: tuple[float, float, float, float, float] | None
    ghost_in_view: bool
    collision: tuple[float, float, float, float, float] | None


# --------------------------------------------------------------------------------------------
# Annotations (Pillow)
# --------------------------------------------------------------------------------------------


def scale_bar_metres(pixels_per_metre: float, target_px: float) -> float:
    """The largest 1, 2 or 5 x 10^k metres no longer than ``target_px`` at this zoom."""
    target = target_px / pixels_per_metre
    exponent = math.floor(math.log10(target))
    for mantissa in (5.0, 2.0, 1.0):
        if mantissa * 10.0**exponent <= target:
            return mantissa * 10.0**exponent
    return 10.0**exponent  # unreachable: 1 x 10^floor(log10 t) <= t


@functools.cache
def _font(size: int = 11) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)  # Pillow >= 10.1 with FreeType: scalable
    except (TypeError, OSError):
        return ImageFont.load_default()  # the old bitmap font


@functools.cache
def _warn_no_pillow() -> None:
    warnings.warn(
        "render_topdown: Pillow is not installed, so frames have no time, distance, legend or "
        "scale bar (pip install pillow, or TopDownView(annotate=False) to silence this)",
        stacklevel=3,
    )


_CRISP_WIDTH = 1.04
"""How much wider than Pillow's ``textlength`` crisp (``fontmode = "1"``) text is drawn: hinted
to whole pixels, 2-3 % wider at 11 px."""


def _text_width(draw: Any, text: str, font: Any) -> float:
    """The width [px] ``text`` takes when drawn."""
    return draw.textlength(text, font=font) * _CRISP_WIDTH


def _fit(draw: Any, text: str, font: Any, width: float) -> str:
    """``text`` cut (with an ellipsis) to at most ``width`` px."""
    if _text_width(draw, text, font) <= width:
        return text
    while text and _text_width(draw, text + "…", font) > width:
        text = text[:-1]
    return text + "…"


def _to_pixel(view: TopDownView, camera: Camera, along: float, left: float) -> tuple[float, float]:
    """Camera metres -> (column, row) [px] of the image."""
    ppm = camera.pixels_per_metre
    return view.width_px / 2 + along * ppm, view.height_px / 2 - left * ppm


def _annotate(
    image: np.ndarray,
    view: TopDownView,
    camera: Camera,
    ego: np.ndarray,
    expert: np.ndarray | None,
    drawn: _Drawn,
    log_time: float | None,
    scenario_start: float | None,
    title: str | None,
) -> np.ndarray:
    try:
        from PIL import Image, ImageDraw
    except ImportError:
        _warn_no_pillow()
        return image
    strip = view.strip_px
    shaded = image.astype(np.float64)
    shaded[:strip] *= 0.3  # translucent bars: the scene stays faintly visible under the text
    shaded[-strip:] *= 0.3
    canvas = Image.fromarray(shaded.astype(np.uint8), "RGB")
    draw = ImageDraw.Draw(canvas)
    draw.fontmode = "1"  # crisp, unblended text: a few colours, so GIFs stay small
    font = _font(strip - 3)
    text_y = 1

    # the facts in full, or shorter where a narrow frame would cut them (a title goes first)
    long, short = [], []
    if log_time is not None:
        if scenario_start is None:
            long.append(f"t {log_time:.1f} s")
        else:
            long.append(f"t {log_time - scenario_start:.1f} s (log {log_time:.1f} s)")
        short.append(long[-1])
    if expert is not None:
        distance = math.hypot(ego[0] - expert[0], ego[1] - expert[1])
        long.append(f"ego to logged expert {distance:.2f} m")
        short.append(f"to expert {distance:.1f} m")
    long.append(f"ego {ego[3]:.1f} m/s")
    short.append(f"{ego[3]:.1f} m/s")
    header = "   ".join(long)
    if _text_width(draw, header, font) > view.width_px - 8:
        header = "  ".join(short)
    if title:
        room = view.width_px - 8 - _text_width(draw, "   " + header, font)
        if room > _text_width(draw, "…", font) * 4:
            header = _fit(draw, title, font, room) + "   " + header
    draw.text((4, text_y), _fit(draw, header, font, view.width_px - 8), fill=_TEXT, font=font)

    top, bottom = strip, view.height_px - strip  # the scene's rows
    if expert is not None and not drawn.ghost_in_view and drawn.ghost is not None:
        # an arrow on the frame's edge, pointing at the logged expert out of view
        col, row = _to_pixel(view, camera, drawn.ghost[0], drawn.ghost[1])
        cx, cy = view.width_px / 2, (top + bottom) / 2
        dx, dy = col - cx, row - cy
        inset = strip * 0.9
        scale = min(
            (view.width_px / 2 - inset) / max(abs(dx), 1e-9),
            ((bottom - top) / 2 - inset) / max(abs(dy), 1e-9),
        )
        tip = (cx + dx * scale, cy + dy * scale)
        norm = math.hypot(dx, dy) or 1.0
        ux, uy = dx / norm, dy / norm
        size = 0.8 * strip
        base = (tip[0] - ux * size, tip[1] - uy * size)
        corners = [
            tip,
            (base[0] - uy * size / 2, base[1] + ux * size / 2),
            (base[0] + uy * size / 2, base[1] - ux * size / 2),
        ]
        draw.polygon(corners, fill=tuple(int(v) for v in _GHOST), outline=_TEXT)
    if drawn.collision is not None:
        along, left, _, length, width = drawn.collision
        col, row = _to_pixel(view, camera, along, left)
        reach = 0.5 * math.hypot(length, width) * camera.pixels_per_metre
        label = "collision"
        text_w = _text_width(draw, label, font)
        x = min(max(col - text_w / 2, 2), view.width_px - text_w - 2)
        y = row - reach - strip - 2
        if y < top + 1:  # no room above the ego: below it
            y = row + reach + 2
        y = min(max(y, top + 1), bottom - strip)
        draw.rectangle((x - 2, y, x + text_w + 2, y + strip - 2), fill=(20, 20, 20))
        draw.text((x, y), label, fill=COLLISION_COLOUR, font=font)

    swatch = strip - 4
    y0, y1 = view.height_px - strip + 2, view.height_px - 3
    x = 4
    entries: list[tuple[str, str, tuple[int, int, int]]] = [("fill", "ego", (60, 200, 90))]
    if expert is not None:
        entries.append(("outline", "logged expert", (255, 70, 70)))
    entries += [("fill", kind, AGENT_COLOURS[kind]) for kind in AGENT_TYPES if kind in drawn.kinds]
    if drawn.collision is not None:
        entries.append(("outline", "collision", COLLISION_COLOUR))
    for style, label, colour in entries:
        if style == "fill":
            draw.rectangle((x, y0, x + swatch, y1), fill=colour)
        else:
            draw.rectangle((x, y0, x + swatch, y1), outline=colour, width=2)
        x += swatch + 4
        draw.text((x, view.height_px - strip + text_y), label, fill=_TEXT, font=font)
        x += int(_text_width(draw, label, font)) + 8

    metres = scale_bar_metres(camera.pixels_per_metre, 0.2 * view.width_px)
    bar_px = round(metres * camera.pixels_per_metre)
    label = f"{metres:g} m"
    right = view.width_px - 6 - int(_text_width(draw, label, font)) - 4
    if right - bar_px > x:  # the legend comes first on narrow frames
        y = view.height_px - strip // 2
        draw.line((right - bar_px, y, right, y), fill=_TEXT, width=2)
        for tick in (right - bar_px, right):
            draw.line((tick, y - 3, tick, y + 3), fill=_TEXT, width=1)
        draw.text((right + 4, view.height_px - strip + text_y), label, fill=_TEXT, font=font)
    return np.asarray(canvas, np.uint8).copy()
