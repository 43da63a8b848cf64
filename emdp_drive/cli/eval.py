"""The ``emdp-drive eval`` and ``emdp-drive fidelity`` subcommands and the evaluation report.

``emdp-drive eval --policy model.zip|expert|constant-velocity|random --suite scenarios.toml
--report out/`` runs :func:`emdp_drive.evaluation.runner.evaluate` and writes into ``out/``:

- ``report.html`` and ``report.md``: provenance (package version, git commit, policy file and
  its SHA-256, suite, date), a table of every scenario with units on every column and each
  value's threshold, linked to a section per scenario with its checks, plot and clip;
- ``report.json``: the same numbers (:meth:`Report.to_dict`) and the provenance;
- ``junit.xml``: one JUnit test case per scenario (a failed threshold is a ``<failure>``), so
  a CI system lists the scenarios as tests (``--junit PATH`` writes a copy elsewhere);
- ``plots/<scenario>.png``: the path with the other road users (to scale, or stretched across
  when long and straight), and distance, lateral offset, gap and time-to-collision over time
  with their threshold lines;
- ``clips/<scenario>.gif`` for the failing scenarios: 800 x 400 px top-down frames
  (:mod:`emdp_drive.render`).

The exit status is 1 when a threshold fails (0 when all pass, 2 on bad input, 3 on an internal
error, never 1 for a crash), so it can gate CI.

``--simulator sumo`` runs the same suite in live SUMO instead of the eMDP
(:func:`emdp_drive.evaluation.live_sumo.evaluate_live`: the other vehicles react to the ego); the report
is the same, a scenario whose SUMO run failed fails with its message. ``--simulator reactive``
runs it in the eMDP with reactive replay (:class:`emdp_drive.envs.reactive.ReactiveReplay`'s
defaults: replayed followers brake for an ego that cuts in, then rejoin their log).

``emdp-drive fidelity log.npz`` prints the kernel-vs-log one-step divergence ``K_bar`` and the
Lemma 5.2 value-error bound.

The main CLI wires these in as :data:`EVAL` and :data:`FIDELITY` (:class:`~emdp_drive.cli._command.
Command`); :func:`add_eval_parser` and :func:`add_fidelity_parser` plug them into another
command line. Each sets ``func`` (and ``handler``) on its namespace to a function
``Namespace -> int`` exit code. :func:`main` is a stand-alone entry point with just these two
commands.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import html
import io
import json
import os
import subprocess
import sys
import time
import traceback
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_write_bytes
from .._progress import progress_iter
from ..egos import EGO_SELECTORS
from ..errors import ConfigError, EmdpError
from ..evaluation.metrics import Check
from ..evaluation.policies import REFERENCE_POLICIES
from ..evaluation.report import Report, ScenarioResult
from ..evaluation.runner import evaluate, suite_path
from ._command import Command

__all__ = [
    "EVAL",
    "FIDELITY",
    "add_eval_parser",
    "add_fidelity_parser",
    "collect_provenance",
    "junit_xml",
    "main",
    "run_eval",
    "run_fidelity",
    "write_report",
]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3

SB3_ALGORITHMS = ("ppo", "a2c", "sac", "td3", "dqn")

UNITS: dict[str, str] = {
    "ade": "m",
    "fde": "m",
    "max_lateral_deviation": "m",
    "collided": "yes/no",
    "collision_time": "s",
    "min_ttc": "s",
    "min_gap": "m",
    "progress": "ratio",
    "max_off_road": "m",
    "max_lon_accel": "m/s²",
    "min_lon_accel": "m/s²",
    "max_abs_lat_accel": "m/s²",
    "max_abs_lon_jerk": "m/s³",
    "max_abs_yaw_rate": "rad/s",
    "max_abs_yaw_accel": "rad/s²",
    "comfortable": "yes/no",
    "duration": "s",
}
"""The unit of every :class:`~emdp_drive.evaluation.metrics.Metrics` summary in reports (``ratio``: of the
expert's; ``yes/no``: a flag)."""

# table columns: (metric, header, format); metrics with a threshold in any scenario join them
_COLUMNS = (
    ("ade", "ADE", "{:.2f}"),
    ("fde", "FDE", "{:.2f}"),
    ("max_lateral_deviation", "max lat. dev.", "{:.2f}"),
    ("collided", "collision", "flag"),
    ("min_ttc", "min TTC", "{:.2f}"),
    ("min_gap", "min gap", "{:.2f}"),
    ("progress", "progress", "{:.2f}"),
    ("max_off_road", "off-road", "{:.2f}"),
    ("max_abs_lat_accel", "max |lat. acc.|", "{:.2f}"),
    ("max_abs_lon_jerk", "max |jerk|", "{:.1f}"),
)
_EXTRA_HEADERS = {
    "max_lon_accel": "max lon. acc.",
    "min_lon_accel": "min lon. acc.",
    "max_abs_yaw_rate": "max |yaw rate|",
    "max_abs_yaw_accel": "max |yaw acc.|",
    "collision_time": "collision time",
    "comfortable": "comfortable",
    "duration": "duration",
}


def _md_cell(text: str) -> str:
    """``text`` as one markdown table cell: a raw ``|`` would split it in two (GFM)."""
    return text.replace("|", "\\|")


def _columns(report: Report) -> list[tuple[str, str, str]]:
    """The table's columns: the default ones, then every other metric some scenario checks;
    each header carries its unit."""
    chosen = list(_COLUMNS)
    shown = {metric for metric, _, _ in chosen}
    for r in report.results:
        for c in r.checks:
            if c.metric not in shown:
                shown.add(c.metric)
                chosen.append((c.metric, _EXTRA_HEADERS.get(c.metric, c.metric), "{:.2f}"))
    return [(m, f"{header} [{UNITS.get(m, '-')}]", fmt) for m, header, fmt in chosen]


# --------------------------------------------------------------------------------------------
# Atomic writes
# --------------------------------------------------------------------------------------------


def _atomic_write(path: Path, data: bytes) -> Path:
    """Write ``data`` atomically (:func:`emdp_drive._atomic.atomic_write_bytes`)."""
    return atomic_write_bytes(path, data)


# --------------------------------------------------------------------------------------------
# Checks as text
# --------------------------------------------------------------------------------------------


def _value_text(metric: str, value: float, fmt: str = "{:.3g}") -> str:
    if UNITS.get(metric) == "yes/no" or fmt == "flag":
        return "yes" if value else "no"
    return fmt.format(value) if np.isfinite(value) else "∞"


def _limit_text(check: Check, fmt: str = "{:.3g}") -> str:
    """``≤ 1.0`` / ``≥ 0.5`` / ``no`` (allow_collision): what the value must be."""
    if check.name == "allow_collision":
        return "must be no"
    bound = "≥" if check.name.startswith("min_") else "≤"  # Thresholds: min_* lower, max_* upper
    return f"{bound} {_value_text(check.metric, check.limit, fmt)}"


def _check_text(check: Check) -> str:
    """``min_ttc: 0.31 s (limit ≥ 0.5 s) FAILED``."""
    unit = UNITS.get(check.metric, "")
    suffix = "" if unit in ("", "yes/no", "ratio") else f" {unit}"
    value = _value_text(check.metric, check.value, "{:.4g}") + suffix
    limit = _limit_text(check, "{:.4g}") + ("" if check.name == "allow_collision" else suffix)
    return f"{check.name}: {value} (limit {limit}) {'ok' if check.passed else 'FAILED'}"


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------

_TYPE_COLOURS = {
    "vehicle": "tab:blue",
    "pedestrian": "tab:orange",
    "cyclist": "tab:purple",
    "other": "tab:gray",
}


def _box_corners(x: Any, y: Any, heading: Any, length: Any, width: Any) -> np.ndarray:
    """``[K, 4, 2]`` corners of oriented boxes (each argument ``[K]``)."""
    x, y, heading, length, width = (
        np.atleast_1d(np.asarray(v, np.float64)) for v in (x, y, heading, length, width)
    )
    c, s = np.cos(heading), np.sin(heading)
    along = np.array([0.5, 0.5, -0.5, -0.5])[None, :] * length[:, None]
    across = np.array([0.5, -0.5, -0.5, 0.5])[None, :] * width[:, None]
    return np.stack(
        [
            x[:, None] + along * c[:, None] - across * s[:, None],
            y[:, None] + along * s[:, None] + across * c[:, None],
        ],
        axis=-1,
    )


def _snapshot_step(result: ScenarioResult, series: Mapping[str, np.ndarray]) -> tuple[int, str]:
    """The step the path plot draws every road user at, and why: the collision, else the
    closest approach, else the last step."""
    rollout = result.rollout
    assert rollout is not None
    valid = rollout.valid[0]
    last = int(np.flatnonzero(valid)[-1])
    if np.isfinite(result.metrics["collision_time"]):
        step = min(last, round(result.metrics["collision_time"] / rollout.dt))
        return step, "collision"
    gap = np.where(valid & np.isfinite(series["gap"]), series["gap"], np.inf)
    if np.isfinite(gap).any():
        return int(np.argmin(gap)), "closest approach"
    return last, "last step"


_NICE_STRETCH = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)


def _path_frame(
    points: np.ndarray, start: np.ndarray, heading: float, panel_in: tuple[float, float]
) -> tuple[float, np.ndarray, float]:
    """How the path panel draws the scene: (rotation [rad], origin [m], stretch across).

    The world x-y to scale when, at equal aspect, the ego's and the logged expert's points
    (``points`` [K, 2], 8 m margins) cover at least a third of the panel (``panel_in``: width,
    height [in]). Otherwise (a long straight path is a thin strip at equal aspect) the points
    are turned so ``heading`` [rad] (the expert's typical heading) runs left to right, with
    ``start`` at the origin, and the across axis is drawn ``stretch`` times the along one (a
    round number that fills about 60 % of the panel).
    """
    width_in, height_in = panel_in
    low, high = points.min(axis=0) - 8.0, points.max(axis=0) + 8.0
    extent = high - low
    scale = min(width_in / extent[0], height_in / extent[1])
    if extent[0] * scale / width_in * extent[1] * scale / height_in >= 1 / 3:
        return 0.0, np.zeros(2), 1.0
    turned = _turn(points, heading, start)
    extent = turned.max(axis=0) - turned.min(axis=0) + 16.0
    wanted = 0.6 * height_in * extent[0] / (width_in * extent[1])
    stretch = min(_NICE_STRETCH, key=lambda k: abs(np.log(k) - np.log(max(wanted, 1.0))))
    return float(heading), np.asarray(start, np.float64), float(stretch)


def _typical_heading(heading: np.ndarray) -> float:
    """The median [rad] of headings about their circular mean: the road's direction for an
    expert that keeps its lane most of the time (lane changes do not tilt it)."""
    mean = float(np.arctan2(np.sin(heading).mean(), np.cos(heading).mean()))
    return mean + float(np.median((heading - mean + np.pi) % (2 * np.pi) - np.pi))


def _turn(xy: np.ndarray, angle: float, origin: np.ndarray) -> np.ndarray:
    """World points ``[..., 2]`` [m] in the frame at ``origin`` whose +x points along
    ``angle`` [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    d = np.asarray(xy, np.float64) - origin
    return np.stack([d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c], axis=-1)


def _plot_figure(result: ScenarioResult) -> Any:
    """The scenario's figure (a matplotlib ``Figure``, no pyplot state): the path with the road
    and the other road users on top (to scale, or along its main direction with the across
    axis stretched when it is long and straight: :func:`_path_frame`), and four metric panels
    below with their threshold lines (red when broken) and labelled extremes. Every time is
    since the scenario's start; the title gives the start in the log's clock."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    rollout = result.rollout
    assert rollout is not None
    valid = rollout.valid[0]
    scenario_steps = rollout.expert_valid[0]
    time = np.arange(rollout.num_steps) * rollout.dt  # since the scenario's start [s]
    ego, expert = rollout.ego[0], rollout.expert[0]
    series = _series(result)
    snap, why = _snapshot_step(result, series)
    checks = {c.metric: c for c in result.checks}

    figure = Figure(figsize=(10, 5.8), dpi=90)
    grid = figure.add_gridspec(2, 4, height_ratios=[1.0, 1.0])
    path_ax = figure.add_subplot(grid[0, :])
    panels = [figure.add_subplot(grid[1, k]) for k in range(4)]

    # -- the path ----------------------------------------------------------------------------
    points = np.concatenate([ego[valid, :2], expert[scenario_steps, :2]])
    expert_first = int(np.flatnonzero(scenario_steps)[0])
    expert_last = int(np.flatnonzero(scenario_steps)[-1])
    box = path_ax.get_position()
    panel_in = (box.width * figure.get_figwidth(), box.height * figure.get_figheight())
    angle, origin, stretch = _path_frame(
        points, expert[expert_first, :2], _typical_heading(expert[scenario_steps, 2]), panel_in
    )
    to_scale = angle == 0.0 and stretch == 1.0 and not origin.any()

    def turn(xy: np.ndarray) -> np.ndarray:
        return _turn(xy, angle, origin)

    if result.road is not None:
        start, end, half = result.road.segments()
        if start.shape[0]:
            centre = (start + end) / 2
            direction = end - start
            length = np.hypot(direction[:, 0], direction[:, 1])
            heading = np.arctan2(direction[:, 1], direction[:, 0])
            lanes = _box_corners(centre[:, 0], centre[:, 1], heading, length, 2 * half)
            path_ax.add_collection(
                PolyCollection(
                    list(turn(lanes)), facecolor="0.88", edgecolor="0.7", lw=0.5, zorder=0
                ),
                autolim=False,
            )
    others = {k: np.asarray(v[0]) for k, v in rollout.others.items()}  # [T, N]
    kinds = np.full(others["x"].shape[1], "vehicle", dtype=object)
    if result.agent_type is not None:
        kinds[: len(result.agent_type)] = result.agent_type
    tracks, track_colours = [], []
    for n in range(others["x"].shape[1]):  # road users of one plot, outside any simulation
        present = others["valid"][:, n] & scenario_steps
        if present.any():
            xy = np.stack([others["x"][present, n], others["y"][present, n]], -1)
            tracks.append(turn(xy))
            track_colours.append(_TYPE_COLOURS[str(kinds[n])])
    if tracks:
        path_ax.add_collection(
            LineCollection(tracks, colors=track_colours, lw=0.8, alpha=0.45), autolim=False
        )
    now = others["valid"][snap]
    if now.any():
        boxes = _box_corners(
            *(others[k][snap, now] for k in ("x", "y", "heading", "length", "width"))
        )
        colours = [_TYPE_COLOURS[str(k)] for k in kinds[now]]
        path_ax.add_collection(
            PolyCollection(list(turn(boxes)), facecolor=colours, edgecolor="k", lw=0.4, zorder=3),
            autolim=False,
        )
    expert_path = turn(expert[scenario_steps, :2])
    ego_path = turn(ego[valid, :2])
    path_ax.plot(expert_path[:, 0], expert_path[:, 1], "--", color="tab:red", lw=1.2, zorder=4)
    path_ax.plot(ego_path[:, 0], ego_path[:, 1], color="tab:green", lw=1.6, zorder=5)
    size = (float(rollout.ego_length[0]), float(rollout.ego_width[0]))
    path_ax.add_collection(
        PolyCollection(
            list(turn(_box_corners(expert[snap, 0], expert[snap, 1], expert[snap, 2], *size))),
            facecolor="none",
            edgecolor="tab:red",
            lw=1.2,
            zorder=6,
        )
    )
    path_ax.add_collection(
        PolyCollection(
            list(turn(_box_corners(ego[snap, 0], ego[snap, 1], ego[snap, 2], *size))),
            facecolor="tab:green",
            edgecolor="k",
            lw=0.5,
            zorder=6,
        )
    )
    last = int(np.flatnonzero(valid)[-1])
    marks = [(ego[0, :2], "o", "start", "tab:green")]
    if not (why == "collision" and snap == last):  # else the collision mark says it
        marks.append((ego[last, :2], "s", f"ego end (t = {time[last]:.1f} s)", "tab:green"))
    marks.append((expert[expert_last, :2], "D", "logged expert end", "tab:red"))
    if why == "collision":
        marks.append((ego[snap, :2], "X", f"collision (t = {time[snap]:.1f} s)", "k"))
    elif why == "closest approach":
        gap_text = f"min gap {series['gap'][snap]:.1f} m (t = {time[snap]:.1f} s)"
        marks.append((ego[snap, :2], "v", gap_text, "tab:blue"))
    shown = turn(points)
    low, high = shown.min(axis=0) - 8.0, shown.max(axis=0) + 8.0
    path_labels: list[Any] = []  # placed once the figure is laid out: _separate_labels
    for point, marker, label, colour in marks:
        point = turn(point)
        path_ax.plot(*point, marker=marker, color=colour, ms=6, mec="k", mew=0.5, zorder=7)
        right = point[0] > low[0] + 0.7 * (high[0] - low[0])  # label inwards, not off the axes
        annotation = path_ax.annotate(
            label,
            (float(point[0]), float(point[1])),
            xytext=(-6 if right else 6, _LABEL_RISES[0]),
            textcoords="offset points",
            ha="right" if right else "left",
            fontsize=7,
            zorder=8,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
        )
        path_labels.append(annotation)
    # the limits follow the ego and the expert only (the road and traffic may reach far); the
    # aspect is fixed (1, or the stretch), so a panel too wide for the data widens its limits
    path_ax.update_datalim([low, high])
    path_ax.autoscale_view()
    path_ax.set_aspect(stretch, adjustable="datalim")
    path_ax.tick_params(labelsize=7)
    if to_scale:
        path_ax.set_xlabel("x [m]", fontsize=8)
        path_ax.set_ylabel("y [m]", fontsize=8)
        frame_text = "path to scale"
    else:
        path_ax.set_xlabel("along the path's main direction [m]", fontsize=8)
        across = "across [m]" + ("" if stretch == 1.0 else f" (×{stretch:g})")
        path_ax.set_ylabel(across, fontsize=8)
        frame_text = (
            "path along its main direction"
            if stretch == 1.0
            else f"path, across drawn ×{stretch:g} (not to scale)"
        )
    path_ax.set_title(f"{frame_text}; road users at t = {time[snap]:.1f} s ({why})", fontsize=9)
    handles: list[Any] = [
        Line2D([], [], color="tab:green", lw=1.6, label="ego (simulated)"),
        Line2D([], [], color="tab:red", ls="--", lw=1.2, label="logged expert"),
    ]
    present = [k for k in _TYPE_COLOURS if k in set(kinds[others["valid"].any(axis=0)])]
    handles += [Patch(facecolor=_TYPE_COLOURS[k], edgecolor="k", lw=0.4, label=k) for k in present]
    path_ax.legend(
        handles=handles, loc="upper left", fontsize=7, ncol=len(handles), framealpha=0.85
    )
    # -- the metrics over time, with their thresholds -------------------------------------
    specs = [
        (
            "displacement",
            "distance to logged expert [m]",
            (("ade", "ADE limit"), ("fde", "FDE limit")),
            "end",
        ),
        ("lateral", "lateral offset [m]", (("max_lateral_deviation", "limit"),), "absmax"),
        ("gap", "gap to nearest road user [m]", (("min_gap", "limit"),), "min"),
        ("ttc", "time to collision [s]", (("min_ttc", "limit"),), "min"),
    ]
    horizon = max(float(time[last]), rollout.dt)  # [s] since the start
    for ax, (key, title, limits, extreme) in zip(panels, specs, strict=True):
        values = np.where(valid & np.isfinite(series[key]), series[key], np.nan)
        ax.plot(time, values, color="0.2", lw=1.2)
        for metric, label in limits:
            check = checks.get(metric)
            if check is None:
                continue
            colour = "tab:orange" if check.passed else "tab:red"
            text = f"{label} {_limit_text(check, '{:.3g}')}"
            ax.axhline(check.limit, color=colour, ls="--", lw=1, label=text)
            if key == "lateral":
                ax.axhline(-check.limit, color=colour, ls="--", lw=1)
        finite = np.isfinite(values)
        if finite.any():
            index = {
                "end": int(np.flatnonzero(finite)[-1]),
                "absmax": int(np.nanargmax(np.abs(values))),
                "min": int(np.nanargmin(values)),
            }[extreme]
            name = {"end": "final", "absmax": "max |·|", "min": "min"}[extreme]
            value = abs(values[index]) if extreme == "absmax" else values[index]
            ax.plot(time[index], values[index], "o", color="k", ms=4)
            # label inwards: left of a late point, below a point in the upper half (after the
            # threshold lines and a margin have set the limits), else above it
            ax.margins(y=0.15)
            ax.autoscale_view()
            low, high = ax.get_ylim()
            if high - low < _MIN_PANEL_SPAN:  # numerical noise (1e-9 m) is not a curve
                middle = 0.5 * (low + high)
                low, high = middle - _MIN_PANEL_SPAN / 2, middle + _MIN_PANEL_SPAN / 2
                ax.set_ylim(low, high)
            late = time[index] > 0.6 * time[valid].max()
            below = values[index] > 0.5 * (low + high)
            ax.annotate(
                f"{name} {value:.2f}",
                (time[index], values[index]),
                xytext=(-6 if late else 4, -4 if below else 4),
                textcoords="offset points",
                ha="right" if late else "left",
                va="top" if below else "bottom",
                fontsize=7,
            )
        else:
            ax.text(
                0.5,
                0.75,
                "none within the horizon" if key == "ttc" else "no road users",
                transform=ax.transAxes,
                ha="center",
                fontsize=7,
                color="0.4",
            )
        if why == "collision":
            ax.axvline(time[snap], color="k", lw=1, ls=":", label="collision")
        ax.set_xlim(-0.03 * horizon, 1.03 * horizon)  # one clock for every panel
        ax.ticklabel_format(axis="y", style="plain", useOffset=False)  # no "1e-9" on the title
        ax.set_title(title, fontsize=8)
        ax.set_xlabel("t since start [s]", fontsize=7)
        ax.tick_params(labelsize=7)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6, loc="best")
    verdict = "PASS" if result.passed else "FAIL"
    clock = f"; t = 0 is {result.log_start:.1f} s in the log" if result.log_start else ""
    origin = f" ({result.source} log)" if result.source else ""
    figure.suptitle(
        f"{result.name}{origin}: {verdict} (ended by {result.termination}){clock}", fontsize=10
    )
    figure.tight_layout()
    _separate_labels(figure, path_ax, path_labels)
    return figure


_MIN_PANEL_SPAN = 0.1
"""The smallest y-range [m or s] of a metric panel."""

_LABEL_RISES = (8, -12, 20, -24, 32, -36, 44, -48, 56, -60)
"""Offsets [pt] above (+) or below (-) its mark that a path label tries, nearest first."""


def _separate_labels(figure: Any, ax: Any, labels: Sequence[Any]) -> None:
    """Move each label of the path panel (matplotlib annotations, in order) to the first
    offset (:data:`_LABEL_RISES`, to the right or the left of its mark) where its drawn box
    overlaps no earlier label nor the legend and stays inside the panel; a label that fits
    nowhere keeps the offset overlapping least. Measured on the rendered figure, so fonts and
    the fixed aspect are what they are."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not labels:
        return
    canvas = figure.canvas if isinstance(figure.canvas, FigureCanvasAgg) else None
    canvas = canvas or FigureCanvasAgg(figure)
    canvas.draw()
    renderer = canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    legend = ax.get_legend()
    taken = [legend.get_window_extent(renderer)] if legend is not None else []

    def overlap(a: Any, b: Any) -> float:
        width = min(a.x1, b.x1) - max(a.x0, b.x0)
        height = min(a.y1, b.y1) - max(a.y0, b.y0)
        return max(width, 0.0) * max(height, 0.0)

    def cost(box: Any) -> float:
        outside = box.width * box.height - overlap(box, frame)
        return sum(overlap(box, other) for other in taken) + outside

    for label in labels:
        first_dx = label.xyann[0]
        best: tuple[float, tuple[float, float], str] | None = None
        for rise in _LABEL_RISES:
            for dx, ha in ((first_dx, label.get_ha()), (-first_dx, _flip(label.get_ha()))):
                label.xyann = (dx, rise)
                label.set_ha(ha)
                score = cost(label.get_window_extent(renderer))
                if best is None or score < best[0]:
                    best = (score, (dx, rise), ha)
                if score == 0.0:
                    break
            if best is not None and best[0] == 0.0:
                break
        assert best is not None
        label.xyann = best[1]
        label.set_ha(best[2])
        taken.append(label.get_window_extent(renderer))


def _flip(ha: str) -> str:
    return {"left": "right", "right": "left"}.get(ha, ha)


def _plot_png(result: ScenarioResult) -> bytes:
    """:func:`_plot_figure` as PNG bytes (Agg backend)."""
    buffer = io.BytesIO()
    _plot_figure(result).savefig(buffer, format="png")
    return buffer.getvalue()


def _series(result: ScenarioResult) -> dict[str, np.ndarray]:
    from ..evaluation.metrics import compute_metrics

    assert result.rollout is not None
    metrics = compute_metrics(result.rollout, roads=[result.road])
    return {k: v[0] for k, v in metrics.series.items()}


CLIP_VIEW_PX = (800, 400)
"""(width, height) [px] of the report clips' frames."""


def _clip_title(result: ScenarioResult) -> str:
    """The scenario, its log's source and file, and its ego, for the frames' header."""
    from ..render import log_title

    return log_title(
        ego_id=result.ego_id, source=result.source, file=result.log_path, name=result.name
    )


def _clip_frames(result: ScenarioResult, max_frames: int = 80) -> tuple[list[np.ndarray], int]:
    """Top-down frames of the rollout and the stride between them [steps].

    One zoom for the whole clip (the smallest any frame wants, so the clip does not pump; the
    view's caps keep it above about 8 px/m, an 80-100 m by 36-45 m window), the camera following
    the ego from frame to frame.
    """
    from ..render import TopDownView, frame_camera, render_topdown

    rollout = result.rollout
    assert rollout is not None
    steps = np.flatnonzero(rollout.valid[0])
    stride = max(1, int(np.ceil(steps.size / max_frames)))
    width, height = CLIP_VIEW_PX
    view = TopDownView(
        width_px=width, height_px=height, min_span_m=80.0, max_length_m=100.0, margin_m=1.0
    )
    size = (float(rollout.ego_length[0]), float(rollout.ego_width[0]))
    shown = steps[::stride]
    if shown[-1] != steps[-1]:  # the last step (a collision ends there) is always shown
        shown = np.append(shown, steps[-1])
    scenes = []
    for t in shown:  # frames of one clip, outside any simulation step
        others = {k: v[0, t] for k, v in rollout.others.items()}
        scenes.append((int(t), others))

    def cameras(view: TopDownView) -> list[Any]:
        return [
            frame_camera(rollout.ego[0, t], size, others, rollout.expert[0, t], result.road, view)
            for t, others in scenes
        ]

    zoom = min(camera.pixels_per_metre for camera in cameras(view))
    view = replace(view, pixels_per_metre=zoom)
    title = _clip_title(result)
    frames = [
        render_topdown(
            rollout.ego[0, t],
            size,
            others,
            expert=rollout.expert[0, t],
            road=result.road,
            view=view,
            agent_type=result.agent_type,
            log_time=result.log_start + t * rollout.dt,
            scenario_start=result.log_start,
            title=title,
            camera=camera,
        )
        for (t, others), camera in zip(scenes, cameras(view), strict=True)
    ]
    return frames, stride


def _clip_gif(result: ScenarioResult, max_frames: int = 80) -> bytes:
    """:func:`_clip_frames` as GIF bytes (real time, looping; :func:`emdp_drive._media.gif_bytes`)."""
    from .._media import frame_ms_for, gif_bytes

    assert result.rollout is not None
    frames, stride = _clip_frames(result, max_frames)
    return gif_bytes(frames, frame_ms=frame_ms_for(result.rollout.dt, stride))


# --------------------------------------------------------------------------------------------
# Provenance
# --------------------------------------------------------------------------------------------


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _git_commit() -> str | None:
    """The commit of the checkout this package runs from (``+dirty`` with local changes), or
    None when it is not a git checkout (an installed wheel) or git is missing."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "pyproject.toml").is_file():  # a site-packages install inside another repo
        return None
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + ("+dirty" if dirty else "") if commit else None


def collect_provenance(
    report: Report,
    *,
    policy: str | os.PathLike[str] | None = None,
    suite: str | os.PathLike[str] | None = None,
    date: datetime.datetime | None = None,
) -> dict[str, str]:
    """What a report was made from, as strings (shown in the HTML and markdown, stored in
    ``report.json`` and the JUnit ``<properties>``).

    Keys: ``package`` (emdp_drive and its version), ``git_commit`` (when the package runs from
    a git checkout), ``policy`` (the name, or the file given), ``policy_sha256`` (when the
    policy is a file), ``suite`` (the name, and its file when ``suite`` names one: a path or a
    packaged suite's name), ``suite_sha256``,
    ``date`` (UTC, ISO 8601) and ``python``.
    """
    from .. import __version__

    out = {"package": f"emdp_drive {__version__}"}
    commit = _git_commit()
    if commit:
        out["git_commit"] = commit
    out["policy"] = report.policy if policy is None else str(policy)
    if policy is not None and Path(policy).is_file():
        out["policy_sha256"] = _sha256(Path(policy))
    suite_file = None if suite is None else suite_path(suite)  # a packaged name -> its file
    out["suite"] = report.suite or "(ad hoc)"
    if suite_file is not None and suite_file.is_file():
        out["suite"] += f" ({suite_file})"
        out["suite_sha256"] = _sha256(suite_file)
    moment = date or datetime.datetime.now(datetime.UTC)
    out["date"] = moment.astimezone(datetime.UTC).isoformat(timespec="seconds")
    out["python"] = sys.version.split()[0]
    return out


# --------------------------------------------------------------------------------------------
# Report documents
# --------------------------------------------------------------------------------------------


def _cell(result: ScenarioResult, metric: str, fmt: str) -> tuple[str, str, bool | None]:
    """(value, limit, passed) of one table cell; limit "" and passed None when unchecked."""
    value = _value_text(metric, result.metrics[metric], "{:.2f}" if fmt == "flag" else fmt)
    check = next((c for c in result.checks if c.metric == metric), None)
    if check is None:
        return value, "", None
    return value, _limit_text(check, fmt if fmt != "flag" else "{:.2f}"), check.passed


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def _anchor(name: str) -> str:
    """The HTML id of a scenario's section (also written into the markdown as ``<a id>``)."""
    return f"scenario-{_slug(name)}"


def _markdown(
    report: Report, assets: dict[str, dict[str, str]], provenance: Mapping[str, str]
) -> str:
    columns = _columns(report)
    lines = [
        f"# Scenario regression report: {report.policy}",
        "",
        f"Suite: {report.suite or '(ad hoc)'} — **{'PASS' if report.passed else 'FAIL'}** "
        f"({len(report.results) - len(report.failed)}/{len(report.results)} scenarios passed)",
        "",
        *(f"- {key}: `{value}`" for key, value in provenance.items()),
        "",
        "| scenario | result | ended by | " + " | ".join(_md_cell(h) for _, h, _ in columns) + " |",
        "|---|---|---|" + "---|" * len(columns),
    ]
    for r in report.results:
        cells = []
        for metric, _, fmt in columns:
            value, limit, passed = _cell(r, metric, fmt)
            text = value if not limit else f"{value} ({limit})"
            cells.append(_md_cell(text + (" ✗" if passed is False else "")))
        name = f"[{_md_cell(r.name)}](#{_anchor(r.name)})"
        lines.append(
            f"| {name} | {'PASS' if r.passed else '**FAIL**'} | {r.termination} | {' | '.join(cells)} |"
        )
    lines += ["", "(limit) is the scenario's threshold; ✗ marks a broken one.", ""]
    for r in report.results:
        lines += [f'<a id="{_anchor(r.name)}"></a>', "", f"## {r.name}", ""]
        lines.append(f"ego `{r.ego_id}`, {r.steps} steps, ended by: {r.termination}")
        lines.append("")
        lines += [f"- `{_check_text(c)}`" for c in r.checks]
        for key, label in (("plot", "plot"), ("clip", "clip")):
            if key in assets.get(r.name, {}):
                lines += ["", f"![{r.name} {label}]({assets[r.name][key]})"]
        lines.append("")
    return "\n".join(lines)


_CSS = (
    "body{font-family:system-ui,sans-serif;margin:2em;color:#222}"
    "table{border-collapse:collapse;font-size:14px}"
    "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right;vertical-align:top}"
    "th{background:#f3f3f3}td.name,th.name{text-align:left}"
    "tr.fail td.verdict{background:#fbd5d5;font-weight:bold}tr.pass td.verdict{background:#d9f2d9}"
    "td.broken{color:#b00;font-weight:bold;background:#fdecec}"
    ".limit{display:block;color:#777;font-size:11px;font-weight:normal}"
    "dl.provenance{display:grid;grid-template-columns:max-content auto;gap:2px 12px;font-size:13px}"
    "dl.provenance dt{color:#666}dl.provenance dd{margin:0;font-family:monospace}"
    "section{border-top:1px solid #ddd;margin-top:1.5em}img{display:block;margin:8px 0;max-width:100%}"
    "li.failed{color:#b00}"
)


def _html(report: Report, assets: dict[str, dict[str, str]], provenance: Mapping[str, str]) -> str:
    esc = html.escape
    columns = _columns(report)
    head = "".join(f"<th>{esc(h)}</th>" for _, h, _ in columns)
    rows = []
    for r in report.results:
        status = "PASS" if r.passed else "FAIL"
        cells = []
        for metric, _, fmt in columns:
            value, limit, passed = _cell(r, metric, fmt)
            klass = ' class="broken"' if passed is False else ""
            extra = f'<span class="limit">{esc(limit)}</span>' if limit else ""
            cells.append(f"<td{klass}>{esc(value)}{extra}</td>")
        rows.append(
            f'<tr class="{status.lower()}"><td class="name"><a href="#{_anchor(r.name)}">'
            f'{esc(r.name)}</a></td><td class="verdict">{status}</td>'
            f"<td>{esc(r.termination)}</td>{''.join(cells)}</tr>"
        )
    sections = []
    for r in report.results:
        checks = "".join(
            f'<li class="{"ok" if c.passed else "failed"}">{esc(_check_text(c))}</li>'
            for c in r.checks
        )
        images = "".join(
            f'<img src="{esc(path)}" alt="{esc(r.name)} {key}">'
            for key, path in assets.get(r.name, {}).items()
        )
        sections.append(
            f'<section id="{_anchor(r.name)}"><h2>{esc(r.name)}: '
            f"{'PASS' if r.passed else 'FAIL'}</h2><p>ego <code>{esc(r.ego_id)}</code>, "
            f'{r.steps} steps, ended by: {esc(r.termination)} · <a href="#summary">back to the '
            f"table</a></p><ul>{checks}</ul>{images}</section>"
        )
    facts = "".join(f"<dt>{esc(k)}</dt><dd>{esc(v)}</dd>" for k, v in provenance.items())
    verdict = "PASS" if report.passed else "FAIL"
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>emdp-drive eval: {esc(report.policy)}</title><style>{_CSS}</style></head><body>"
        f"<h1>Scenario regression report: {esc(report.policy)}</h1>"
        f"<p>Suite: {esc(report.suite or '(ad hoc)')} — <b>{verdict}</b> "
        f"({len(report.results) - len(report.failed)}/{len(report.results)} passed)</p>"
        f'<dl class="provenance">{facts}</dl>'
        f'<table id="summary"><caption>Each cell: the value, below it the scenario\'s threshold '
        "(red: broken); ∞ = never / nothing within the horizon</caption>"
        f'<tr><th class="name">scenario</th><th>result</th><th>ended by</th>{head}</tr>'
        f"{''.join(rows)}</table>"
        f"{''.join(sections)}</body></html>"
    )


def junit_xml(report: Report, provenance: Mapping[str, str] | None = None) -> str:
    """The report as JUnit XML: one ``<testsuite>`` (the suite), one ``<testcase>`` per
    scenario (classname ``emdp_drive.<suite>``), a ``<failure type="threshold">`` listing the
    broken checks, every check and metric in ``<system-out>``, the provenance as
    ``<properties>``. No ``time`` attributes: scenarios run batched, not one by one."""
    provenance = provenance or {}
    suite_name = report.suite or "emdp_drive"
    root = ET.Element(
        "testsuites",
        name=f"emdp-drive eval {report.policy}",
        tests=str(len(report.results)),
        failures=str(len(report.failed)),
        errors="0",
    )
    attributes = {
        "name": suite_name,
        "tests": str(len(report.results)),
        "failures": str(len(report.failed)),
        "errors": "0",
        "skipped": "0",
    }
    if "date" in provenance:
        attributes["timestamp"] = provenance["date"]
    suite = ET.SubElement(root, "testsuite", attributes)
    properties = ET.SubElement(suite, "properties")
    for key, value in provenance.items():
        ET.SubElement(properties, "property", name=key, value=value)
    for r in report.results:
        case = ET.SubElement(
            suite, "testcase", classname=f"emdp_drive.{_slug(suite_name)}", name=r.name
        )
        if r.failures:
            message = "; ".join(_check_text(c) for c in r.failures)
            failure = ET.SubElement(case, "failure", type="threshold", message=message)
            failure.text = f"{message}\nended by: {r.termination} after {r.steps} steps"
        out = [f"ego {r.ego_id}, {r.steps} steps, ended by: {r.termination}"]
        out += [_check_text(c) for c in r.checks]
        out += [
            f"{name} = {_value_text(name, value, '{:.6g}')} [{UNITS.get(name, '-')}]"
            for name, value in r.metrics.items()
        ]
        ET.SubElement(case, "system-out").text = "\n".join(out)
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


REPORT_WORKERS = 4
"""The most processes :func:`write_report` draws figures with by default."""

_DRAWN: Report | None = None
"""The report the forked drawing processes read (set in the parent just before they fork)."""


def _draw(job: tuple[str, int]) -> bytes:
    """One figure of :data:`_DRAWN`: ``("plot" | "clip", result index)`` -> PNG / GIF bytes."""
    kind, index = job
    assert _DRAWN is not None
    result = _DRAWN.results[index]
    return _plot_png(result) if kind == "plot" else _clip_gif(result)


def _draw_all(report: Report, jobs: list[tuple[str, int]], workers: int | None) -> Iterator[bytes]:
    """The bytes of every job, in order, as each is drawn: in this process, or spread over
    forked processes (POSIX; they inherit the report, so nothing is pickled but the figures'
    bytes)."""
    global _DRAWN
    import multiprocessing

    count = min(os.cpu_count() or 1, REPORT_WORKERS) if workers is None else int(workers)
    count = min(count, len(jobs))
    _DRAWN = report
    try:
        if count <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            for job in jobs:
                yield _draw(job)
            return
        from concurrent.futures import ProcessPoolExecutor

        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(count, mp_context=context) as pool:
            yield from pool.map(_draw, jobs)
    finally:
        _DRAWN = None


def write_report(
    report: Report,
    folder: str | os.PathLike[str],
    *,
    plots: bool = True,
    clips: bool = True,
    provenance: Mapping[str, str] | None = None,
    junit: str | os.PathLike[str] | None = None,
    max_plots: int | None = None,
    max_clips: int | None = None,
    workers: int | None = None,
    progress: bool = False,
) -> dict[str, Path]:
    """Write ``report.md``, ``report.html``, ``report.json``, ``junit.xml``, ``plots/*.png``
    (every scenario) and ``clips/*.gif`` (failing scenarios) into ``folder``; every file is
    written atomically.

    Args:
        report: what :func:`~emdp_drive.evaluation.runner.evaluate` returned.
        folder: the output folder (made when missing).
        plots, clips: write the per-scenario figures / GIFs.
        provenance: facts shown with the report; default :func:`collect_provenance` of the
            report alone (no policy file, no suite file).
        junit: also write the JUnit XML here (e.g. where a CI system collects test results).
        max_plots: at most this many plots (about a second each), the failing scenarios' first,
            then the others in order; None: every scenario.
        max_clips: at most this many clips of failing scenarios (several seconds each on a
            busy map); None: every failing one.
        workers: processes drawing the plots and clips (forked from this one; each figure is
            drawn whole by one of them, so the files are the same whatever the count); None:
            one per core, at most :data:`REPORT_WORKERS`; 1: this process.
        progress: a progress bar over the figures (about a second each).

    Returns the written documents by kind (``markdown``, ``html``, ``json``, ``junit``, and
    ``junit_copy`` when ``junit`` is given).
    """
    folder = Path(folder)
    facts = dict(collect_provenance(report) if provenance is None else provenance)
    assets: dict[str, dict[str, str]] = {}
    failing = [r for r in report.results if not r.passed]
    plotted = failing + [r for r in report.results if r.passed]
    plotted = plotted if max_plots is None else plotted[: max(int(max_plots), 0)]
    clipped = failing if max_clips is None else failing[: max(int(max_clips), 0)]
    plot_ids, clip_ids = {id(r) for r in plotted}, {id(r) for r in clipped}
    jobs: list[tuple[str, int]] = []  # (kind, index into report.results), in report order
    for index, r in enumerate(report.results):  # per scenario, outside any simulation step
        if r.rollout is None:
            continue
        if plots and id(r) in plot_ids:
            jobs.append(("plot", index))
        if clips and id(r) in clip_ids:
            jobs.append(("clip", index))
    drawn = progress_iter(
        _draw_all(report, jobs, workers), progress and bool(jobs), total=len(jobs),
        desc="report figures", unit="figure", leave=False,
    )  # fmt: skip
    for (kind, index), data in zip(jobs, drawn, strict=True):
        r = report.results[index]
        name = f"{kind}s/{_slug(r.name)}.{'png' if kind == 'plot' else 'gif'}"
        _atomic_write(folder / name, data)
        assets.setdefault(r.name, {})[kind] = name
    summary = {**report.to_dict(), "provenance": facts}
    junit_text = junit_xml(report, facts).encode()
    out = {
        "markdown": _atomic_write(folder / "report.md", _markdown(report, assets, facts).encode()),
        "html": _atomic_write(folder / "report.html", _html(report, assets, facts).encode()),
        "json": _atomic_write(
            folder / "report.json", json.dumps(summary, indent=2, allow_nan=False).encode()
        ),
        "junit": _atomic_write(folder / "junit.xml", junit_text),
    }
    if junit is not None:
        out["junit_copy"] = _atomic_write(Path(junit), junit_text)
    return out


# --------------------------------------------------------------------------------------------
# Commands
# --------------------------------------------------------------------------------------------


def _load_policy(spec: str, algo: str | None) -> Any:
    """A reference policy name, or a saved model with its task layout
    (:func:`emdp_drive.layout.load_policy`); its warnings (no layout saved, ``--algo`` given
    for a BC ``.pt``) are printed once each, one line, on stderr. ``algo`` None: not given."""
    import warnings

    from ..layout import load_policy
    from ..registry import MODELS

    if spec in REFERENCE_POLICIES:
        return spec
    if Path(spec).suffix not in (".zip", *MODELS.names()):  # .pt and installed model formats
        kinds = ", ".join(f"a {MODELS.get(s).description} ({s})" for s in MODELS.names())
        raise EmdpError(
            f"--policy {spec!r}: expected {', '.join(REFERENCE_POLICIES)}, a saved SB3 model "
            f"(.zip) or {kinds}"
        )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        policy = load_policy(spec, algo)
    for message in dict.fromkeys(str(w.message) for w in caught):
        print(f"emdp-drive eval: warning: {' '.join(message.split())}", file=sys.stderr)
    return policy


def _egos(args: argparse.Namespace) -> Any:
    """The ego spec of ``--ego`` / ``--egos`` (default ``"interest"``); ConfigError for both."""
    named, selector = getattr(args, "ego", None), getattr(args, "egos", None)
    if named and selector is not None:
        raise ConfigError(f"--ego {named[0]} and --egos {selector}: give one of them")
    if named:
        return named[0] if len(named) == 1 else list(named)
    return selector or "interest"


_SUMO_ONLY = ("sumo_scenario", "workers")
"""Options that only ``--simulator sumo`` reads."""
_EMDP_ONLY = ("batch_size", "executor")
"""Options that only the eMDP simulators (``emdp``, ``reactive``) read."""


def _warn_ignored(args: argparse.Namespace) -> None:
    """One line on stderr naming the options given that this run does not read."""
    live = getattr(args, "simulator", "emdp") == "sumo"
    unread = _EMDP_ONLY if live else _SUMO_ONLY
    given = [
        f"--{name.replace('_', '-')}" for name in unread if getattr(args, name, None) is not None
    ]
    if given:
        where = "the eMDP simulators (emdp, reactive)" if live else "--simulator sumo"
        print(
            f"emdp-drive eval: warning: {', '.join(given)} ignored: "
            f"{'it applies' if len(given) == 1 else 'they apply'} to {where} only",
            file=sys.stderr,
        )


def run_eval(args: argparse.Namespace) -> int:
    """Handler of ``emdp-drive eval``: evaluate, write the report, return the exit status."""
    try:
        _warn_ignored(args)
        _check_report_folder(args.report)  # before the evaluation, not after it
        if getattr(args, "simulator", "emdp") == "sumo":
            from ..evaluation.live_sumo import evaluate_live

            given = [
                f"--{name}"
                for name in ("ego", "egos", "start", "end")
                if getattr(args, name, None) is not None
            ]
            if given:
                raise ConfigError(
                    f"{', '.join(given)}: not with --simulator sumo, which reruns each log's "
                    "recorded ego over its whole presence; write a suite .toml to choose others"
                )

            policy = args.policy  # each SUMO worker loads it (a name or a model file)
            report = evaluate_live(
                policy,
                args.suite,
                sumo_scenario=args.sumo_scenario,
                workers=2 if args.workers is None else args.workers,
                terminate_on_collision=args.on_collision == "end",
                action=args.action,
                algo=args.algo,
                progress=not args.no_progress,
            )
            for r in report.results:
                if r.termination.startswith("error"):
                    print(f"emdp-drive eval: {r.name}: {r.termination}", file=sys.stderr)
        else:
            reactive = None
            if getattr(args, "simulator", "emdp") == "reactive":
                from ..envs.reactive import ReactiveReplay

                reactive = ReactiveReplay()
            policy = _load_policy(args.policy, args.algo)
            started = time.perf_counter()
            report = evaluate(
                policy,
                args.suite,
                batch_size=64 if args.batch_size is None else args.batch_size,
                executor=args.executor or "local",
                action=args.action,
                progress=not args.no_progress,
                reactive=reactive,
                egos=_egos(args),
                start=getattr(args, "start", None),
                end=getattr(args, "end", None),
                terminate_on_collision=args.on_collision == "end",
            )
            seconds = time.perf_counter() - started
            print(
                f"evaluated {len(report.results)} scenarios in {seconds:.1f} s "
                f"({len(report.results) / max(seconds, 1e-9):.1f} scenarios/s, logs read included)",
                file=sys.stderr,
            )
        provenance = collect_provenance(report, policy=args.policy, suite=args.suite)
        paths = write_report(
            report,
            args.report,
            clips=not args.no_clips,
            provenance=provenance,
            junit=args.junit,
            max_plots=args.max_plots,
            max_clips=args.max_clips,
            progress=not args.no_progress,
        )
    except EmdpError as exc:
        print(f"emdp-drive eval: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_USAGE
    except Exception:  # a crash must never read as "a threshold failed" (exit 1)
        traceback.print_exc()
        print(
            "emdp-drive eval: internal error (the traceback above is a bug; please report it)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL
    print(report.summary())
    print(f"report: {paths['markdown']} and {paths['html']}; JUnit XML: {paths['junit']}")
    return EXIT_OK if report.passed else EXIT_FAILED


def _check_report_folder(report: str) -> None:
    """``--report`` must name a folder or a path where one can be made: not an existing file,
    not below one."""
    path = Path(report)
    for ancestor in (path, *path.parents):
        try:
            if not ancestor.exists():
                continue
        except OSError as exc:
            raise ConfigError(f"--report {report}: unusable path ({exc.strerror or exc})") from None
        if not ancestor.is_dir():
            what = "is a file" if ancestor == path else f"is below the file {ancestor}"
            raise ConfigError(
                f"--report {report}: {what}; --report names the output folder of the report "
                "(e.g. --report out/)"
            )
        return


def run_fidelity(args: argparse.Namespace) -> int:
    """Handler of ``emdp-drive fidelity``: print K_bar and the Lemma 5.2 bound."""
    from ..evaluation.diagnostics import one_step_divergence, value_error_bound
    from ..sources.detect import load_log

    try:
        log = load_log(args.log)
        result = one_step_divergence(log, match=args.match, heading_weight=args.heading_weight)
        bound = value_error_bound(
            args.gamma, args.reward_lipschitz, result.k_bar, args.transition_lipschitz
        )
    except EmdpError as exc:
        print(f"emdp-drive fidelity: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    unreachable = int((~result.reachable).sum())
    print(f"log: {args.log} ({log.num_vehicles} vehicles, {log.num_steps} steps, dt {log.dt:g} s)")
    print(f"transitions: {result.distances.size} ({unreachable} beyond the kernel's limits)")
    print(f"one-step divergence: mean {result.mean:.6g} m, K_bar (max) {result.k_bar:.6g} m")
    print(f"pooled Wasserstein-1 (next positions): {result.pooled_w1:.6g} m")
    print(
        f"value-error bound (Lemma 5.2, gamma={args.gamma:g}, L_R={args.reward_lipschitz:g}, "
        f"L_bar={args.transition_lipschitz:g}): {bound:.6g}"
    )
    return EXIT_OK


def _add_eval_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``emdp-drive eval``."""
    parser.add_argument(
        "--policy",
        required=True,
        help=f"{' | '.join(REFERENCE_POLICIES)} | a saved SB3 model (.zip) | a BC policy (.pt); "
        "a model is evaluated in the task layout saved with it",
    )
    parser.add_argument(
        "--suite",
        required=True,
        help="what to score: a suite (.toml, or the name of a packaged suite: basic), or logs: "
        "one file of any readable format, a folder of them or a quoted glob; each log gives "
        "one scenario per ego (--egos, --ego) over the ego's longest presence (--start, --end "
        "narrow it)",
    )
    parser.add_argument(
        "--egos",
        default=None,
        choices=EGO_SELECTORS,
        help="with logs: which road users are scored in each log: interest (default: the "
        "dataset's own agents of interest, e.g. WOMD's SDC and tracks to predict, a SUMO "
        "log's ego), moving (every vehicle that gets 5 m from where it was first seen), all",
    )
    parser.add_argument(
        "--ego",
        action="append",
        default=None,
        metavar="ID",
        help="with logs: score this vehicle id (repeat for several) instead of --egos",
    )
    parser.add_argument(
        "--start",
        type=float,
        default=None,
        metavar="SECONDS",
        help="with logs: score from this time [s, the log's clock] (default: the ego's first step)",
    )
    parser.add_argument(
        "--end",
        type=float,
        default=None,
        metavar="SECONDS",
        help="with logs: score up to this time [s, the log's clock] (default: the ego's last step)",
    )
    parser.add_argument("--report", required=True, help="output folder of the report")
    parser.add_argument(
        "--algo",
        default=None,
        choices=SB3_ALGORITHMS,
        help="SB3 class of a .zip model (default ppo)",
    )
    parser.add_argument(
        "--action",
        default=None,
        choices=("continuous", "discrete"),
        help="the model's action set (default: the task layout saved with the model, else "
        "continuous; a value that contradicts the saved layout is an error)",
    )
    parser.add_argument(
        "--batch-size", type=int, default=None, help="scenarios per batched task (default 64)"
    )
    parser.add_argument(
        "--executor", default=None, choices=("local", "ray"), help="where batches run (local)"
    )
    parser.add_argument(
        "--simulator",
        default="emdp",
        choices=("emdp", "reactive", "sumo"),
        help="emdp: the others replayed as logged (default); reactive: the eMDP with reactive "
        "replay (followers brake for the ego, then rejoin their log); sumo: rerun each log's "
        "SUMO simulation live, the others driven by SUMO and reacting to the ego "
        "(emdp_drive.evaluation.live_sumo; --policy may also be idm)",
    )
    parser.add_argument(
        "--sumo-scenario",
        default=None,
        metavar="PATH",
        help="with --simulator sumo: the SUMO files of every log (a shipped scenario name, a "
        "folder or a .sumocfg), or a folder of scenario folders named by each log's "
        "metadata['scenario']; default: metadata['scenario'] itself",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="with --simulator sumo: SUMO processes at a time (default 2)",
    )
    parser.add_argument(
        "--no-clips", action="store_true", help="skip the GIFs of failing scenarios"
    )
    parser.add_argument(
        "--on-collision",
        default="continue",
        choices=("end", "continue"),
        help="continue (default): a collision is counted and the rollout runs on over the "
        "ego's whole presence, as Waymax and PufferDrive score; end: a rollout ends at its "
        "first collision (App. D's termination, as in training), which flatters the ADE of "
        "policies that collide, since their episodes have fewer steps to drift over",
    )
    parser.add_argument(
        "--max-plots",
        type=int,
        default=16,
        metavar="N",
        help="at most N scenario plots, failing scenarios first (default 16; about 1 s each)",
    )
    parser.add_argument(
        "--max-clips",
        type=int,
        default=4,
        metavar="N",
        help="at most N GIFs of failing scenarios (default 4; several seconds each)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--junit",
        default=None,
        metavar="PATH",
        help="also write the JUnit XML (one test case per scenario; always written as "
        "REPORT/junit.xml) to PATH, where a CI system collects test results",
    )


EVAL = Command(
    name="eval",
    help="run a policy on a scenario suite and write a pass/fail report",
    description="Closed-loop scenario regression test; exits 1 when a threshold fails.",
    add_arguments=_add_eval_arguments,
    handler=run_eval,
    defaults={"handler": run_eval},
)
add_eval_parser = EVAL.add_to


def _add_fidelity_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``emdp-drive fidelity``."""
    parser.add_argument("log", help="a saved DrivingLog (.npz)")
    parser.add_argument("--gamma", type=float, default=0.95, help="discount in (0, 1)")
    parser.add_argument("--reward-lipschitz", type=float, default=1.0, help="L_R")
    parser.add_argument(
        "--transition-lipschitz",
        type=float,
        default=1.0,
        help="L_bar = min(L, L^); gamma*L_bar < 1",
    )
    parser.add_argument("--match", default="heading", choices=("heading", "position"))
    parser.add_argument("--heading-weight", type=float, default=0.0, help="[m/rad] in the distance")


FIDELITY = Command(
    name="fidelity",
    help="kernel-vs-log one-step divergence and the Lemma 5.2 value-error bound",
    description="Estimate K_bar from a log and print the eMDP value-error bound.",
    add_arguments=_add_fidelity_arguments,
    handler=run_fidelity,
    defaults={"handler": run_fidelity},
)
add_fidelity_parser = FIDELITY.add_to


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point with the ``eval`` and ``fidelity`` commands."""
    parser = argparse.ArgumentParser(prog="emdp-drive")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for command in (EVAL, FIDELITY):
        command.add_to(subparsers)
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
