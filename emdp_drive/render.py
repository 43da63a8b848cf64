"""Top-down RGB frames of a stitched driving state: road, replayed traffic, ego, expert ghost.

A frame has three layers. The *scene* (road, replayed road users coloured by
:data:`~emdp_drive.log_replay.AGENT_TYPES`, the ego, the logged expert as a ghost) is rasterised
with NumPy, box by box inside each box's pixel bounds, so it needs no other package. The
*annotations* (a header with the log time and the ego-to-expert distance, a footer with a legend
and a scale bar) need Pillow's embedded default font; without Pillow they are left out, with one
warning. The *camera* (:class:`Camera`) is chosen from the scene by :func:`frame_camera`: centred
on the ego/expert pair, rotated so the expert's heading points right, zoomed so the road and the
traffic beside the pair fill the frame's height.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError
from .log_replay import AGENT_TYPES
from .road import RoadGeometry

__all__ = [
    "AGENT_COLOURS",
    "Camera",
    "TopDownView",
    "frame_camera",
    "render_topdown",
    "scale_bar_metres",
]

_BACKGROUND = np.array([34, 34, 38], np.float64)
_ROAD = np.array([90, 90, 96], np.float64)
_LANE_EDGE = np.array([150, 150, 150], np.float64)
_EGO = np.array([60, 200, 90], np.float64)
_GHOST = np.array([255, 70, 70], np.float64)
_TEXT = (235, 235, 235)

AGENT_COLOURS: dict[str, tuple[int, int, int]] = {
    "vehicle": (70, 130, 220),
    "pedestrian": (245, 175, 40),
    "cyclist": (190, 100, 230),
    "other": (200, 200, 200),
}
"""RGB of the replayed road users by :data:`~emdp_drive.log_replay.AGENT_TYPES`."""

_STRIP_PX = 14  # header / footer height [px]: one line of the 11 px default font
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
        max_span_m: the widest band [m] across the heading the auto zoom tries to fit (caps the
            road at junctions).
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
    max_span_m: float = 120.0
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
        positive = ["min_span_m", "max_span_m", "min_pixels_per_metre", "max_pixels_per_metre"]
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
    def scene_height_px(self) -> int:
        """Rows between the header and the footer (the whole height without annotations)."""
        return self.height_px - (2 * _STRIP_PX if self.annotate else 0)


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

    Centre: the midpoint of the ego and the expert. The band to show across the heading is the
    pair's boxes (plus ``margin_m``) joined with the road and the replayed road users within
    the visible stretch, capped at ``max_span_m / 2`` beyond the pair, symmetric about the
    centre. Zoom: the band fills the rows between header and footer, unless that would show
    less than ``min_span_m`` along the heading; a fixed ``pixels_per_metre`` overrides it.
    """
    view = view or TopDownView()
    ego = np.asarray(ego, np.float64)
    anchor = ego if expert is None else np.asarray(expert, np.float64)
    heading = float(anchor[2]) if view.follow_heading else 0.0
    pair = ego[None, :2] if expert is None else np.stack([ego[:2], anchor[:2]])
    mid = pair.mean(axis=0)
    probe = Camera(float(mid[0]), float(mid[1]), heading, 1.0)
    along, left = probe.to_camera(pair[:, 0], pair[:, 1])
    # half extents of the ego's box in the camera frame (the ghost has the same box)
    turned = float(ego[2]) - heading
    length, width = float(ego_size[0]), float(ego_size[1])
    reach_along = 0.5 * (length * abs(math.cos(turned)) + width * abs(math.sin(turned)))
    reach = 0.5 * (length * abs(math.sin(turned)) + width * abs(math.cos(turned)))
    reach_along, reach = reach_along + view.margin_m, reach + view.margin_m
    half_along = max(view.min_span_m / 2, float(np.abs(along).max()) + reach_along)
    low, high = float(left.min()) - reach, float(left.max()) + reach
    cap_low, cap_high = low - view.max_span_m / 2, high + view.max_span_m / 2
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
    # the frame is centred on the pair, so the band it must show is symmetric about it
    band = 2 * max(-max(low, cap_low), min(high, cap_high))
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
    ) -> None:
        """Fill (``alpha`` < 1 blends) or, with ``outline_px`` > 0, stroke an oriented box."""
        floor = _MIN_BOX_PX / self.ppm
        length, width = max(length, floor), max(width, floor)
        reach = 0.5 * math.hypot(length, width)
        window = self._window(np.array([along]), np.array([left]), reach + 1.0 / self.ppm)
        if window is None:
            return
        rows, cols, px, py = window
        c, s = math.cos(heading), math.sin(heading)
        dx, dy = px - along, py - left
        u = np.abs(dx * c + dy * s) - length / 2
        v = np.abs(-dx * s + dy * c) - width / 2
        inside = (u <= 0) & (v <= 0)
        if outline_px > 0:
            inside &= np.maximum(u, v) > -outline_px / self.ppm
        patch = self.image[rows, cols]
        patch[inside] = (1 - alpha) * patch[inside] + alpha * colour

    def road(self, road: RoadGeometry) -> None:
        start, end, half = road.segments()
        if start.shape[0] == 0:
            return
        a0, l0 = self.camera.to_camera(start[:, 0], start[:, 1])
        a1, l1 = self.camera.to_camera(end[:, 0], end[:, 1])
        line = 0.6 / self.ppm  # lane edges about one pixel wide
        on_road = np.zeros(self.image.shape[:2], bool)
        edge = np.zeros(self.image.shape[:2], bool)
        for k in range(start.shape[0]):  # segments, not road users
            window = self._window(
                np.array([a0[k], a1[k]]), np.array([l0[k], l1[k]]), float(half[k]) + line
            )
            if window is None:
                continue
            rows, cols, px, py = window
            sa, sl = a1[k] - a0[k], l1[k] - l0[k]
            u = np.clip(
                ((px - a0[k]) * sa + (py - l0[k]) * sl) / max(sa * sa + sl * sl, 1e-12), 0, 1
            )
            dist = np.hypot(px - a0[k] - u * sa, py - l0[k] - u * sl)
            on_road[rows, cols] |= dist <= half[k]
            edge[rows, cols] |= (np.abs(dist - half[k]) <= line) & (u > 0) & (u < 1)  # no end caps
        self.image[on_road] = _ROAD
        self.image[edge & on_road] = _LANE_EDGE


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
    camera: Camera | None = None,
) -> np.ndarray:
    """An ``[H, W, 3]`` uint8 image of the scene around the ego and the expert.

    Args:
        ego: ``[4]`` simulated ego (x [m], y [m], heading [rad], speed [m/s]).
        ego_size: (length [m], width [m]) of the ego (the expert ghost has the same size).
        others: replayed road users, each ``[N]``: x, y, heading, length, width, valid.
        expert: ``[4]`` the logged expert ego at the same step, drawn as a ghost (a red
            outline over a translucent fill).
        road: lanes to draw under the road users.
        view: size, camera rules and overlays (:class:`TopDownView`).
        agent_type: ``[M]`` (M <= N) the kind of the first M replayed columns
            (:data:`~emdp_drive.log_replay.AGENT_TYPES`, e.g. ``DrivingLog.agent_type``); the
            rest and the default are "vehicle".
        log_time: the step's time [s] in the log's clock, shown in the header when given.
        camera: a fixed camera (e.g. one zoom for every frame of a clip); default
            :func:`frame_camera` of this scene.
    """
    view = view or TopDownView()
    ego = np.asarray(ego, np.float64)
    arrays = _others_arrays(others)
    kinds = _types(agent_type, arrays["valid"].shape[0])
    camera = camera or frame_camera(ego, ego_size, others, expert, road, view)
    canvas = _Canvas(view, camera)
    if road is not None:
        canvas.road(road)

    valid = np.flatnonzero(arrays["valid"])
    if valid.size:
        o_along, o_left = camera.to_camera(arrays["x"][valid], arrays["y"][valid])
        for k, index in enumerate(valid):  # boxes in view only; each in its own pixel bounds
            canvas.box(
                float(o_along[k]),
                float(o_left[k]),
                float(arrays["heading"][index]) - camera.heading,
                float(arrays["length"][index]),
                float(arrays["width"][index]),
                np.asarray(AGENT_COLOURS[str(kinds[index])], np.float64),
            )
    length, width = float(ego_size[0]), float(ego_size[1])
    ghost = None
    if expert is not None:
        e_along, e_left = camera.to_camera(expert[0], expert[1])
        ghost = (float(e_along), float(e_left), float(expert[2]) - camera.heading, length, width)
        canvas.box(*ghost, _GHOST, alpha=view.ghost_alpha)
    g_along, g_left = camera.to_camera(ego[0], ego[1])
    canvas.box(float(g_along), float(g_left), float(ego[2]) - camera.heading, length, width, _EGO)
    if ghost is not None:  # the outline over the ego: visible however well the ego tracks
        canvas.box(*ghost, _GHOST, outline_px=2.0)
    image = canvas.image.astype(np.uint8)
    if view.annotate:
        image = _annotate(image, view, camera, ego, expert, kinds, log_time)
    return image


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
def _font() -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=11)  # Pillow >= 10.1 with FreeType: scalable
    except (TypeError, OSError):
        return ImageFont.load_default()  # the old bitmap font


@functools.cache
def _warn_no_pillow() -> None:
    warnings.warn(
        "render_topdown: Pillow is not installed, so frames have no time, distance, legend or "
        "scale bar (pip install pillow, or TopDownView(annotate=False) to silence this)",
        stacklevel=3,
    )


def _annotate(
    image: np.ndarray,
    view: TopDownView,
    camera: Camera,
    ego: np.ndarray,
    expert: np.ndarray | None,
    kinds: np.ndarray,
    log_time: float | None,
) -> np.ndarray:
    try:
        from PIL import Image, ImageDraw
    except ImportError:
        _warn_no_pillow()
        return image
    strip = _STRIP_PX
    shaded = image.astype(np.float64)
    shaded[:strip] *= 0.3  # translucent bars: the scene stays faintly visible under the text
    shaded[-strip:] *= 0.3
    canvas = Image.fromarray(shaded.astype(np.uint8), "RGB")
    draw = ImageDraw.Draw(canvas)
    draw.fontmode = "1"  # crisp, unblended text: a few colours, so GIFs stay small
    font = _font()

    header = []
    if log_time is not None:
        header.append(f"t {log_time:.1f} s")
    if expert is not None:
        header.append(f"ego to expert {math.hypot(ego[0] - expert[0], ego[1] - expert[1]):.2f} m")
    header.append(f"ego {ego[3]:.1f} m/s")
    draw.text((4, 1), "   ".join(header), fill=_TEXT, font=font)

    y0, y1 = view.height_px - strip + 3, view.height_px - 3
    x = 4
    entries: list[tuple[str, str, tuple[int, int, int]]] = [("fill", "ego", (60, 200, 90))]
    if expert is not None:
        entries.append(("outline", "expert", (255, 70, 70)))
    entries += [("fill", kind, AGENT_COLOURS[kind]) for kind in AGENT_TYPES if kind in set(kinds)]
    for style, label, colour in entries:
        if style == "fill":
            draw.rectangle((x, y0, x + 10, y1), fill=colour)
        else:
            draw.rectangle((x, y0, x + 10, y1), outline=colour, width=2)
        x += 13
        draw.text((x, view.height_px - strip + 1), label, fill=_TEXT, font=font)
        x += int(draw.textlength(label, font=font)) + 8

    metres = scale_bar_metres(camera.pixels_per_metre, 0.2 * view.width_px)
    bar_px = round(metres * camera.pixels_per_metre)
    label = f"{metres:g} m"
    right = view.width_px - 6 - int(draw.textlength(label, font=font)) - 4
    if right - bar_px > x:  # the legend comes first on narrow frames
        y = view.height_px - strip // 2
        draw.line((right - bar_px, y, right, y), fill=_TEXT, width=2)
        for tick in (right - bar_px, right):
            draw.line((tick, y - 3, tick, y + 3), fill=_TEXT, width=1)
        draw.text((right + 4, view.height_px - strip + 1), label, fill=_TEXT, font=font)
    return np.asarray(canvas, np.uint8).copy()
