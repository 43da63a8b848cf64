"""PPO variants on one driving family: what each does to its own objective and to the metric
(issue 13; the table in ``docs/training.md``).

One run trains :func:`~emdp_drive.baselines.recipe.train_driving_ppo` with the recipe's
defaults changed by a named variant (or ``--recipe`` JSON) on 2 training logs (SUMO seeds
100, 101 + 10 seed; every vehicle present for 4 s is an ego) and prints, at the start and at
every checkpoint:

* ``val``: closed-loop ADE [m] on the validation log (SUMO seed 300 + seed; 100-step
  episodes from every 100th step), what the recipe selects on;
* ``train100``: the same on the training logs;
* ``det20`` / ``ade20``: the deterministic policy's return and ADE on 20-step episodes of the
  training logs (the recipe's training windows), i.e. PPO's own objective without noise;
* ``stoch20``: the same return with the exploration noise on (the objective PPO climbs).

    python benchmarks/driving_variants.py --variant start-history-gated
    python benchmarks/driving_variants.py --variant twins --bias 0.1   # IDM + 0.3 m/s^2
    python benchmarks/driving_variants.py --recipe '{"repeat": 5, "window": 100}'
    python benchmarks/driving_variants.py --variant start-history-gated --steps 200000 \
        --checkpoints 5 --family highway --seed 1 --heldout
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from _files import atomic_write  # beside this script

from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.recipe import (
    DrivingRecipe,
    ValidationScorer,
    train_driving_ppo,
)
from emdp_drive.baselines.reference import IDMPolicy

LOW_NOISE = {"log_std": (-3.5, -5.5)}
START = {"history": (0.5, 1.0, 2.0), "history_mode": "start"}
OLD: dict[str, Any] = {
    "log_std": -2.5,
    "history": None,
    "scale": 1.0,
    "twins": False,
    "features": None,
    "action_bias": True,
    "net_arch": (64, 64),
}
"""The recipe's defaults before issue 13's last round (a (64, 64) MLP on the whole observation)."""
_OLD_VARIANTS: dict[str, dict[str, Any]] = {
    "old-default": {},
    "repeat5": {"repeat": 5},
    "repeat5-history": {"repeat": 5, "history": (0.5, 1.0, 2.0)},
    "history": {"history": (0.5, 1.0, 2.0)},
    "repeat5-gsde": {"repeat": 5, "use_sde": True, "sde_sample_freq": 4},
    "repeat5-window100": {"repeat": 5, "window": 100},
    "repeat5-window100-history": {"repeat": 5, "window": 100, "history": (0.5, 1.0, 2.0)},
    "plain": {"residual": False},
    "plain-repeat5-window100": {"residual": False, "repeat": 5, "window": 100},
    "twins": {"twins": True},
    "steer-quiet": {"log_std": (-2.5, -5.0)},
    "steer-quiet-twins": {"log_std": (-2.5, -5.0), "twins": True},
    "small-residual": {"scale": 0.1, "log_std": (-1.2, -3.0), "twins": True},
    "linear-256": {
        "scale": 0.1,
        "log_std": (-1.2, -3.0),
        "twins": True,
        "net_arch": (),
        "features": (
            "speed",
            "lead_gap",
            "lead_closing",
            "lead_present",
            "inverse_ttc",
            "lane_offset",
            "lane_heading",
        ),
        "history": (0.5, 1.0, 2.0),
        "num_envs": 256,
        "n_steps": 32,
        "steps": 200_000,
    },
    "quiet-twins-history": {**LOW_NOISE, "twins": True, "history": (0.5, 1.0, 2.0)},
    "quiet-twins-history-window100": {
        **LOW_NOISE,
        "twins": True,
        "history": (0.5, 1.0, 2.0),
        "window": 100,
        "gamma": 0.99,
    },
    "quiet-antithetic-start-window100": {
        **LOW_NOISE,
        **START,
        "twins": True,
        "antithetic": True,
        "window": 100,
    },
    "start-history": {**LOW_NOISE, **START, "twins": True},
    "start-history-gated": {**LOW_NOISE, **START, "twins": True, "horizon": 2.0},
    "plain-quiet-twins": {"residual": False, "log_std": (-3.0, -5.0), "twins": True},
}
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},  # the recipe as shipped: a linear residual on the history alone
    "default-with-bias": {"action_bias": True},
    "default-with-steering": {"scale": 1.0},
    "default-no-twins": {"twins": False},
    **{name: {**OLD, **changes} for name, changes in _OLD_VARIANTS.items()},
}
"""Recipe changes by name (each one row of the tables in docs/training.md); all but the
``default*`` ones start from the old defaults (:data:`OLD`)."""


class _Biased(IDMPolicy):
    bias = 0.0

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic=True
    ) -> tuple[np.ndarray, None]:
        action, _ = super().predict(observation)
        action = np.array(action, np.float32)
        action[..., 0] = np.clip(action[..., 0] + self.bias, -1.0, 1.0)
        return action, None


def main(argv: list[str] | None = None) -> int:
    import torch

    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--variant", default="default", choices=sorted(VARIANTS))
    parser.add_argument("--recipe", help="JSON of DrivingRecipe changes (after the variant's)")
    parser.add_argument("--family", default="highway_calm")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=300_000, help="PPO steps (decisions)")
    parser.add_argument("--checkpoints", type=int, default=6)
    parser.add_argument("--bias", type=float, default=0.0, help="added to IDM's acceleration")
    parser.add_argument(
        "--heldout",
        action="store_true",
        help="also score IDM, the selected and the last policy on 2 held-out logs",
    )
    parser.add_argument("--json", help="write the curve here")
    ns = parser.parse_args(argv)
    changes: dict[str, Any] = {"steps": ns.steps, "checkpoints": ns.checkpoints}
    changes.update(VARIANTS[ns.variant])
    if ns.recipe:
        extra = json.loads(ns.recipe)
        changes.update({k: tuple(v) if isinstance(v, list) else v for k, v in extra.items()})
    recipe = replace(DrivingRecipe(), **changes)
    seed = ns.seed
    train, source = tr.driving_logs(ns.family, [100 + 10 * seed, 101 + 10 * seed], duration=50.0)
    val, _ = tr.driving_logs(ns.family, [300 + seed], duration=50.0)
    task = {"kernel": tr.highway_kernel(train, 0.5 if ns.family == "grid" else 0.1)}
    egos = sorted({e for log in train for e in tr.longest_present(log, 10**6, 40)})
    everyone = sorted({e for log in val for e in tr.longest_present(log, 10**6, 20)})
    scorers = {
        "val": ValidationScorer(val, everyone, task, 100),
        "train100": ValidationScorer(train, egos, task, 100),
        "train20": ValidationScorer(train, egos, task, 20),
    }
    rows: list[dict[str, float]] = []

    def score(policy: Any) -> dict[str, float]:
        short = scorers["train20"]
        state = torch.get_rng_state()  # the noisy rollout must not shift training's stream
        noisy = ev.run_episodes_batched(
            policy, short.task, short.pins, max_steps=20, deterministic=False
        )
        torch.set_rng_state(state)
        row = {
            "val": scorers["val"](policy)["ade"],
            "train100": scorers["train100"](policy)["ade"],
            "det20": short(policy)["return"],
            "ade20": short(policy)["ade"],
            "stoch20": ev.summarise(noisy)["return"],
        }
        rows.append(row)
        print("  " + "  ".join(f"{k} {v:.3f}" for k, v in row.items()), flush=True)
        return {"ade": row["val"]}

    reference = None
    if ns.bias:
        reference = type("BiasedIDM", (_Biased,), {"bias": ns.bias})
    print(f"{ns.family} seed {seed} ({source}), variant {ns.variant}: {changes}")
    started = time.perf_counter()
    trained = train_driving_ppo(
        train,
        score,  # type: ignore[arg-type]
        ego=egos,
        task_kwargs=task,
        recipe=recipe,
        seed=seed,
        reference=reference,
    )
    seconds = time.perf_counter() - started
    print(f"selected step {trained.selected_step}; {seconds:.0f} s")
    heldout: dict[str, dict[str, float]] = {}
    if ns.heldout:
        held, _ = tr.driving_logs(ns.family, [200 + 10 * seed, 201 + 10 * seed], duration=50.0)
        names = sorted({e for log in held for e in tr.longest_present(log, 10**6, 20)})
        scorer = ValidationScorer(held, names, task, 100)
        for name, policy in (
            ("idm", IDMPolicy(scorer.task)),
            ("selected", trained.policy),
            ("last", trained.last),
        ):
            heldout[name] = scorer(policy)
        print(
            "held-out ADE [m] / collision rate: "
            + "  ".join(
                f"{k} {v['ade']:.3f} / {v['collision_rate']:.3f}" for k, v in heldout.items()
            )
        )
    if ns.json:
        report = {
            "variant": ns.variant,
            "changes": {k: list(v) if isinstance(v, tuple) else v for k, v in changes.items()},
            "bias": ns.bias,
            "family": ns.family,
            "seed": seed,
            "steps": [s for s, _ in trained.curve],
            "rows": rows,
            "selected_step": trained.selected_step,
            "seconds": seconds,
            "heldout": heldout,
        }
        atomic_write(Path(ns.json), lambda tmp: tmp.write_text(json.dumps(report, indent=1)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
