"""highD and the other levelX drone datasets (inD, rounD, exiD, uniD) as
:class:`~emdp_drive.driving_log.DrivingLog`.

Spec: the format documents shipped with each dataset (levelxdata.com; highD: "The highD
Dataset: Format", Krajewski et al. 2018). A recording ``XX`` is three CSVs:
``XX_tracks.csv`` (one row per track per frame), ``XX_tracksMeta.csv`` (one row per track) and
``XX_recordingMeta.csv`` (one row); the meta files are read from beside the tracks.

**highD** ``XX_tracks.csv`` (read columns; names case-insensitive):

=================  ===============================================================================
``frame``          frame number (``frameRate`` Hz, 25 in highD)
``id``             track id -> ``log.ids``
``x``, ``y``       [m] the **upper-left corner** of the bounding box in image axes (x right,
                   **y down**)
``width``          [m] box extent along x (the vehicle's length: highD roads run along x)
``height``         [m] box extent along y (the vehicle's width)
``xVelocity``,     [m/s] velocity in image axes (y down)
``yVelocity``
``laneId``         -> ``metadata`` is not filled per row; lanes come from the markings
=================  ===============================================================================

Conversion (image axes -> right-handed x right, y up; box centre)::

    x_c = x + width / 2        y_c = -(y + height / 2)
    v   = (xVelocity, -yVelocity)     speed = |v|     heading = atan2(v_y, v_x)

(a vehicle at rest keeps the heading of its driving direction: 0 for ``drivingDirection`` 2,
pi for 1). Box length = ``width``, box width = ``height``.

**inD / rounD / exiD / uniD** ``XX_tracks.csv``: ``recordingId``, ``trackId``, ``frame``,
``xCenter``, ``yCenter`` [m] (box centre, local right-handed frame), ``heading`` [deg, CCW from
+x], ``length``, ``width`` [m], ``xVelocity``, ``yVelocity`` [m/s]; converted with
``heading = radians(heading)``.

``XX_tracksMeta.csv``: ``id``/``trackId``, ``class`` (``Car``, ``Truck``, ``truck_bus``,
``motorcycle`` -> vehicle; ``bicycle`` -> cyclist; ``pedestrian``), ``drivingDirection`` (highD).
``XX_recordingMeta.csv``: ``frameRate`` [Hz] (dt = 1 / frameRate), ``locationId``,
``speedLimit`` [m/s, -1 = none], and in highD ``upperLaneMarkings`` / ``lowerLaneMarkings``
(``;``-separated image y [m] of the lane markings), which become lanes: one between each pair
of neighbouring markings, centre ``-(m_i + m_{i+1}) / 2``, width ``m_{i+1} - m_i``, running
over the tracks' x range (upper lanes towards -x, lower lanes towards +x).

A recording is long (highD: ~15 min at 25 Hz, over a thousand vehicles): ``frames=(first,
stop)`` reads a window. ``dt=`` resamples (:meth:`DrivingLog.resample`, never across gaps) only
when asked.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..driving_log import DrivingLog
from ..errors import ConfigError, LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits
from ._dataset import (
    COORDINATE_LIMIT,
    SIZE_LIMIT,
    SPEED_LIMIT,
    agent_kind,
    check_rows,
    first_repeat,
    frame_grid,
    lanes_to_road,
    read_csv_columns,
    track_columns,
)
from ._stream import LOG_UNITS, check_input_file, exists, records_to_log

__all__ = ["HIGHD_FRAME_RATE", "levelx_files", "read_levelx"]

HIGHD_FRAME_RATE = 25.0
"""highD's frame rate [Hz], used when a recording has no ``XX_recordingMeta.csv``."""

_FIX = "the levelX format documents (levelxdata.com) list the columns"


def levelx_files(tracks: str | os.PathLike[str]) -> tuple[Path, Path, Path]:
    """(tracks, tracksMeta, recordingMeta) paths of a recording given its ``XX_tracks.csv``."""
    tracks = Path(tracks)
    match = re.match(r"(.*)_tracks(\.csv(?:\.gz)?)$", tracks.name, re.IGNORECASE)
    if match is None:
        return tracks, tracks.with_name("tracksMeta.csv"), tracks.with_name("recordingMeta.csv")
    stem, suffix = match.groups()
    return (
        tracks,
        tracks.with_name(f"{stem}_tracksMeta{suffix}"),
        tracks.with_name(f"{stem}_recordingMeta{suffix}"),
    )


def _header(path: Path, limits: Limits) -> set[str]:
    from ._stream import open_maybe_gzip, read_line

    with open_maybe_gzip(path, limits=limits, what="levelX tracks") as handle:
        first = read_line(handle, str(path), limits).decode("utf-8", "replace").lstrip("\ufeff")
    return {name.strip().strip('"').lower() for name in first.strip().split(",")}


def read_levelx(
    path: str | os.PathLike[str],
    *,
    frames: tuple[int, int] | None = None,
    dt: float | None = None,
    ego: str | None = None,
    with_road: bool = True,
    map: str | os.PathLike[str] | None = None,
    limits: Limits = DEFAULT_LIMITS,
) -> DrivingLog:
    """Read a levelX recording (``XX_tracks.csv`` + its meta files) into a :class:`DrivingLog`.

    Args:
        path: the ``XX_tracks.csv`` (plain or gzip).
        frames: ``(first, stop)``: only frames ``first <= frame < stop``.
        dt: resample to this step [s] (e.g. the kernel's 0.1 s); default the recording's
            ``1 / frameRate``.
        ego: the default ego's track id (none by default: drone data has no ego car).
        with_road: build lanes from highD's lane markings.
        map: the recording's Lanelet2 map (inD / rounD / exiD ship one per location): its
            lanelets become ``log.road``, projected into the tracks' frame with the recording
            meta's ``latLocation``, ``lonLocation``, ``xUtmOrigin`` and ``yUtmOrigin``
            (:func:`~emdp_drive.sources.lanelet2.read_lanelet2`).
        limits: value and grid limits and the reading budget
            (:class:`~emdp_drive.limits.Limits`); the grid is checked before it is allocated.

    ``metadata``: ``source`` (``"highd"`` or ``"levelx"``), ``scenario`` (file stem),
    ``recording_id``, ``location_id``, ``frame_rate``, ``first_frame``, ``speed_limit``,
    ``classes`` (id -> class), ``ego_candidates`` (cars by time present, longest first).

    Raises :class:`LogFormatError` naming the file, the line, the column and the fix.
    """
    tracks, tracks_meta, recording_meta = levelx_files(path)
    source = str(tracks)
    if dt is not None and not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"read_levelx: 'dt' must be > 0 s, got {dt}")
    if frames is not None and not (len(frames) == 2 and frames[0] < frames[1]):
        raise ConfigError(
            f"read_levelx: 'frames' must be (first, stop) with first < stop, got {frames}"
        )
    check_input_file(tracks, "levelX tracks (*_tracks.csv)")
    columns = _header(tracks, limits)
    highd = {"x", "y", "width", "height", "xvelocity", "yvelocity"} <= columns
    id_name = "id" if "id" in columns else "trackid"
    if highd:
        numeric = ("frame", id_name, "x", "y", "width", "height", "xvelocity", "yvelocity")
    else:
        numeric = (
            "frame",
            id_name,
            "xcenter",
            "ycenter",
            "heading",
            "length",
            "width",
            "xvelocity",
            "yvelocity",
        )
    values, lines = read_csv_columns(
        tracks, numeric=numeric, fix=_FIX, what="levelX tracks", limits=limits
    )

    bounds = {name: COORDINATE_LIMIT for name in numeric}
    bounds.update(xvelocity=SPEED_LIMIT, yvelocity=SPEED_LIMIT, heading=1e6, length=SIZE_LIMIT)
    bounds.update(width=SIZE_LIMIT, height=SIZE_LIMIT, frame=1e9)
    bounds[id_name] = 1e12
    sizes = [name for name in ("width", "height", "length") if name in values]
    checked = {name: bounds[name] for name in numeric}
    check_rows(values, lines, checked, source, _FIX, positive=sizes)
    frame = values["frame"]
    if np.any(frame != np.rint(frame)) or np.any(values[id_name] != np.rint(values[id_name])):
        bad = (frame != np.rint(frame)) | (values[id_name] != np.rint(values[id_name]))
        i = int(np.flatnonzero(bad)[0])
        raise LogFormatError(
            f"{where(source, 'frame/id', int(lines[i]))}frame and id must be integers"
        )
    if frames is not None:
        keep = (frame >= frames[0]) & (frame < frames[1])
        values = {name: array[keep] for name, array in values.items()}
        lines = lines[keep]
        frame = values["frame"]
    if frame.size == 0:
        raise LogFormatError(f"{source}: no rows" + (f" in frames {frames}" if frames else ""))
    meta = _recording_meta(recording_meta, limits)
    classes, directions = _tracks_meta(tracks_meta, limits)
    rate = meta.get("framerate", HIGHD_FRAME_RATE)
    if not (np.isfinite(rate) and 0 < rate <= 1000):
        raise LogFormatError(
            f"{where(str(recording_meta), 'frameRate')}{rate!r} is not a frame rate in Hz"
        )
    first_frame = int(frame.min())
    step = (frame - first_frame).astype(np.int64)
    track = values[id_name].astype(np.int64)
    column, ids = track_columns(track)
    shape = frame_grid(source, step, len(ids), limits, frame_field="frame", grid_field="frame/id")
    i = first_repeat(step, column, shape[1])
    if i is not None:
        raise LogFormatError(
            f"{where(source, id_name, int(lines[i]))}track {ids[column[i]]} appears twice in frame "
            f"{int(frame[i])}; keep one row per track and frame"
        )
    vx = values["xvelocity"]
    if highd:
        # image axes (y down, box corner) -> right-handed, box centre
        x = values["x"] + 0.5 * values["width"]
        y = -(values["y"] + 0.5 * values["height"])
        vy = -values["yvelocity"]
        length, width = values["width"], values["height"]
        at_rest = np.array([np.pi if directions.get(ids[c]) == 1 else 0.0 for c in range(len(ids))])
        heading = np.where(np.hypot(vx, vy) > 0.1, np.arctan2(vy, vx), at_rest[column])
    else:
        x, y, vy = values["xcenter"], values["ycenter"], values["yvelocity"]
        length, width = values["length"], values["width"]
        heading = np.radians(values["heading"])
    valid = np.zeros(shape, bool)
    valid[step, column] = True
    raw_classes = [classes.get(i, "car") for i in ids]
    kinds = [agent_kind(c) for c in raw_classes]
    presence = valid.sum(axis=0)
    candidates = [ids[c] for c in np.argsort(-presence, kind="stable") if kinds[c] == "vehicle"]
    road = _lanes(meta, x) if highd and with_road else None
    if map is not None and with_road:
        road = _lanelet_road(map, meta, recording_meta, limits)
    if ego is not None and ego not in ids:
        raise ConfigError(f"{source}: ego {ego!r} is not a track id of the recording")
    speed_limit = meta.get("speedlimit", -1.0)
    metadata: dict[str, Any] = {
        "source": "highd" if highd else "levelx",
        "scenario": tracks.name.split(".")[0],
        "file": tracks.name,
        "recording_id": _maybe_int(meta.get("id", meta.get("recordingid"))),
        "location_id": _maybe_int(meta.get("locationid")),
        "frame_rate": float(rate),
        "first_frame": first_frame,
        "speed_limit": None if not speed_limit > 0 else float(speed_limit),
        "classes": dict(zip(ids, raw_classes, strict=True)),
        "ego_candidates": candidates[:10],
        "meta_files": [p.name for p in (tracks_meta, recording_meta) if exists(p)],
        "units": LOG_UNITS,
    }
    log = records_to_log(
        source,
        step,
        column,
        valid,
        x=x,
        y=y,
        heading=heading,
        speed=np.hypot(vx, vy),
        length=length,
        width=width,
        ids=ids,
        dt=1.0 / float(rate),
        t0=first_frame / float(rate),
        ego=ego,
        metadata=metadata,
        road=road,
        limits=limits,
        agent_type=kinds,
    )
    if dt is not None and abs(dt - log.dt) > 1e-12:
        log = log.resample(dt)
    return log


def _maybe_int(value: Any) -> int | None:
    return int(value) if isinstance(value, float) and np.isfinite(value) else None


def _meta_rows(path: Path, limits: Limits) -> tuple[list[str], list[list[str]]]:
    """Header (lower case) and rows of a small meta CSV (streamed by the csv module)."""
    import csv

    from ._stream import text_stream

    try:
        with text_stream(path, limits=limits, what="a levelX meta file") as handle:
            rows = list(csv.reader(handle))
    except FileNotFoundError:
        return [], []
    except (UnicodeDecodeError, csv.Error, OSError, EOFError) as exc:
        raise LogFormatError(f"{path}: unreadable meta file ({exc})") from None
    except LogFormatError as exc:
        if "no such file" in str(exc):  # the meta files are optional
            return [], []
        raise
    if not rows:
        return [], []
    return [name.strip().lower() for name in rows[0]], rows[1:]


def _lanelet_road(map_file: Any, meta: dict[str, Any], recording_meta: Path, limits: Limits) -> Any:
    """The lanelets of ``map_file`` in the tracks' frame (UTM minus the recording's origin)."""
    from .lanelet2 import read_lanelet2

    needed = ("latlocation", "lonlocation", "xutmorigin", "yutmorigin")
    missing = [k for k in needed if not isinstance(meta.get(k), float)]
    if missing:
        raise LogFormatError(
            f"{where(str(recording_meta), missing[0])}missing or not a number; the map needs the "
            "recording's location and UTM origin to land in the tracks' frame"
        )
    lanelets = read_lanelet2(
        map_file,
        origin=(meta["latlocation"], meta["lonlocation"]),
        utm_origin=(meta["xutmorigin"], meta["yutmorigin"]),
        limits=limits,
    )
    return lanelets.road


def _recording_meta(path: Path, limits: Limits) -> dict[str, Any]:
    """The recording meta's numbers (``frameRate``...) and its lane markings (text)."""
    header, rows = _meta_rows(path, limits)
    if not rows:
        return {}
    row = rows[0]
    out: dict[str, Any] = {}
    for index, name in enumerate(header):
        text = row[index].strip() if index < len(row) else ""
        if name in ("upperlanemarkings", "lowerlanemarkings"):
            try:
                marks = [float(v) for v in text.split(";") if v.strip()]
            except ValueError:
                raise LogFormatError(
                    f"{where(str(path), name, 2)}{text[:40]!r} is not ';'-separated numbers"
                ) from None
            if not all(abs(v) <= COORDINATE_LIMIT for v in marks):
                raise LogFormatError(f"{where(str(path), name, 2)}non-finite lane marking")
            out[name] = sorted(marks)
            continue
        try:
            out[name] = float(text)
        except ValueError:
            out[name] = text
    for key in ("framerate", "speedlimit"):
        if key in out and not isinstance(out[key], float):
            raise LogFormatError(f"{where(str(path), key, 2)}{out[key]!r} is not a number")
    return out


def _tracks_meta(path: Path, limits: Limits) -> tuple[dict[str, str], dict[str, int]]:
    """Track id -> class, and track id -> highD ``drivingDirection``."""
    header, rows = _meta_rows(path, limits)
    if not rows:
        return {}, {}
    id_index = (
        header.index("id")
        if "id" in header
        else header.index("trackid")
        if "trackid" in header
        else None
    )
    if id_index is None:
        raise LogFormatError(f"{where(str(path), 'id', 1)}the tracks meta has no id column")
    class_index = header.index("class") if "class" in header else None
    direction_index = header.index("drivingdirection") if "drivingdirection" in header else None
    classes: dict[str, str] = {}
    directions: dict[str, int] = {}
    for number, row in enumerate(rows, start=2):
        if not row:
            continue
        try:
            key = str(int(float(row[id_index])))
            if class_index is not None:
                classes[key] = row[class_index].strip()
            if direction_index is not None:
                directions[key] = int(float(row[direction_index]))
        except (ValueError, IndexError, OverflowError):
            raise LogFormatError(
                f"{where(str(path), None, number)}malformed tracks-meta row; {_FIX}"
            ) from None
    return classes, directions


def _lanes(meta: dict[str, Any], x: np.ndarray) -> Any:
    """highD lanes between neighbouring markings (image y [m] -> right-handed)."""
    start, stop = float(x.min()) - 10.0, float(x.max()) + 10.0
    polylines, widths, lane_ids = [], [], []
    for side, towards in (("upperlanemarkings", -1), ("lowerlanemarkings", 1)):
        marks = meta.get(side, [])
        for k in range(len(marks) - 1):
            width = marks[k + 1] - marks[k]
            if width <= 0:
                continue
            centre = -(marks[k] + marks[k + 1]) / 2
            ends = [start, stop] if towards > 0 else [stop, start]
            polylines.append(np.array([[ends[0], centre], [ends[1], centre]]))
            widths.append(width)
            lane_ids.append(f"{side[:5]}_{k}")
    limit = meta.get("speedlimit", -1.0)
    speeds = [float(limit) if 0 < limit <= 150 else 0.0] * len(polylines)
    return (
        lanes_to_road(polylines, lane_ids, widths=widths, speed_limits=speeds)
        if polylines
        else None
    )
