"""The small packaged log that ``gymnasium.make("emdp_drive/EgoReplay-v0")`` runs on bare.

``scenarios/default_log.npz`` is a short SUMO highway recording (the packaged ``highway``
scenario, recorded by :func:`emdp_drive.sources.sumo.record`); ``scripts/make_default_log.py``
regenerates it.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["DEFAULT_LOG"]

DEFAULT_LOG: str = str(Path(__file__).parent / "scenarios" / "default_log.npz")
"""Path of the packaged default log (a :meth:`~emdp_drive.driving_log.DrivingLog.save` ``.npz``)."""
