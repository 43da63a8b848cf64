"""Real human driving: the model `emdp-drive train` makes against BC, IDM and constant velocity
on held-out real scenarios, scored the way `emdp-drive eval --egos moving` scores them.

For each seed: the scenario files of ``--data`` are split by file (``--split``, e.g. 16 train /
4 validation / 4 held-out, shuffled with the seed), then

* **ppo**: :func:`emdp_drive.baselines.presets.train_on_logs` (what ``emdp-drive train
  --method ppo`` runs: the recipe measured for real data, checkpoints scored on the
  validation files, the best one saved with its task layout);
* **bc**: the same with ``method="bc"`` (``emdp-drive train --method bc``);
* **reference**: the IDM variant validation chose for PPO's residual, alone (what PPO starts
  from); **idm** (IDM's defaults, ``emdp-drive eval --policy idm``), **cv**: the references;
  **expert**: the logged expert tracked (a check of the replay, ~0);

and every model is scored on the held-out files, all on the bicycle PPO was saved with (lf = lr
= half the training files' median vehicle length, 0.6 rad), by
:func:`emdp_drive.evaluation.evaluate` with
``egos="moving"`` and ``terminate_on_collision=False`` (``emdp-drive eval --egos moving
--on-collision continue``): one closed-loop episode per moving vehicle over its whole
presence, others replayed; collisions are counted, not ended (an episode a collision ends has
fewer steps to drift over, so ending them would flatter the policies that collide). Outputs in ``--out``: ``comparison.json`` (the "runs"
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
from _files import atomic_write  # beside this script

from emdp_drive.baselines.presets import recipe_for, train_on_logs
from emdp_drive.baselines.recipe import FromFactory, ValidationScorer, idm_references
from emdp_drive.baselines.reference import ConstantVelocityPolicy
from emdp_drive.evaluation import evaluate
from emdp_drive.layout import load_policy
from emdp_drive.sources.collection import load_logs, log_files, split_files

METHODS = ("ppo", "reference", "bc", "idm", "cv", "expert")
METRICS = ("ade", "fde", "collision_rate", "off_road_rate")
AGREEMENT_WINDOW = 100
"""Steps per teacher-forced episode of the action agreement (pins every as many steps: every
state of a held-out ego's presence is visited once)."""


def splits(args: argparse.Namespace, files: list[Path], seed: int) -> list[tuple[list, list, list]]:
    """(train, validation, held-out) file lists of one seed: one split by ``--split``, or with
    ``--folds K`` the files shuffled by the seed into K folds, each held out once with the next
    fold as validation and the rest for training."""
    if not args.folds:
        return [tuple(split_files(files, [int(s) for s in args.split.split(",")], seed=seed))]
    k = int(args.folds)
    sizes = [len(files) // k + (i < len(files) % k) for i in range(k)]
    folds = split_files(files, sizes, seed=seed)
    out = []
    for f in range(k):
        held, val = folds[f], folds[(f + 1) % k]
        train = [p for g, fold in enumerate(folds) if g not in (f, (f + 1) % k) for p in fold]
        out.append((train, val, held))
    return out


def pooled(runs: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Every method's held-out metrics over several folds, weighted by episodes."""
    out = {}
    for method in METHODS:
        rows = [r["heldout"][method] for r in runs]
        weight = np.array([row["episodes"] for row in rows], np.float64)
        out[method] = {
            metric: float(np.average([row[metric] for row in rows], weights=weight))
            for metric in METRICS
        }
        if all("agreement" in row for row in rows):
            out[method]["agreement"] = float(
                np.average([row["agreement"] for row in rows], weights=weight)
            )
        out[method]["episodes"] = int(weight.sum())
    return out


def run_seed(args: argparse.Namespace, files: list[Path], seed: int) -> dict[str, Any]:
    """One training seed over its split(s): PPO and BC trained, everything scored held out."""
    folds = [run_split(args, seed, *split) for split in splits(args, files, seed)]
    if len(folds) == 1:
        return folds[0]
    return {
        "family": "womd",
        "seed": seed,
        "folds": folds,
        "heldout": pooled(folds),
        "heldout_episodes": int(sum(f["heldout_episodes"] for f in folds)),
        "ppo": {"selected_step": [f["ppo"]["selected_step"] for f in folds]},
        "ppo_reference": [f["ppo"].get("reference") for f in folds],
    }


def run_split(
    args: argparse.Namespace, seed: int, train_f: list, val_f: list, held_f: list
) -> dict[str, Any]:
    """One split and one training seed: train PPO and BC, score everything held out."""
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
        # the IDM variant under PPO's residual, alone (what PPO started from)
        models["reference"] = FromFactory(idm_references()[run["ppo"]["reference"]])
        run["heldout"] = {}
        # one simulator for all: the references run on the bicycle PPO was trained and saved
        # with (BC carries the same one in its layout)
        kernel = models["ppo"].task_layout.kernel
        for method in METHODS:
            options = {} if method in ("ppo", "bc") else {"kernel_params": kernel}
            report = evaluate(
                models[method], held, egos="moving", keep_rollouts=False,
                terminate_on_collision=False, **options,
            )  # fmt: skip
            run["heldout"][method] = report.totals()
            print(f"seed {seed} {method}: {run['heldout'][method]}", flush=True)
        for method, share in agreements(models, held).items():
            run["heldout"][method]["agreement"] = share
    run["heldout_episodes"] = run["heldout"]["idm"]["episodes"]
    return run


def agreements(models: dict[str, Any], held: list) -> dict[str, float]:
    """The share of the held-out moving egos' states on which each policy, fed the expert's
    state, takes the expert's action (within 0.1 of the inverse bicycle's, normalised): PPO,
    its reference, IDM and constant velocity in PPO's task; BC in its own (its layout). The
    expert's is 1 by construction and left out."""
    dt = held[0].dt
    out = {}
    ppo, bc = models["ppo"], models["bc"]
    scorer = ValidationScorer(held, "moving", ppo.task_layout.env_kwargs(dt), AGREEMENT_WINDOW)
    acting = {
        "ppo": ppo.model,
        "reference": models["reference"],
        "idm": FromFactory(idm_references()["idm"]),
        "cv": FromFactory(ConstantVelocityPolicy),
    }
    for method, policy in acting.items():
        out[method] = scorer.agreement(policy)
    bc_scorer = ValidationScorer(held, "moving", bc.task_layout.env_kwargs(dt), AGREEMENT_WINDOW)
    out["bc"] = bc_scorer.agreement(bc.model)
    return out


def markdown(report: dict[str, Any]) -> str:
    runs = report["runs"]
    args = report["args"]
    lines = [
        "# Real driving: PPO in the eMDP vs BC, IDM and constant velocity on held-out WOMD",
        "",
        f"Regenerate: `{report['command']}` ({report['seconds']:.0f} s on this machine, "
        f"{report['machine']['cpus']} cores). {len(runs)} seeds; "
        + (
            f"per seed the {report['files']} scenario files are shuffled with the seed into "
            f"{args['folds']} folds by file; each fold is held out once, the next one "
            "validates, the rest train (pooled over folds, weighted by episodes). "
            if args.get("folds")
            else f"per seed the {report['files']} scenario files are split by file "
            f"({args['split']} = train / validation / held-out), shuffled with the seed. "
        )
        + "PPO and BC "
        "are trained by what `emdp-drive train` runs (every moving vehicle of every training "
        "file an ego); every policy is scored as `emdp-drive eval --egos moving --on-collision "
        "continue` scores it: one closed-loop episode per moving vehicle of the held-out files "
        "over its whole presence, collisions counted but not ending the episode.",
        "",
        "Held-out metrics, mean ± std over seeds. ADE/FDE [m] against the logged expert; "
        "collision = the ego's box overlapped a replayed one; off road = a box corner more "
        "than 0.5 m outside every lane. No episode ends early (a collision is counted, not "
        "ended on), so every episode's length is the expert's and the termination rate is 0. "
        "Expert's action = the share of the held-out egos' states on which the policy, reset "
        "to the expert's state at every step, acts within 0.1 of the action (acceleration, "
        "steering, normalised) that reproduces the log.",
        "",
        "| policy | ADE [m] | FDE [m] | collision rate | off-road rate | expert's action |",
        "|---|---|---|---|---|---|",
    ]
    for method in METHODS:
        cells = []
        for metric in (*METRICS, "agreement"):
            if any(metric not in r["heldout"][method] for r in runs):
                cells.append("n/a")
                continue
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
    if args.get("folds"):
        folds = [f for r in runs for f in r["folds"]]
        fold_wins = {
            o: sum(f["heldout"]["ppo"]["ade"] < f["heldout"][o]["ade"] for f in folds)
            for o in ("idm", "bc", "cv")
        }
        picked = sorted({str(f["ppo"].get("reference")) for f in folds})
        lines += [
            "",
            f"Per fold and seed ({len(folds)}): ppo's held-out ADE below IDM / BC / CV in "
            f"{fold_wins['idm']} / {fold_wins['bc']} / {fold_wins['cv']}; the validation "
            f"picked the residual's reference among {picked}.",
        ]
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
    parser.add_argument(
        "--folds",
        type=int,
        default=None,
        help="K-fold by file instead of one split per seed (each file held out once)",
    )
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
        "files": len(files),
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
