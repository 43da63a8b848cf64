"""Real human driving: the model `emdp-drive train` makes against BC, IDM and constant velocity
on held-out real scenarios, scored the way `emdp-drive eval --egos moving` scores them.

For each seed: the scenario files of ``--data`` are split by file (``--split``, e.g. 16 train /
4 validation / 4 held-out, shuffled with the seed), then

* **ppo**: :func:`emdp_drive.baselines.presets.train_on_logs` (what ``emdp-drive train
  --method ppo`` runs: the recipe measured for real data, checkpoints scored on the
  validation files, the best one saved with its task layout);
* **bc**: the same with ``method="bc"`` (``emdp-drive train --method bc``);
* **idm**, **cv**: the references; **expert**: the logged expert tracked (a check of the
  replay, ~0);

and every model is scored on the held-out files by :func:`emdp_drive.evaluation.evaluate` with
``egos="moving"``: one closed-loop episode per moving vehicle over its whole presence, others
replayed, collisions ending the episode. Outputs in ``--out``: ``comparison.json`` (the "runs"
layout of ``docs/results/driving/``, family ``"womd"``) and ``comparison.md``.

    python benchmarks/real_comparison.py --data ../shared/data/womd        # docs/results/real
    python benchmarks/real_comparison.py --data ../shared/data/womd --seeds 1 --steps 20000
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from emdp_drive._atomic import atomic_write
from emdp_drive.baselines.presets import recipe_for, train_on_logs
from emdp_drive.evaluation import evaluate
from emdp_drive.layout import load_policy
from emdp_drive.sources.collection import load_logs, log_files, split_files

METHODS = ("ppo", "bc", "idm", "cv", "expert")
METRICS = ("ade", "fde", "collision_rate", "off_road_rate")


def run_seed(args: argparse.Namespace, files: list[Path], seed: int) -> dict[str, Any]:
    """One split and one training seed: train PPO and BC, score everything held out."""
    sizes = [int(s) for s in args.split.split(",")]
    train_f, val_f, held_f = split_files(files, sizes, seed=seed)
    train, validation, held = load_logs(train_f), load_logs(val_f), load_logs(held_f)
    run: dict[str, Any] = {
        "family": "womd",
        "seed": seed,
        "source": f"{args.data} (Waymo Open Motion, JSON layout)",
        "train_files": [p.name for p in train_f],
        "validation_files": [p.name for p in val_f],
        "heldout_files": [p.name for p in held_f],
    }
    models: dict[str, Any] = {"idm": "idm", "cv": "constant-velocity", "expert": "expert"}
    with tempfile.TemporaryDirectory() as folder:
        for method, suffix in (("ppo", ".zip"), ("bc", ".pt")):
            started = time.perf_counter()
            path, facts = train_on_logs(
                train,
                validation,
                Path(folder) / f"{method}{suffix}",
                method=method,
                seed=seed,
                steps=args.steps,
                egos="moving",
            )
            run[method] = {**facts, "seconds": time.perf_counter() - started}
            models[method] = load_policy(path)
        run["heldout"] = {}
        for method in METHODS:
            report = evaluate(models[method], held, egos="moving", keep_rollouts=False)
            run["heldout"][method] = report.totals()
            print(f"seed {seed} {method}: {run['heldout'][method]}", flush=True)
    run["heldout_episodes"] = run["heldout"]["idm"]["episodes"]
    return run


def markdown(report: dict[str, Any]) -> str:
    runs = report["runs"]
    args = report["args"]
    lines = [
        "# Real driving: PPO in the eMDP vs BC, IDM and constant velocity on held-out WOMD",
        "",
        f"Regenerate: `{report['command']}` ({report['seconds']:.0f} s on this machine, "
        f"{report['machine']['cpus']} cores). {len(runs)} seeds; per seed the "
        f"{sum(int(s) for s in args['split'].split(','))} scenario files are split by file "
        f"({args['split']} = train / validation / held-out), shuffled with the seed. PPO and BC "
        "are trained by what `emdp-drive train` runs (every moving vehicle of every training "
        "file an ego); every policy is scored as `emdp-drive eval --egos moving` scores it: "
        "one closed-loop episode per moving vehicle of the held-out files over its whole "
        "presence, collisions ending the episode.",
        "",
        "Held-out metrics, mean ± std over seeds. ADE/FDE [m] against the logged expert; "
        "collision = the ego's box overlapped a replayed one; off road = a box corner more "
        "than 0.5 m outside every lane.",
        "",
        "| policy | ADE [m] | FDE [m] | collision rate | off-road rate |",
        "|---|---|---|---|---|",
    ]
    for method in METHODS:
        cells = []
        for metric in METRICS:
            values = np.array([r["heldout"][method][metric] for r in runs], np.float64)
            cells.append(f"{values.mean():.3f} ± {values.std():.3f}")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    lines += ["", "Per seed (held-out ADE [m] / collision rate; episodes):", ""]
    lines += ["| seed | ppo | bc | idm | cv | episodes | PPO's selected step |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in runs:
        h = r["heldout"]
        cells = [f"{h[m]['ade']:.3f} / {h[m]['collision_rate']:.3f}" for m in ("ppo", "bc", "idm", "cv")]  # fmt: skip
        lines.append(
            f"| {r['seed']} | " + " | ".join(cells) + f" | {r['heldout_episodes']} | "
            f"{r['ppo']['selected_step']} |"
        )
    wins = {
        other: sum(r["heldout"]["ppo"]["ade"] < r["heldout"][other]["ade"] for r in runs)
        for other in ("idm", "bc", "cv")
    }
    safe = sum(
        r["heldout"]["ppo"]["collision_rate"] <= r["heldout"]["idm"]["collision_rate"] + 0.005
        for r in runs
    )
    lines += [
        "",
        f"Held-out ADE of ppo below IDM / BC / CV in how many seeds: {wins['idm']}/{len(runs)} / "
        f"{wins['bc']}/{len(runs)} / {wins['cv']}/{len(runs)}; collision rate at most IDM's + "
        f"0.005 in {safe}/{len(runs)}.",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", required=True, help="a folder (or glob) of real scenarios")
    parser.add_argument("--split", default="16,4,4", help="train,validation,held-out file counts")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=None, help="PPO timesteps (the recipe's)")
    parser.add_argument("--out", default="docs/results/real")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    files = log_files(args.data)
    started = time.perf_counter()
    load_start = os.getloadavg()[0]
    runs = [run_seed(args, files, seed) for seed in range(args.seeds)]
    recipe, task_kwargs = recipe_for(load_logs(files[:1]), steps=args.steps)
    report = {
        "args": vars(args),
        "recipe": {k: v for k, v in vars(recipe).items()},
        "task": {k: repr(v) for k, v in task_kwargs.items()},
        "runs": runs,
        "seconds": time.perf_counter() - started,
        "command": "python benchmarks/real_comparison.py "
        + " ".join(f"--{k} {v}" for k, v in vars(args).items() if v is not None),
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average": [load_start, os.getloadavg()[0]],
        },
    }
    out = Path(args.out)
    atomic_write(
        out / "comparison.json",
        lambda tmp: tmp.write_text(json.dumps(report, indent=1, default=repr)),
    )
    atomic_write(out / "comparison.md", lambda tmp: tmp.write_text(markdown(report)))
    print(markdown(report))


if __name__ == "__main__":
    main()
