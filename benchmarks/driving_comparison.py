"""Driving on held-out logs: PPO in the eMDP against BC, constant velocity and IDM (issue 13).

For each scenario family (SUMO scenarios shipped in ``emdp_drive/scenarios/``) and seed:

* record training logs, one validation log and held-out logs, each from its own SUMO seed;
* every vehicle present for at least 4 s of a training log is an ego (its demonstration);
* train **PPO in the eMDP** as a residual on the IDM reference (output layer zeroed, so it
  starts exactly at IDM), 64 envs, 20-step windows, reward normalisation; its checkpoints are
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

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from emdp_drive._atomic import atomic_write  # noqa: E402
from emdp_drive.baselines import evaluation as ev  # noqa: E402
from emdp_drive.baselines import reference  # noqa: E402
from emdp_drive.baselines import training as tr  # noqa: E402
from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs  # noqa: E402
from emdp_drive.baselines.gamma import GammaAnnealingCallback  # noqa: E402
from emdp_drive.baselines.residual import ResidualPolicy  # noqa: E402
from emdp_drive.env import DrivingTask  # noqa: E402

METHODS = ("ppo", "ppo-last", "ppo-gamma", "bc", "idm", "cv")
STEERING = {"highway_calm": 0.1, "highway": 0.1, "onramp": 0.1, "grid": 0.5}
"""Steering range [rad] of the agent's bicycle per family (urban turns need more)."""


@dataclass(frozen=True)
class Args:
    """Settings of one comparison run."""

    families: tuple[str, ...] = ("highway_calm", "highway", "onramp", "grid")
    """SUMO scenario families (see ``scripts/make_scenarios.py`` for their driver noise)."""
    seeds: int = 3
    """Seeds 0, 1, ...: each draws its own SUMO logs and its own PPO/BC initialisation."""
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


def _pins(task: DrivingTask, window: int) -> list[tuple[int, int]]:
    lengths = task.demos.lengths
    return [(e, s) for e, n in enumerate(lengths) for s in range(0, int(n) - 1, window)]


class _Scorer:
    """Batched closed-loop evaluation of policies on one set of logs."""

    def __init__(self, logs: list, egos: list[str], task_kwargs: dict, window: int) -> None:
        probe = DrivingTask(logs, ego=egos, num_slots=1, terminations=(), **task_kwargs)
        self.pins = _pins(probe, window)
        self.window = window
        self.task = DrivingTask(
            logs, ego=egos, num_slots=len(self.pins), terminations=(), **task_kwargs
        )

    def __call__(self, policy: Any) -> dict[str, float]:
        results = ev.run_episodes_batched(policy, self.task, self.pins, max_steps=self.window)
        return ev.summarise(results)


def _train_ppo(
    args: Args,
    train_logs: list,
    egos: list[str],
    task_kwargs: dict,
    idm: Any,
    validate: _Scorer,
    seed: int,
    anneal: bool,
) -> tuple[Any, Any, dict[str, Any]]:
    """PPO as a residual on IDM; returns (best-on-validation policy, last policy, details)."""
    import torch

    venv = tr.driving_vec_env(
        train_logs,
        args.num_envs,
        seed=seed,
        gamma=0.95,
        window=args.window,
        ego=egos,
        residual_on=reference.IDMPolicy,
        **task_kwargs,
    )
    n_steps = max(4096 // args.num_envs, 16)
    model = tr.make_ppo(
        venv,
        seed=seed,
        gamma=0.95,
        n_steps=n_steps,
        batch_size=min(1024, n_steps * args.num_envs),
        n_epochs=5,
        learning_rate=1e-4,
        policy_kwargs={"log_std_init": -2.5},
    )
    tr.zero_action_mean(model)  # the residual starts at 0: PPO starts exactly at IDM
    policy = ResidualPolicy(model, idm)
    callbacks = [GammaAnnealingCallback(0.0, 0.95, fraction=0.8)] if anneal else []
    curve = [(0, validate(policy)["ade"])]
    best_ade, best_step = curve[0][1], 0
    best_state = {k: v.clone() for k, v in model.policy.state_dict().items()}
    started = time.perf_counter()
    chunk = max(args.ppo_steps // args.checkpoints, 1)
    while model.num_timesteps < args.ppo_steps:
        model.learn(chunk, reset_num_timesteps=False, callback=callbacks)
        ade = validate(policy)["ade"]
        curve.append((int(model.num_timesteps), ade))
        if ade < best_ade:
            best_ade, best_step = ade, int(model.num_timesteps)
            best_state = {k: v.clone() for k, v in model.policy.state_dict().items()}
    seconds = time.perf_counter() - started
    last = tr.make_ppo(venv, seed=seed, policy_kwargs={"log_std_init": -2.5})
    last.policy.load_state_dict(model.policy.state_dict())
    with torch.no_grad():
        model.policy.load_state_dict(best_state)
    details = {"validation_curve": curve, "selected_step": best_step, "seconds": seconds}
    return policy, ResidualPolicy(last, idm), details


def run_family(args: Args, family: str, seed: int) -> dict[str, Any]:
    train_seeds = [100 + 10 * seed + k for k in range(args.train_logs)]
    held_seeds = [200 + 10 * seed + k for k in range(args.heldout_logs)]
    train_logs, source = tr.driving_logs(family, train_seeds, duration=args.duration)
    val_logs, _ = tr.driving_logs(family, [300 + seed], duration=args.duration)
    held_logs, _ = tr.driving_logs(family, held_seeds, duration=args.duration)
    task_kwargs = {"kernel": tr.highway_kernel(train_logs, STEERING.get(family, 0.1))}
    min_steps = 2 * args.window
    egos = sorted({e for log in train_logs for e in tr.longest_present(log, 10**6, min_steps)})

    def everyone(logs: list) -> list[str]:
        return sorted({e for log in logs for e in tr.longest_present(log, 10**6, 20)})

    validate = _Scorer(val_logs, everyone(val_logs), task_kwargs, args.eval_window)
    heldout = _Scorer(held_logs, everyone(held_logs), task_kwargs, args.eval_window)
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
    ppo, ppo_last, ppo_details = _train_ppo(
        args, train_logs, egos, task_kwargs, idm, validate, seed, anneal=False
    )
    policies["ppo"], policies["ppo-last"] = ppo, ppo_last
    gamma_best, _gamma_last, gamma_details = _train_ppo(
        args, train_logs, egos, task_kwargs, idm, validate, seed, anneal=True
    )
    policies["ppo-gamma"] = gamma_best
    return {
        "family": family,
        "seed": seed,
        "source": source,
        "train_seeds": train_seeds,
        "validation_seed": 300 + seed,
        "heldout_seeds": held_seeds,
        "demonstrations": len(egos),
        "bc_pairs": len(actions),
        "bc_seconds": bc_seconds,
        "ppo": ppo_details,
        "ppo_gamma": gamma_details,
        "heldout_episodes": len(heldout.pins),
        "heldout": {name: heldout(policy) for name, policy in policies.items()},
    }


def _fmt(values: list[float], digits: int = 2) -> str:
    array = np.asarray(values, np.float64)
    return f"{array.mean():.{digits}f} ± {array.std():.{digits}f}"


def markdown(report: dict[str, Any]) -> str:
    args = report["args"]
    lines = [
        "# Driving: PPO in the eMDP vs BC, constant velocity and IDM on held-out logs",
        "",
        f"Regenerate: `{report['command']}` ({report['seconds']:.0f} s on this machine, "
        f"{report['machine']['cpus']} cores). {args['seeds']} seeds per family; per seed "
        f"{args['train_logs']} training logs, 1 validation log, {args['heldout_logs']} held-out "
        f"logs of {args['duration']:g} s, each its own SUMO seed. PPO: {args['ppo_steps']} steps, "
        f"{args['num_envs']} envs, residual on IDM, checkpoint chosen on the validation log.",
        "",
        "Held-out closed-loop metrics, mean ± std over seeds. ADE/FDE [m] against the logged "
        "expert over 100-step episodes; collision = the ego's box overlapped a replayed one.",
        "",
    ]
    families = sorted({run["family"] for run in report["runs"]}, key=args["families"].index)
    for family in families:
        runs = [r for r in report["runs"] if r["family"] == family]
        lines += [
            f"## {family}",
            "",
            f"{runs[0]['demonstrations']} demonstrations (seed 0), "
            f"{runs[0]['heldout_episodes']} held-out episodes per seed; PPO checkpoints chosen "
            f"at steps {[r['ppo']['selected_step'] for r in runs]} (0 = IDM itself).",
            "",
            "| policy | ADE [m] | FDE [m] | collision rate | divergence rate |",
            "|---|---|---|---|---|",
        ]
        for method in METHODS:
            stats = [r["heldout"][method] for r in runs]
            lines.append(
                f"| {method} | {_fmt([s['ade'] for s in stats])} | "
                f"{_fmt([s['fde'] for s in stats])} | "
                f"{_fmt([s['collision_rate'] for s in stats], 3)} | "
                f"{_fmt([s['divergence_rate'] for s in stats], 3)} |"
            )
        wins = {
            other: sum(r["heldout"]["ppo"]["ade"] < r["heldout"][other]["ade"] for r in runs)
            for other in ("bc", "cv", "idm")
        }
        lines += [
            "",
            f"PPO's held-out ADE below BC's in {wins['bc']}/{len(runs)} seeds, below CV's in "
            f"{wins['cv']}/{len(runs)}, below IDM's in {wins['idm']}/{len(runs)}.",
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
    parser.add_argument("--ppo-steps", type=int, help="PPO steps per run")
    parser.add_argument("--out", help="output folder")
    ns = parser.parse_args(argv)
    changes = {
        key: value
        for key, value in (
            ("families", tuple(ns.families) if ns.families else None),
            ("seeds", ns.seeds),
            ("ppo_steps", ns.ppo_steps),
            ("out", ns.out),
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
    runs = []
    for family in args.families:
        for seed in range(args.seeds):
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
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count()},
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
