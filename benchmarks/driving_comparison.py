"""Driving on held-out logs: PPO in the eMDP against BC, constant velocity and IDM (issue 13).

For each scenario family (SUMO scenarios shipped in ``emdp_drive/scenarios/``) and seed:

* record training logs, one validation log and held-out logs, each from its own SUMO seed;
* every vehicle present for at least 4 s of a training log is an ego (its demonstration);
* train **PPO in the eMDP** by the recipe's defaults (``DrivingRecipe``): a linear residual
  on the acceleration of a reference that reads the ego's own recent motion, zero at the start
  and without an output bias, so it starts exactly at the reference: IDM, or BC where BC has
  the lower validation ADE (``choose_reference``); 64 envs in twin pairs (common random
  numbers), 20-step windows, reward normalisation; its checkpoints are
  scored on the validation log and the best one is kept (``ppo``; the step it came from is
  reported, 0 = IDM itself), the last one is reported too (``ppo-last``);
* the same with γ annealed from 0 to 0.95 over the first 80 % of training (Sec. 4,
  ``ppo-gamma``);
* **BC** on the inverse-kernel labels of the same demonstrations;
* the references: constant velocity (``cv``) and IDM with lane keeping (``idm``);

then evaluate every policy closed loop on the held-out logs: 100-step episodes from every
100th step of every vehicle's presence, all stepped at once (``run_episodes_batched``).
Outputs in ``--out``: ``comparison.md`` (tables), ``comparison.json`` (every number),
``comparison.png`` (held-out ADE per family).

    python benchmarks/driving_comparison.py                     # full: docs/results/driving
    python benchmarks/driving_comparison.py --quick             # one family, one seed, small
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from _files import atomic_write  # beside this script

from emdp_drive.baselines import reference
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs
from emdp_drive.baselines.recipe import (
    DrivingRecipe,
    ValidationScorer,
    choose_reference,
    train_driving_ppo,
)

METHODS = ("ppo", "ppo-last", "ppo-gamma", "bc", "idm", "cv")
STEERING = {"highway_calm": 0.1, "highway": 0.1, "onramp": 0.1, "grid": 0.5, "stop_and_go": 0.1}
"""Steering range [rad] of the agent's bicycle per family (urban turns need more)."""
WARMUP = {"stop_and_go": 60.0}
"""SUMO seconds cut from the start of each log per family (default 10 s): the stop-and-go
queues take a minute to form."""


@dataclass(frozen=True)
class Args:
    """Settings of one comparison run."""

    families: tuple[str, ...] = ("highway_calm", "highway", "onramp", "grid", "stop_and_go")
    """SUMO scenario families (see ``scripts/make_scenarios.py`` for their driver noise)."""
    seeds: int = 3
    """Seeds first_seed, first_seed + 1, ...: each draws its own SUMO logs and its own PPO/BC
    initialisation."""
    first_seed: int = 0
    """The first seed (3 checks seeds the committed run never used)."""
    out: str = "docs/results/driving"
    """Output folder."""
    train_logs: int = 2
    """Training logs per seed (every vehicle of each is a demonstration)."""
    heldout_logs: int = 2
    """Held-out logs per seed."""
    duration: float = 50.0
    """Seconds of each log after SUMO's 10 s warm-up."""
    ppo_steps: int = 200_000
    """PPO timesteps per run."""
    checkpoints: int = 5
    """Validation evaluations along PPO's training (plus the start)."""
    num_envs: int = 64
    """Parallel envs of PPO."""
    window: int = 20
    """PPO's training episodes are windows of this many steps."""
    eval_window: int = 100
    """Evaluation episodes: this many steps from every ``eval_window``-th step."""
    bc_epochs: int = 30
    """BC epochs."""
    learning_rate: float | None = None
    """PPO's learning rate (None: ``DrivingRecipe``'s default, 3e-4)."""
    quick: bool = False
    """CI size."""

    @classmethod
    def quick_mode(cls, **changes: Any) -> Args:
        base = cls(
            families=("highway_calm",),
            seeds=1,
            out="out/driving-quick",
            train_logs=1,
            heldout_logs=1,
            duration=30.0,
            ppo_steps=20_000,
            checkpoints=2,
            num_envs=16,
            bc_epochs=5,
            quick=True,
        )
        return replace(base, **changes)


def run_family(args: Args, family: str, seed: int) -> dict[str, Any]:
    train_seeds = [100 + 10 * seed + k for k in range(args.train_logs)]
    held_seeds = [200 + 10 * seed + k for k in range(args.heldout_logs)]
    warmup = WARMUP.get(family, 10.0)
    train_logs, source = tr.driving_logs(family, train_seeds, args.duration, warmup)
    val_logs, _ = tr.driving_logs(family, [300 + seed], args.duration, warmup)
    held_logs, _ = tr.driving_logs(family, held_seeds, args.duration, warmup)
    task_kwargs = {"kernel": tr.highway_kernel(train_logs, STEERING.get(family, 0.1))}
    min_steps = 2 * args.window

    def per_log(logs: list, steps: int) -> list[list[str]]:
        """The ids present for at least ``steps`` steps in any of ``logs``, each log's list
        holding those of them it has (the logs of a family differ in their vehicles)."""
        ids = sorted({e for log in logs for e in tr.longest_present(log, 10**6, steps)})
        return [[e for e in ids if e in set(log.ids.tolist())] for log in logs]

    egos = per_log(train_logs, min_steps)

    def everyone(logs: list) -> list[list[str]]:
        return per_log(logs, 20)

    validate = ValidationScorer(val_logs, everyone(val_logs), task_kwargs, args.eval_window)
    heldout = ValidationScorer(held_logs, everyone(held_logs), task_kwargs, args.eval_window)
    demo_env = tr.driving_env(train_logs, seed=seed, ego=egos, **task_kwargs)
    idm = reference.IDMPolicy(demo_env)
    policies: dict[str, Any] = {
        "cv": reference.ConstantVelocityPolicy(demo_env),
        "idm": idm,
    }
    started = time.perf_counter()
    observations, actions = expert_pairs(demo_env)
    bc = BehaviourCloning.for_env(demo_env, BCConfig(epochs=args.bc_epochs, seed=seed))
    bc.fit(observations, actions)
    bc_seconds = time.perf_counter() - started
    policies["bc"] = bc
    recipe = DrivingRecipe(
        **({} if args.learning_rate is None else {"learning_rate": args.learning_rate}),
        steps=args.ppo_steps,
        num_envs=args.num_envs,
        window=args.window,
        checkpoints=args.checkpoints,
        eval_window=args.eval_window,
    )
    details = {}
    # the residual starts from the better of IDM and BC on the validation log
    start_name, start, start_scores = choose_reference(
        validate, {"idm": reference.IDMPolicy, "bc": lambda task: bc}
    )
    for name, variant in (("ppo", recipe), ("ppo-gamma", replace(recipe, anneal_gamma=True))):
        trained = train_driving_ppo(
            train_logs,
            validate,
            ego=egos,
            task_kwargs=task_kwargs,
            recipe=variant,
            seed=seed,
            reference=start,
        )
        policies[name] = trained.policy
        if name == "ppo":
            policies["ppo-last"] = trained.last
        details[name] = {
            "validation_curve": trained.curve,
            "selected_step": trained.selected_step,
            "seconds": trained.seconds,
        }
    return {
        "family": family,
        "seed": seed,
        "source": source,
        "train_seeds": train_seeds,
        "validation_seed": 300 + seed,
        "heldout_seeds": held_seeds,
        "demonstrations": len(set().union(*egos)),  # the distinct ego ids
        "bc_pairs": len(actions),
        "bc_seconds": bc_seconds,
        "ppo_reference": start_name,
        "reference_validation_ade": start_scores,
        "ppo": details["ppo"],
        "ppo_gamma": details["ppo-gamma"],
        "heldout_episodes": len(heldout.pins),
        "heldout": {
            name: {**heldout(policy), "agreement": heldout.agreement(policy)}
            for name, policy in policies.items()
        },
    }


def _load(report: dict[str, Any]) -> str:
    load = report["machine"].get("load_average")
    return (
        ""
        if not load
        else f", 1-min load average {load[0]:.1f} at the start, {load[1]:.1f} at the end"
    )


def _fmt(values: list[float], digits: int = 2) -> str:
    array = np.asarray(values, np.float64)
    return f"{array.mean():.{digits}f} ± {array.std():.{digits}f}"


def _cell(stats: list[dict[str, Any]], key: str, digits: int) -> str:
    """mean ± std of ``key`` over seeds, or "n/a" where a run lacks it (older reports)."""
    if not all(key in s for s in stats):
        return "n/a"
    return _fmt([s[key] for s in stats], digits)


def markdown(report: dict[str, Any]) -> str:
    args = report["args"]
    lines = [
        "# Driving: PPO in the eMDP vs BC, constant velocity and IDM on held-out logs",
        "",
        f"Regenerate: `{report['command']}` ({report['seconds']:.0f} s on this machine, "
        f"{report['machine']['cpus']} cores{_load(report)}). {args['seeds']} seeds per family; per seed "
        f"{args['train_logs']} training logs, 1 validation log, {args['heldout_logs']} held-out "
        f"logs of {args['duration']:g} s, each its own SUMO seed. PPO: {args['ppo_steps']} steps, "
        f"{args['num_envs']} envs, a residual on IDM or on BC (whichever is better on the "
        "validation log), checkpoint chosen on the validation log.",
        "",
        "Held-out closed-loop metrics, mean ± std over seeds. ADE/FDE [m] against the logged "
        "expert over 100-step episodes; collision = the ego's box overlapped a replayed one; "
        "episodes are not ended by a collision here, so their length is the expert's; "
        "expert's action = the share of the held-out expert's states on which the policy's "
        "action (acceleration, steering, normalised) is within 0.1 of the one that reproduces "
        "the log (the ego reset to the expert's state at every step).",
        "",
    ]
    families = sorted({run["family"] for run in report["runs"]}, key=args["families"].index)
    for family in families:
        runs = [r for r in report["runs"] if r["family"] == family]
        lines += [
            f"## {family}",
            "",
            f"{runs[0]['demonstrations']} demonstrations (seed 0), "
            f"{runs[0]['heldout_episodes']} held-out episodes per seed; PPO's residual starts "
            f"from {[r.get('ppo_reference', 'idm') for r in runs]} (the better of IDM and BC "
            f"on the validation log); checkpoints chosen at steps "
            f"{[r['ppo']['selected_step'] for r in runs]} (0 = the start itself).",
            "",
            "| policy | ADE [m] | FDE [m] | collision rate | divergence rate | episode length "
            "(expert's) | terminated | expert's action |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for method in METHODS:
            stats = [r["heldout"][method] for r in runs]
            lines.append(
                f"| {method} | {_fmt([s['ade'] for s in stats])} | "
                f"{_fmt([s['fde'] for s in stats])} | "
                f"{_fmt([s['collision_rate'] for s in stats], 3)} | "
                f"{_fmt([s['divergence_rate'] for s in stats], 3)} | "
                f"{_cell(stats, 'length', 1)} ({_cell(stats, 'expert_length', 1)}) | "
                f"{_cell(stats, 'termination_rate', 2)} | {_cell(stats, 'agreement', 2)} |"
            )

        def wins(method: str, other: str, runs: list = runs) -> str:
            count = sum(r["heldout"][method]["ade"] < r["heldout"][other]["ade"] for r in runs)
            return f"{count}/{len(runs)}"

        def safer(method: str, other: str, runs: list = runs) -> str:
            count = sum(
                r["heldout"][method]["collision_rate"] <= r["heldout"][other]["collision_rate"]
                for r in runs
            )
            return f"{count}/{len(runs)}"

        lines += [
            "",
            f"Held-out collision rate at or below CV's / IDM's in how many seeds: ppo "
            f"{safer('ppo', 'cv')} / {safer('ppo', 'idm')}; ppo-gamma {safer('ppo-gamma', 'cv')} "
            f"/ {safer('ppo-gamma', 'idm')}.",
            "",
            f"Held-out ADE below BC / CV / IDM in how many seeds: ppo (validation-selected) "
            f"{wins('ppo', 'bc')} / {wins('ppo', 'cv')} / {wins('ppo', 'idm')}; ppo-last "
            f"{wins('ppo-last', 'bc')} / {wins('ppo-last', 'cv')} / {wins('ppo-last', 'idm')}; "
            f"ppo-gamma {wins('ppo-gamma', 'bc')} / {wins('ppo-gamma', 'cv')} / "
            f"{wins('ppo-gamma', 'idm')}.",
            "",
        ]
    return "\n".join(lines)


def plot(report: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    families = [
        f for f in report["args"]["families"] if any(r["family"] == f for r in report["runs"])
    ]
    fig, ax = plt.subplots(figsize=(2.2 + 2.2 * len(families), 3.6))
    width = 0.8 / len(METHODS)
    for m, method in enumerate(METHODS):
        means, stds = [], []
        for family in families:
            values = [r["heldout"][method]["ade"] for r in report["runs"] if r["family"] == family]
            means.append(np.mean(values))
            stds.append(np.std(values))
        x = np.arange(len(families)) + (m - (len(METHODS) - 1) / 2) * width
        ax.bar(x, means, width, yerr=stds, label=method, capsize=2)
    ax.set_xticks(np.arange(len(families)), families)
    ax.set_ylabel("held-out ADE [m] (lower is better)")
    ax.legend(fontsize=7, ncol=3)
    ax.set_title("Driving on held-out SUMO logs (mean ± std over seeds)")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)


def parse(argv: list[str] | None) -> Args:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="one family, one seed, small")
    parser.add_argument("--families", nargs="*", help=f"families (default {Args.families})")
    parser.add_argument("--seeds", type=int, help="number of seeds")
    parser.add_argument("--first-seed", type=int, help="the first seed (default 0)")
    parser.add_argument("--ppo-steps", type=int, help="PPO steps per run")
    parser.add_argument("--out", help="output folder")
    parser.add_argument("--learning-rate", type=float, help="PPO's (default: the recipe's)")
    ns = parser.parse_args(argv)
    changes = {
        key: value
        for key, value in (
            ("families", tuple(ns.families) if ns.families else None),
            ("seeds", ns.seeds),
            ("first_seed", ns.first_seed),
            ("ppo_steps", ns.ppo_steps),
            ("out", ns.out),
            ("learning_rate", ns.learning_rate),
        )
        if value is not None
    }
    return Args.quick_mode(**changes) if ns.quick else replace(Args(), **changes)


def main(argv: list[str] | None = None) -> int:
    import torch

    torch.set_num_threads(1)
    args = parse(argv)
    unknown = [f for f in args.families if f not in STEERING]
    if unknown:
        raise SystemExit(f"unknown families {unknown}; choose from {sorted(STEERING)}")
    started = time.perf_counter()
    load_start = os.getloadavg()[0]
    runs = []
    for family in args.families:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            t0 = time.perf_counter()
            run = run_family(args, family, seed)
            runs.append(run)
            cells = "  ".join(f"{m} {run['heldout'][m]['ade']:.2f}" for m in METHODS)
            print(
                f"{family:<13} seed {seed}: ADE {cells}  ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    flags = " ".join(sys.argv[1:]) if argv is None else " ".join(argv)
    report = {
        "args": asdict(args),
        "runs": runs,
        "seconds": time.perf_counter() - started,
        "command": ("python benchmarks/driving_comparison.py " + flags).strip(),
        "machine": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            # 1-min load averages at the start and the end: the machine may be shared
            "load_average": [load_start, os.getloadavg()[0]],
        },
    }
    out = Path(args.out)
    text = markdown(report)
    atomic_write(
        out / "comparison.json",
        lambda tmp: tmp.write_text(json.dumps(report, indent=1, default=float)),
    )
    atomic_write(out / "comparison.md", lambda tmp: tmp.write_text(text))
    plot(report, out / "comparison.png")
    print(text)
    print(f"wrote {out}/comparison.{{md,json,png}} in {report['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
