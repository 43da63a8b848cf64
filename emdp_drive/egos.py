"""Which road users of a log are the ego: one choice that every entry point applies per log.

A folder of real scenarios has different vehicle ids in every file, so an ego list cannot be
one list for all logs. :func:`ego_columns` resolves an *ego spec* against one log:

=========================  ==================================================================
spec                       the egos of a log
=========================  ==================================================================
``None``                   the log's default ego (``log.ego``), else column 0 (one ego)
``"interest"``             the dataset's own agents of interest (:func:`interest_columns`):
                           WOMD's autonomous car and tracks to predict, Argoverse 2's focal
                           track, every vehicle of NGSIM / highD / levelX / INTERACTION /
                           CommonRoad; a simulated log's recorded ego
``"moving"``               every vehicle whose box centre gets at least
                           :data:`MOVING_DISTANCE` (5 m) from where it was first seen
``"all"``                  every road user
an id (str) or column      that vehicle, in every log (an error where a log lacks it)
a list of ids / columns    those vehicles, in every log
``{key: spec}``            per log: ``key`` is the log's index, its file (path or name) or its
                           scenario id; a log not named has no ego (it is still replayed)
a list of specs, one per   per log, in order (each a list of ids, a selector or None)
log
``callable(log)``          a predicate: returns a ``[N]`` bool mask or a list of ids / columns
=========================  ==================================================================

The selectors ``"interest"`` and ``"moving"`` keep road users the bicycle kernel models
(``agent_type == "vehicle"``) and leave out the agents that cleaning marked broken
(``metadata["broken_agents"]``, see :mod:`emdp_drive.sources.cleaning`) unless
``include_broken=True``; ``"moving"`` also leaves out ``metadata["static_agents"]``. Explicit ids
are taken as given. numpy only.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .driving_log import DrivingLog
from .errors import ConfigError
from .sources.detect import as_log

__all__ = [
    "EGO_SELECTORS",
    "MOVING_DISTANCE",
    "EgoSpec",
    "check_ego_spec",
    "check_keys_match",
    "ego_columns",
    "interest_columns",
    "moving_mask",
    "selection_summary",
]

EGO_SELECTORS = ("interest", "moving", "all")
"""The named ego selectors."""

MOVING_DISTANCE = 5.0
"""[m] how far from its first position a vehicle must get to count as ``"moving"``."""

EgoSpec = Any
"""What :func:`ego_columns` resolves (see the module docstring)."""

_EVERY_VEHICLE = ("ngsim", "highd", "levelx", "interaction", "commonroad")
"""Sources whose every vehicle is an agent of interest (no designated ego in the data)."""
_WAYMO = ("waymo-json", "waymo-tfrecord")


def _single(item: Any) -> bool:
    return isinstance(item, str) or (
        isinstance(item, int | np.integer) and not isinstance(item, bool)
    )


def _is_id_list(spec: Any) -> bool:
    return (
        isinstance(spec, Sequence | np.ndarray)
        and not isinstance(spec, str)
        and len(spec) > 0
        and all(_single(e) for e in spec)
    )


def _is_per_log(spec: Any) -> bool:
    return (
        isinstance(spec, Sequence)
        and not isinstance(spec, str)
        and len(spec) > 0
        and all(e is None or _is_id_list(e) or e in EGO_SELECTORS for e in spec)
        and not all(_single(e) for e in spec)
    )


def check_ego_spec(spec: Any, where: str = "ego") -> None:
    """ConfigError unless ``spec`` is one of the forms of the module docstring."""
    if spec is None or callable(spec) or (_single(spec) and not isinstance(spec, bool)):
        return
    if _is_id_list(spec) or _is_per_log(spec):
        return
    if isinstance(spec, Mapping) and spec:
        for key, value in spec.items():
            if not (isinstance(key, str | os.PathLike) or _single(key)):
                raise ConfigError(
                    f"field {where!r}: key {key!r} must be a log index, a file or a scenario id"
                )
            check_ego_spec(value, f"{where}[{key!r}]")
        return
    raise ConfigError(
        f"field {where!r}: got {spec!r}; use 'interest', 'moving', 'all', a vehicle id or column, "
        "a list of them, {log: ids} per log, a list with one entry per log, or a function "
        "log -> ids / [N] bool mask"
    )


def moving_mask(
    log: DrivingLog | str | os.PathLike[str], distance: float = MOVING_DISTANCE
) -> np.ndarray:
    """``[N]`` bool: the road user's box centre gets at least ``distance`` [m] from its first
    valid position (a parked car's jitter does not add up: the reach counts, not the path).
    ``log``: a :class:`DrivingLog` or a path."""
    log = as_log(log)
    valid = log.valid
    seen = valid.any(axis=0)
    first = np.argmax(valid, axis=0)
    columns = np.arange(log.num_vehicles)
    x0, y0 = log.x[first, columns], log.y[first, columns]
    reach = np.where(valid, np.hypot(log.x - x0, log.y - y0), 0.0).max(axis=0, initial=0.0)
    return seen & (reach >= distance)


def _ids_mask(log: DrivingLog, key: str) -> np.ndarray:
    wanted = {str(i) for i in log.metadata.get(key, None) or ()}
    return (
        np.isin(log.ids.astype(str), sorted(wanted)) if wanted else np.zeros(log.num_vehicles, bool)
    )


def interest_columns(log: DrivingLog | str | os.PathLike[str]) -> np.ndarray:
    """``[N]`` bool: the dataset's own agents of interest (before the vehicle and broken
    filters): WOMD's ``sdc`` and ``ego_candidates`` (tracks to predict), or its moving vehicles
    where the scenario names neither; Argoverse 2's ``focal_track``; every road user of the
    sources in ``_EVERY_VEHICLE``; else the log's default ego (column 0 without one).
    ``log``: a :class:`DrivingLog` or a path."""
    log = as_log(log)
    source = str(log.metadata.get("source", ""))
    mask = np.zeros(log.num_vehicles, bool)
    if source in _WAYMO:
        mask = _ids_mask(log, "ego_candidates")
        sdc = log.metadata.get("sdc")
        if sdc is not None:
            mask |= log.ids.astype(str) == str(sdc)
        return mask if mask.any() else moving_mask(log)
    if source == "argoverse2":
        focal = log.metadata.get("focal_track")
        if focal is not None:
            mask |= log.ids.astype(str) == str(focal)
        return mask if mask.any() else _ids_mask(log, "ego_candidates")
    if source in _EVERY_VEHICLE:
        return np.ones(log.num_vehicles, bool)
    mask[0 if log.ego is None else int(log.ego)] = True
    return mask


def _log_keys(log: DrivingLog, index: int) -> set[Any]:
    keys: set[Any] = {index}
    for name in ("path", "file", "scenario"):
        value = log.metadata.get(name)
        if value:
            keys.add(str(value))
            keys.add(Path(str(value)).name)
    return keys


def _spec_for(spec: Mapping[Any, Any], log: DrivingLog, index: int) -> tuple[bool, Any]:
    keys = _log_keys(log, index)
    for key, value in spec.items():
        name = os.fspath(key) if isinstance(key, os.PathLike) else key
        if name in keys or (isinstance(name, str) and Path(name).name in keys):
            return True, value
    return False, None


def check_keys_match(logs: Sequence[DrivingLog], spec: EgoSpec) -> None:
    """ConfigError for a key of a ``{log: spec}`` mapping that names none of ``logs``."""
    if not isinstance(spec, Mapping):
        return
    keys = [_log_keys(log, i) for i, log in enumerate(logs)]
    for key in spec:
        name = os.fspath(key) if isinstance(key, os.PathLike) else key
        if not any(name in k or (isinstance(name, str) and Path(name).name in k) for k in keys):
            sample = ", ".join(
                repr(Path(str(log.metadata.get("path", i))).name) for i, log in enumerate(logs[:4])
            )
            raise ConfigError(
                f"field 'ego': key {key!r} names none of the {len(logs)} logs (e.g. {sample}); "
                "use a log's index, its file or its scenario id"
            )


def ego_columns(
    log: DrivingLog | str | os.PathLike[str],
    spec: EgoSpec = None,
    *,
    index: int = 0,
    count: int = 1,
    include_broken: bool = False,
) -> list[int]:
    """The columns of ``log`` (a :class:`DrivingLog` or a path) that are egos under ``spec``
    (the module docstring's forms), in column order; ``index`` is the log's place among
    ``count`` logs (for per-log specs). ConfigError, naming the log, for an id it lacks or a
    per-log list of the wrong length."""
    log = as_log(log)
    source = str(log.metadata.get("path", log.metadata.get("source", f"log {index}")))
    if isinstance(spec, Mapping):
        found, value = _spec_for(spec, log, index)
        return ego_columns(log, value, index=index, include_broken=include_broken) if found else []
    if _is_per_log(spec):
        if len(spec) != count:
            raise ConfigError(
                f"field 'ego': a list of {len(spec)} per-log entries for {count} logs; give one "
                "entry per log (None for the log's default ego)"
            )
        return ego_columns(log, spec[index], index=index, include_broken=include_broken)
    if spec is None:
        return [0 if log.ego is None else int(log.ego)]
    if callable(spec):
        chosen = spec(log)
        if isinstance(chosen, np.ndarray) and chosen.dtype == bool:
            if chosen.shape != (log.num_vehicles,):
                raise ConfigError(
                    f"{source}: field 'ego': the predicate returned a mask of shape "
                    f"{chosen.shape}; expected [{log.num_vehicles}] (one per column)"
                )
            return [int(c) for c in np.flatnonzero(chosen)]
        if chosen is None:
            return []
        items = [chosen] if _single(chosen) else list(chosen)
        return sorted({_column(log, item, source) for item in items})
    if isinstance(spec, str) and spec in EGO_SELECTORS:
        if spec == "all":
            return list(range(log.num_vehicles))
        mask = interest_columns(log) if spec == "interest" else moving_mask(log)
        mask &= log.agent_type == "vehicle"
        if spec == "moving":
            mask &= ~_ids_mask(log, "static_agents")
        if not include_broken:
            mask &= ~_ids_mask(log, "broken_agents")
        return [int(c) for c in np.flatnonzero(mask)]
    items = [spec] if _single(spec) else list(spec)
    return [_column(log, item, source) for item in items]


def _column(log: DrivingLog, item: Any, source: str) -> int:
    try:
        return log.index_of(item)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def selection_summary(logs: Sequence[DrivingLog | str | os.PathLike[str]], spec: EgoSpec) -> str:
    """``"12 egos in 3 of 4 logs"`` (logs: :class:`DrivingLog` objects or paths): for
    messages."""
    logs = [as_log(log) for log in logs]
    counts = [len(ego_columns(log, spec, index=i, count=len(logs))) for i, log in enumerate(logs)]
    return f"{sum(counts)} egos in {sum(c > 0 for c in counts)} of {len(logs)} logs"
