"""IDM with acceleration persistence against IDM on held-out SUMO logs (issue 13).

``IDM + k * a_0.5`` where ``a_0.5`` is the ego's own mean acceleration over the last 0.5 s
(:class:`~emdp_drive.baselines.history.HistoryTracker`: the logged expert's past at the
takeover, the simulated ego's afterwards): drivers keep part of what they were doing. The
held-out logs and episodes are those of ``benchmarks/driving_comparison.py`` (SUMO seeds
200 + 10 seed and 201 + 10 seed, 100-step episodes from every 100th step).

    python benchmarks/idm_persistence.py            # k = 0.5, highway_calm and highway
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from emdp_drive.baselines import training as tr
from emdp_drive.baselines.history import ACCEL_SCALE, HistoryPolicy
from emdp_drive.baselines.recipe import ValidationScorer
from emdp_drive.baselines.reference import IDMPolicy


class _Persistent:
    """IDM plus ``gain`` times the last feature column (the 0.5 s mean acceleration)."""

    def __init__(self, idm: IDMPolicy, size: int, scale: float, gain: float) -> None:
        self.idm, self.size, self.scale, self.gain = idm, size, scale, gain

    def predict(self, observation: Any, deterministic: bool = True) -> tuple[np.ndarray, None]:
        base, _ = self.idm.predict(observation[:, : self.size])
        action = np.array(base, np.float32)
        accel = observation[:, self.size] * ACCEL_SCALE  # [m/s^2]
        action[:, 0] = np.clip(base[:, 0] + self.gain * accel / self.scale, -1.0, 1.0)
        return action, None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--families", nargs="*", default=["highway_calm", "highway"])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--gain", type=float, default=0.5)
    ns = parser.parse_args(argv)
    print(f"| family | seed | IDM ADE [m] | IDM + {ns.gain:g} a_0.5 ADE [m] | collisions |")
    print("|---|---|---:|---:|---|")
    for family in ns.families:
        for seed in range(ns.seeds):
            held, _ = tr.driving_logs(family, [200 + 10 * seed, 201 + 10 * seed], duration=50.0)
            task = {"kernel": tr.highway_kernel(held, 0.1)}
            names = sorted({e for log in held for e in tr.longest_present(log, 10**6, 20)})
            scorer = ValidationScorer(held, names, task, 100)
            idm = IDMPolicy(scorer.task)
            size = scorer.task.observation_config.size
            scale = float(scorer.task.kernel.action_scale[0])
            persistent = HistoryPolicy(_Persistent(idm, size, scale, ns.gain), lags=(0.5,))
            a, b = scorer(idm), scorer(persistent)
            print(
                f"| {family} | {seed} | {a['ade']:.3f} | {b['ade']:.3f} | "
                f"{a['collision_rate']:.3f} / {b['collision_rate']:.3f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
