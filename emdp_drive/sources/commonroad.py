"""CommonRoad scenarios (XML, versions 2018b and 2020a) as
:class:`~emdp_drive.driving_log.DrivingLog`, streamed without ``commonroad-io``.

Spec: "CommonRoad: XML Format Documentation" (commonroad.in.tum.de, the 2020a document and the
XSD ``XML_commonRoad_XSD_2020a.xsd``). CommonRoad redistributes NGSIM (US-101, I-80,
Lankershim, Peachtree) and highD scenarios in this format.

Elements read (anything else is skipped; values of ``<exact>``, or the middle of
``<intervalStart>`` / ``<intervalEnd>``):

================================================  ==============================================
``<commonRoad timeStepSize= benchmarkID=``         dt [s]; ``benchmarkID`` (2020a) or ``id``
                                                   (2018b) -> ``metadata["scenario"]``
``<lanelet id>``                                   a lane: ``<leftBound>`` / ``<rightBound>``
                                                   ``<point><x/><y/></point>`` lists [m]; the
                                                   centre line is their mean after resampling
                                                   by arc length, the width their median
                                                   distance
``<dynamicObstacle id>`` (2020a),                  a road user -> a column, ``id`` -> ``log.ids``
``<obstacle id><role>dynamic</role>`` (2018b)
``<type>``                                         ``car``, ``truck``, ``bus``, ``motorcycle``,
                                                   ``taxi``, ``priorityVehicle``,
                                                   ``parkedVehicle`` -> vehicle; ``bicycle`` ->
                                                   cyclist; ``pedestrian``; others -> other
``<shape><rectangle><length/><width/>``            box size [m] (``<circle><radius/>``: 2 r
                                                   square)
``<initialState>``, ``<trajectory><state>``        ``<position><point><x/><y/>`` [m] (the
                                                   shape's centre), ``<orientation>`` [rad,
                                                   CCW from +x], ``<time>`` (integer step),
                                                   ``<velocity>`` [m/s] along the orientation
``<position>`` given as a set (2020a XSD)          read at its centre: a ``<rectangle>`` /
                                                   ``<circle>``'s ``<center><x/><y/>`` (the
                                                   origin when absent), a ``<polygon>``'s area
                                                   centroid, a ``<lanelet ref>``'s outline
                                                   centroid; several shapes: the mean of their
                                                   centres
``<staticObstacle id>`` (2020a), ``<obstacle>``    a column valid at every step at its
with ``<role>static</role>`` (2018b)               ``<initialState>``, speed 0
``<planningProblem id>``                           its ``<initialState>`` position and time ->
                                                   ``metadata["planning_problems"]`` (the
                                                   problem's ego has no recorded trajectory)
================================================  ==============================================

An obstacle is valid at the time steps its states list; gaps stay gaps. A set-valued state (a
position shape, an interval) is read at its centre and counted: ``metadata["set_valued_states"]``
(obstacle states with any set-valued field) and ``metadata["set_valued_fields"]`` (per field:
``position``, ``orientation``, ``time``, ``velocity``).
"""

from __future__ import annotations

import os
from array import array
from pathlib import Path
from typing import Any

import numpy as np

from ..driving_log import DrivingLog
from ..errors import ConfigError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits
from ._dataset import COORDINATE_LIMIT, agent_kind, lanes_to_road, resample_polyline
from ._stream import LOG_UNITS, as_buffer, records_to_log, stream_xml

__all__ = ["read_commonroad"]

_FIX = "check the file against the CommonRoad XSD (commonroad.in.tum.de)"
_STATE_FIELDS = ("x", "y", "orientation", "time", "velocity")
_LIMITS = {"x": COORDINATE_LIMIT, "y": COORDINATE_LIMIT, "orientation": 1e6, "velocity": 1e3}


def _polygon_centre(vertices: np.ndarray) -> tuple[float, float]:
    """Area centroid of the polygon ``vertices`` ``[K, 2]`` [m] (shoelace: ``A = 1/2 sum c_i``,
    ``C_x = sum (x_i + x_i+1) c_i / 6A`` with ``c_i = x_i y_i+1 - x_i+1 y_i``; a repeated
    closing vertex adds nothing), the mean of the vertices when the area is zero."""
    x, y = np.asarray(vertices, np.float64).reshape(-1, 2).T
    x_next, y_next = np.roll(x, -1), np.roll(y, -1)
    cross = x * y_next - x_next * y
    area = 0.5 * float(cross.sum())
    if not abs(area) > 1e-9 * max(float(np.ptp(x) * np.ptp(y)), 1e-300):
        return float(x.mean()), float(y.mean())
    return (
        float(((x + x_next) * cross).sum() / (6 * area)),
        float(((y + y_next) * cross).sum() / (6 * area)),
    )


class _Parser:
    """Streaming state of :func:`read_commonroad`."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.root: dict[str, str] | None = None
        self.stack: list[str] = []
        self.text: list[str] = []
        # lanelets
        self.lanelets: list[tuple[str, np.ndarray, np.ndarray]] = []
        self.lanelet: dict[str, Any] | None = None
        self.bound: list[tuple[float, float]] | None = None
        self.point: dict[str, float] = {}
        # obstacles
        self.obstacle: dict[str, Any] | None = None
        self.obstacles: list[dict[str, Any]] = []
        self.state: dict[str, Any] | None = None
        self.column = array("q")
        self.values = {name: array("d") for name in _STATE_FIELDS}
        self.state_lines = array("q")
        self.problems: list[dict[str, Any]] = []
        self.problem: dict[str, Any] | None = None
        # set-valued states: the shape being read inside a <position>, the rows whose position
        # names lanelets (resolved once every lanelet is read), counts per field
        self.region: dict[str, Any] | None = None
        self.pending: list[tuple[int, list[tuple[float, float]], list[str], int]] = []
        self.set_valued: dict[str, int] = {}
        self.set_valued_states = 0

    # -- expat callbacks ---------------------------------------------------------------------

    def on_text(self, data: str) -> None:
        self.text.append(data)

    def start(self, tag: str, attrs: dict[str, str], line: int) -> None:
        if self.root is None:
            if tag != "commonRoad":
                raise LogFormatError(
                    f"{where(self.source, None, line)}root element is <{tag}>, not <commonRoad>; "
                    "this is not a CommonRoad scenario"
                )
            self.root = dict(attrs)
            self.stack.append(tag)
            return
        parent = self.stack[-1] if self.stack else ""
        self.stack.append(tag)
        self.text = []
        if tag == "lanelet" and parent == "commonRoad":
            self.lanelet = {"id": attrs.get("id", f"lanelet@{line}"), "line": line}
        elif tag in ("leftBound", "rightBound") and self.lanelet is not None:
            self.bound = []
        elif tag == "point":
            self.point = {}
        elif tag in ("dynamicObstacle", "staticObstacle", "obstacle") and parent == "commonRoad":
            self.obstacle = {
                "id": attrs.get("id", ""),
                "role": {"dynamicObstacle": "dynamic", "staticObstacle": "static"}.get(tag),
                "type": "unknown",
                "size": None,
                "line": line,
                "index": len(self.obstacles),
                "states": 0,
            }
            if not self.obstacle["id"]:
                raise LogFormatError(
                    f"{where(self.source, 'id', line)}<{tag}> has no id; give every obstacle an id"
                )
        elif tag == "planningProblem" and parent == "commonRoad":
            self.problem = {"id": attrs.get("id", ""), "line": line}
        elif tag in ("initialState", "state") and (
            self.obstacle is not None or self.problem is not None
        ):
            self.state = {"line": line}
        elif self.state is not None and parent == "position":
            if tag in ("rectangle", "circle", "polygon"):
                self.region = {"kind": tag, "center": None, "vertices": [], "line": line}
            elif tag == "lanelet":
                self.state.setdefault("lanelets", []).append(attrs.get("ref", ""))
        elif tag == "center" and self.region is not None:
            self.point = {}

    def end(self, tag: str, line: int) -> None:
        text = "".join(self.text).strip()
        self.text = []
        self.stack.pop()
        parent = self.stack[-1] if self.stack else ""
        if tag in ("x", "y") and (
            parent == "point" or (parent == "center" and self.region is not None)
        ):
            self.point[tag] = self._number(text, tag, line, _LIMITS[tag])
        elif tag == "center" and self.region is not None:
            self.region["center"] = self._xy(line)
        elif tag == "point" and self.region is not None and parent == "polygon":
            self.region["vertices"].append(self._xy(line))
        elif tag in ("rectangle", "circle", "polygon") and self.region is not None:
            assert self.state is not None
            self.state.setdefault("centres", []).append(self._region_centre(self.region))
            self.region = None
        elif tag == "point" and self.bound is not None and parent in ("leftBound", "rightBound"):
            self.bound.append(self._xy(line))
        elif tag == "point" and self.state is not None and parent == "position":
            self.state["x"], self.state["y"] = self._xy(line)
        elif (
            tag in ("leftBound", "rightBound")
            and self.lanelet is not None
            and self.bound is not None
        ):
            self.lanelet[tag] = self.bound
            self.bound = None
        elif tag == "lanelet" and self.lanelet is not None and parent == "commonRoad":
            self._end_lanelet(line)
        elif self.state is not None and tag in ("exact", "intervalStart", "intervalEnd"):
            if parent in ("orientation", "time", "velocity"):
                self.state.setdefault(parent, {})[tag] = self._number(text, parent, line, 1e9)
        elif tag in ("initialState", "state") and self.state is not None:
            self._end_state(tag, line)
        elif (
            self.obstacle is not None
            and tag == "type"
            and parent in ("dynamicObstacle", "staticObstacle", "obstacle")
        ):
            self.obstacle["type"] = text
        elif self.obstacle is not None and tag == "role" and parent == "obstacle":
            self.obstacle["role"] = text
        elif (
            self.obstacle is not None
            and tag in ("length", "width", "radius")
            and parent in ("rectangle", "circle")
            and "shape" in self.stack
            and "occupancySet" not in self.stack
        ):
            size = self.obstacle.setdefault("shape", {})
            size[tag] = self._number(text, tag, line, 1e4)
        elif tag in ("dynamicObstacle", "staticObstacle", "obstacle") and parent == "commonRoad":
            self._end_obstacle(line)
        elif tag == "planningProblem" and self.problem is not None:
            self.problems.append(self.problem)
            self.problem = None

    # -- helpers -----------------------------------------------------------------------------

    def _number(self, text: str, field: str, line: int, limit: float) -> float:
        try:
            value = float(text)
        except ValueError:
            raise LogFormatError(
                f"{where(self.source, field, line)}{text[:40]!r} is not a number; {_FIX}"
            ) from None
        if not abs(value) <= limit:
            raise LogFormatError(
                f"{where(self.source, field, line)}{text[:40]!r} is non-finite or beyond "
                f"±{limit:g}; {_FIX}"
            )
        return value

    def _xy(self, line: int) -> tuple[float, float]:
        if "x" not in self.point or "y" not in self.point:
            raise LogFormatError(
                f"{where(self.source, 'point', line)}<point> needs <x> and <y>; {_FIX}"
            )
        return self.point["x"], self.point["y"]

    def _value(self, field: str, line: int) -> float | None:
        entry = (self.state or {}).get(field)
        if entry is None:
            return None
        if "exact" in entry:
            return float(entry["exact"])
        if "intervalStart" in entry and "intervalEnd" in entry:
            return 0.5 * (entry["intervalStart"] + entry["intervalEnd"])
        raise LogFormatError(
            f"{where(self.source, field, line)}<{field}> needs <exact> or <intervalStart> and "
            f"<intervalEnd>; {_FIX}"
        )

    def _region_centre(self, region: dict[str, Any]) -> tuple[float, float]:
        """Centre of a set-valued position's shape: a rectangle's or circle's ``<center>``
        (the origin when absent, as the XSD defaults it), a polygon's area centroid."""
        if region["kind"] != "polygon":
            return region["center"] if region["center"] is not None else (0.0, 0.0)
        vertices = np.array(region["vertices"], np.float64).reshape(-1, 2)
        if len(vertices) < 3:
            raise LogFormatError(
                f"{where(self.source, 'polygon', int(region['line']))}a <polygon> needs >= 3 "
                f"<point>s; {_FIX}"
            )
        return _polygon_centre(vertices)

    def _end_lanelet(self, line: int) -> None:
        lanelet = self.lanelet
        assert lanelet is not None
        self.lanelet = None
        for side in ("leftBound", "rightBound"):
            points = lanelet.get(side)
            if points is None or len(points) < 2:
                raise LogFormatError(
                    f"{where(self.source, side, int(lanelet['line']))}lanelet "
                    f"{lanelet['id']!r} needs a <{side}> of >= 2 points; {_FIX}"
                )
        self.lanelets.append(
            (str(lanelet["id"]), np.array(lanelet["leftBound"]), np.array(lanelet["rightBound"]))
        )

    def _end_state(self, tag: str, line: int) -> None:
        state = self.state
        assert state is not None
        self.state = None
        lanelet_refs = state.get("lanelets", [])
        if "x" not in state and state.get("centres") and not lanelet_refs:
            state["x"], state["y"] = np.mean(state["centres"], axis=0).tolist()
        if self.problem is not None and self.obstacle is None:
            if tag == "initialState":
                self.problem["x"] = state.get("x")
                self.problem["y"] = state.get("y")
                self.problem["time"] = self._value_of(state, "time", line)
            return
        obstacle = self.obstacle
        assert obstacle is not None
        if "x" not in state and not lanelet_refs:
            raise LogFormatError(
                f"{where(self.source, 'position', int(state['line']))}the state of obstacle "
                f"{obstacle['id']!r} has no <position> (<point>, or shapes: <rectangle>, "
                f"<circle>, <polygon>, <lanelet ref>); {_FIX}"
            )
        if lanelet_refs:  # resolved after the whole file, when every lanelet is known
            self.pending.append(
                (len(self.state_lines), state.get("centres", []), lanelet_refs, state["line"])
            )
            state["x"] = state["y"] = float("nan")
        values = {"x": state["x"], "y": state["y"]}
        fields = [
            field
            for field in ("orientation", "time", "velocity")
            if "exact" not in state.get(field, {"exact": 0})
        ]
        if state.get("centres") or lanelet_refs:
            fields.insert(0, "position")
        for field in fields:
            self.set_valued[field] = self.set_valued.get(field, 0) + 1
        self.set_valued_states += bool(fields)
        for field, default in (("orientation", None), ("time", None), ("velocity", 0.0)):
            value = self._value_of(state, field, line)
            if value is None:
                if default is None and not (field == "time" and obstacle["role"] == "static"):
                    raise LogFormatError(
                        f"{where(self.source, field, int(state['line']))}the state of obstacle "
                        f"{obstacle['id']!r} has no <{field}>; {_FIX}"
                    )
                value = 0.0 if default is None else default
            values[field] = value
        if values["time"] != int(values["time"]) or values["time"] < 0:
            raise LogFormatError(
                f"{where(self.source, 'time', int(state['line']))}time {values['time']!r} is not "
                f"a step index (0, 1, 2...); {_FIX}"
            )
        self.column.append(int(obstacle["index"]))
        for field in _STATE_FIELDS:
            self.values[field].append(float(values[field]))
        self.state_lines.append(int(state["line"]))
        obstacle["states"] += 1

    def _value_of(self, state: dict[str, Any], field: str, line: int) -> float | None:
        saved, self.state = self.state, state
        try:
            return self._value(field, line)
        finally:
            self.state = saved

    def _end_obstacle(self, line: int) -> None:
        obstacle = self.obstacle
        assert obstacle is not None
        self.obstacle = None
        shape = obstacle.get("shape", {})
        if "length" in shape and "width" in shape:
            size = (shape["length"], shape["width"])
        elif "radius" in shape:
            size = (2 * shape["radius"], 2 * shape["radius"])
        else:
            raise LogFormatError(
                f"{where(self.source, 'shape', int(obstacle['line']))}obstacle "
                f"{obstacle['id']!r} needs a <rectangle> (length, width) or <circle> shape; {_FIX}"
            )
        if not (size[0] > 0 and size[1] > 0):
            raise LogFormatError(
                f"{where(self.source, 'shape', int(obstacle['line']))}obstacle "
                f"{obstacle['id']!r} has a non-positive size; {_FIX}"
            )
        obstacle["size"] = size
        if obstacle["states"] == 0:
            raise LogFormatError(
                f"{where(self.source, 'initialState', int(obstacle['line']))}obstacle "
                f"{obstacle['id']!r} has no state; {_FIX}"
            )
        self.obstacles.append(obstacle)


def read_commonroad(
    path: str | os.PathLike[str],
    *,
    ego: str | None = None,
    with_road: bool = True,
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """Stream a CommonRoad scenario XML (plain or gzip) into a :class:`DrivingLog` (see the
    module docstring for the elements read).

    ``metadata``: ``source`` (``"commonroad"``), ``scenario``, ``version``, ``file``,
    ``obstacle_types`` (id -> CommonRoad type), ``static_obstacles`` (ids),
    ``planning_problems`` (id, x, y, time of each), ``ego_candidates`` (dynamic obstacles by time
    present, longest first), ``set_valued_states`` and ``set_valued_fields`` (states read at the
    centre of a shape or interval).

    ``limits`` (:class:`~emdp_drive.limits.Limits`) bounds the values, ids, the grid (checked
    before it is allocated) and what is inflated from a gzipped file.

    Raises :class:`LogFormatError` naming the file, the line, the element and the fix.
    """
    source = str(path)
    parser = _Parser(source)
    stream_xml(
        path,
        parser.start,
        parser.end,
        what="a CommonRoad scenario (<commonRoad>)",
        text=parser.on_text,
        limits=limits,
    )
    if parser.root is None:
        raise LogFormatError(f"{source}: no <commonRoad> root element")
    root = parser.root
    _place_on_lanelets(parser)
    try:
        dt = float(root.get("timeStepSize", ""))
    except ValueError:
        dt = float("nan")
    if not (np.isfinite(dt) and 0 < dt <= 100):
        raise LogFormatError(
            f"{where(source, 'timeStepSize', 1)}<commonRoad timeStepSize="
            f"{root.get('timeStepSize')!r}> must be a step in seconds; {_FIX}"
        )
    obstacles = parser.obstacles
    if not obstacles:
        raise LogFormatError(f"{where(source, 'dynamicObstacle')}the scenario has no obstacle")
    ids = [str(o["id"]) for o in obstacles]
    long_ids = [i for i, name in enumerate(ids) if len(name) > limits.max_id_length]
    if long_ids:
        obstacle = obstacles[long_ids[0]]
        raise LogFormatError(
            f"{where(source, 'id', int(obstacle['line']))}obstacle id of "
            f"{len(ids[long_ids[0]])} characters, beyond Limits.max_id_length="
            f"{limits.max_id_length}; {_FIX}"
        )
    seen: set[str] = set()
    for obstacle in obstacles:
        if obstacle["id"] in seen:
            raise LogFormatError(
                f"{where(source, 'id', int(obstacle['line']))}obstacle id {obstacle['id']!r} "
                "appears twice"
            )
        seen.add(obstacle["id"])
    column = as_buffer(parser.column, np.int64)
    values = {name: as_buffer(parser.values[name], np.float64) for name in _STATE_FIELDS}
    lines = as_buffer(parser.state_lines, np.int64)
    static = np.array([o["role"] == "static" for o in obstacles])
    dynamic_rows = ~static[column]
    times = values["time"].astype(np.int64)
    first = int(times[dynamic_rows].min()) if dynamic_rows.any() else 0
    last = int(times[dynamic_rows].max()) if dynamic_rows.any() else 1
    shape = (max(last - first + 1, 2), len(obstacles))
    # before static obstacles are repeated at every step
    limits.check_grid(source, *shape, records=int(column.size), field="time")
    step = np.clip(times - first, 0, None)
    # a static obstacle is where its initial state says, at every step
    static_rows = np.flatnonzero(static[column])
    full_step = np.concatenate(
        [step[dynamic_rows], np.repeat(np.arange(shape[0]), static_rows.size)]
    )
    full_column = np.concatenate([column[dynamic_rows], np.tile(column[static_rows], shape[0])])
    picked = np.concatenate([np.flatnonzero(dynamic_rows), np.tile(static_rows, shape[0])])
    key = full_step * shape[1] + full_column
    order = np.argsort(key, kind="stable")
    repeated = order[1:][key[order[1:]] == key[order[:-1]]]
    if repeated.size:
        row = int(picked[repeated[0]])
        raise LogFormatError(
            f"{where(source, 'time', int(lines[row]))}obstacle {str(ids[column[row]])!r} has two states "
            f"at time step {int(times[row])}; keep one state per step"
        )
    speed = np.where(static[column], 0.0, values["velocity"])
    valid = np.zeros(shape, bool)
    valid[full_step, full_column] = True
    sizes = np.array([o["size"] for o in obstacles])
    raw_types = [str(o["type"]) for o in obstacles]
    kinds = [agent_kind(t) for t in raw_types]
    road = None
    if with_road and parser.lanelets:
        polylines, widths = [], []
        for _, left, right in parser.lanelets:
            count = max(left.shape[0], right.shape[0], 2)
            left_r, right_r = resample_polyline(left, count), resample_polyline(right, count)
            polylines.append(0.5 * (left_r + right_r))
            widths.append(max(float(np.median(np.hypot(*(left_r - right_r).T))), 0.1))
        road = lanes_to_road(polylines, [lane for lane, _, _ in parser.lanelets], widths=widths)
    if ego is not None and ego not in ids:
        raise ConfigError(f"{source}: ego {ego!r} is not an obstacle id of the scenario")
    presence = valid.sum(axis=0)
    metadata: dict[str, Any] = {
        "source": "commonroad",
        "scenario": root.get("benchmarkID", root.get("id", Path(source).stem)),
        "version": root.get("commonRoadVersion"),
        "file": Path(source).name,
        "obstacle_types": dict(zip(ids, raw_types, strict=True)),
        "static_obstacles": [ids[i] for i in np.flatnonzero(static)],
        "planning_problems": [
            {key: p.get(key) for key in ("id", "x", "y", "time")} for p in parser.problems
        ],
        "ego_candidates": [ids[c] for c in np.argsort(-presence, kind="stable") if not static[c]][
            :10
        ],
        "set_valued_states": parser.set_valued_states,
        "set_valued_fields": dict(sorted(parser.set_valued.items())),
        "units": LOG_UNITS,
    }
    return records_to_log(
        source,
        full_step,
        full_column,
        valid,
        x=values["x"][picked],
        y=values["y"][picked],
        heading=values["orientation"][picked],
        speed=speed[picked],
        length=sizes[full_column, 0],
        width=sizes[full_column, 1],
        ids=ids,
        dt=dt,
        t0=first * dt,
        ego=ego,
        metadata=metadata,
        road=road,
        limits=limits,
        agent_type=kinds,
    )


def _place_on_lanelets(parser: _Parser) -> None:
    """Put the states whose ``<position>`` names lanelets (``<lanelet ref>``) at the mean of
    those lanelets' area centroids and of the position's other shapes' centres."""
    if not parser.pending:
        return
    outlines = {
        lanelet: np.concatenate([left, right[::-1]]) for lanelet, left, right in parser.lanelets
    }
    for row, centres, refs, line in parser.pending:
        unknown = [ref for ref in refs if ref not in outlines]
        if unknown:
            raise LogFormatError(
                f"{where(parser.source, 'lanelet', line)}a <position> names lanelet "
                f"{unknown[0]!r}, which the scenario does not have; {_FIX}"
            )
        x, y = np.mean([*centres, *(_polygon_centre(outlines[ref]) for ref in refs)], axis=0)
        parser.values["x"][row], parser.values["y"][row] = float(x), float(y)
