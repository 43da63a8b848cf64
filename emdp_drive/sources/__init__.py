"""Real traffic as :class:`~emdp_drive.driving_log.DrivingLog`: SUMO runs and FCD files,
highway-env runs, tabular (CSV / Parquet) logs, and public driving datasets.

The submodules import their simulators lazily, so ``import emdp_drive.sources`` works without
SUMO or highway-env installed:

* :mod:`emdp_drive.sources.sumo`: :func:`~emdp_drive.sources.sumo.read_fcd`,
  :func:`~emdp_drive.sources.sumo.record_sumo`, :func:`~emdp_drive.sources.sumo.read_sumo_net`.
* :mod:`emdp_drive.sources.highway_env`:
  :func:`~emdp_drive.sources.highway_env.record_highway_env`.
* :mod:`emdp_drive.sources.tabular`: :func:`~emdp_drive.sources.tabular.read_table`,
  :func:`~emdp_drive.sources.tabular.write_table`.
* datasets of recorded human driving: :mod:`~emdp_drive.sources.waymo` (Waymo Open Motion
  JSON), :mod:`~emdp_drive.sources.argoverse` (Argoverse 2), :mod:`~emdp_drive.sources.interaction`,
  :mod:`~emdp_drive.sources.levelx` (highD, inD, rounD, exiD), :mod:`~emdp_drive.sources.ngsim`,
  :mod:`~emdp_drive.sources.commonroad`.
* :mod:`emdp_drive.sources.detect`: :func:`~emdp_drive.sources.detect.load_log` (one log,
  a ``.npz`` or any format), :func:`~emdp_drive.sources.detect.read_any` and
  :func:`~emdp_drive.sources.detect.read_logs` load any of them by path, the format told by
  content.
* :mod:`emdp_drive.sources.summary`: :func:`~emdp_drive.sources.summary.summarize` (what
  ``emdp-drive info`` prints).
"""

from __future__ import annotations
