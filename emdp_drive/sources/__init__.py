"""Real traffic as :class:`~emdp_drive.log_replay.DrivingLog`: SUMO runs and FCD files,
highway-env runs, and tabular (CSV / Parquet) logs from elsewhere.

The submodules import their simulators lazily, so ``import emdp_drive.sources`` works without
SUMO or highway-env installed:

* :mod:`emdp_drive.sources.sumo`: :func:`~emdp_drive.sources.sumo.read_fcd`,
  :func:`~emdp_drive.sources.sumo.record_sumo`, :func:`~emdp_drive.sources.sumo.read_sumo_net`.
* :mod:`emdp_drive.sources.highway_env`:
  :func:`~emdp_drive.sources.highway_env.record_highway_env`.
* :mod:`emdp_drive.sources.tabular`: :func:`~emdp_drive.sources.tabular.read_table`,
  :func:`~emdp_drive.sources.tabular.write_table`.
* :mod:`emdp_drive.sources.summary`: :func:`~emdp_drive.sources.summary.summarize` (what
  ``emdp-drive info`` prints).
"""

from __future__ import annotations
