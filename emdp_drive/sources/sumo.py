"""SUMO traffic as :class:`~emdp_drive.driving_log.DrivingLog`: the public face of the SUMO source.

The work is split by responsibility; this module re-exports the public names of

* :mod:`~emdp_drive.sources.sumo_fcd`: FCD parsing (:func:`read_fcd`), vehicle-type sizes
  (:func:`read_vtypes`, :data:`SUMO_VCLASS_SIZES`, :data:`SUMO_DEFAULT_TYPES`) and the
  conversion from SUMO's front bumper and compass angle to the project's box centre and heading;
* :mod:`~emdp_drive.sources.sumo_net`: network lanes (:func:`read_sumo_net`);
* :mod:`~emdp_drive.sources.sumo_run`: scenarios (:class:`SumoScenario`,
  :func:`list_scenarios`, :func:`resolve_scenario`), the binary (:func:`find_sumo_binary`) and
  recording by running it (:func:`record_sumo`).

Import from here (``from emdp_drive.sources.sumo import record_sumo, read_fcd``); the modules
behind it may move.
"""

from __future__ import annotations

from .sumo_fcd import (
    ANGLE_LIMIT,
    DEFAULT_VEHICLE_SIZE,
    SPEED_LIMIT,
    SUMO_DEFAULT_TYPES,
    SUMO_VCLASS_SIZES,
    read_fcd,
    read_vtypes,
)
from .sumo_net import COORDINATE_LIMIT, DEFAULT_LANE_WIDTH, read_sumo_net
from .sumo_run import (
    SumoScenario,
    find_sumo_binary,
    list_scenarios,
    record_sumo,
    resolve_scenario,
)

__all__ = [
    "ANGLE_LIMIT",
    "COORDINATE_LIMIT",
    "DEFAULT_LANE_WIDTH",
    "DEFAULT_VEHICLE_SIZE",
    "SPEED_LIMIT",
    "SUMO_DEFAULT_TYPES",
    "SUMO_VCLASS_SIZES",
    "SumoScenario",
    "find_sumo_binary",
    "list_scenarios",
    "read_fcd",
    "read_sumo_net",
    "read_vtypes",
    "record_sumo",
    "resolve_scenario",
]
