"""Regenerate ``emdp_drive/scenarios/default_log.npz``, the log ``gymnasium.make(
"emdp_drive/EgoReplay-v0")`` runs on when no ``log`` is given.

A short recording of the packaged ``highway`` SUMO scenario made by the project's own recorder
(:func:`emdp_drive.sources.sumo.record_sumo`), with the first seconds (traffic still entering)
cut, so it stays small (< 300 KB) and SUMO is not needed to use it.

    .venv/bin/python scripts/make_default_log.py

Needs the ``eclipse-sumo`` wheel (``pip install emdp_drive[sumo]``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from emdp_drive.default_log import DEFAULT_LOG
from emdp_drive.sources.sumo import record_sumo

SCENARIO = "highway"
SEED = 0
WARMUP = 10.0  # s: traffic fills the road first
DURATION = 35.0  # s kept: the ego ("ego") drives from 3 s to 46 s
LIMIT = 300_000  # bytes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=DEFAULT_LOG, help="where to write (default: the package)")
    args = parser.parse_args(argv)
    log = record_sumo(SCENARIO, duration=WARMUP + DURATION, seed=SEED)
    log = log.slice_steps(round(WARMUP / log.dt), log.num_steps)
    path = log.save(Path(args.out))
    size = path.stat().st_size
    print(f"wrote {path}: {log.num_steps} steps x {log.num_vehicles} vehicles, {size} bytes")
    if size > LIMIT:
        raise SystemExit(f"{path} is {size} bytes, over the {LIMIT} byte budget; shorten DURATION")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
