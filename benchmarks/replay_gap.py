"""The replay gap, measured (issue 18): every policy in the eMDP and in live SUMO, on every
shipped scenario family, with the return gap against Lemma 5.2's bound.

For each family in ``emdp_drive/scenarios/`` and each of ``--seeds`` SUMO seeds, record a
log with :func:`~emdp_drive.sources.sumo.record_sumo` and cut one ``--window`` second scenario
from it, starting 1 s after the ego enters. Policies, roughly from best to worst imitation:

* ``expert``: expert replay (tracks the logged ego; its eMDP return is ~0);
* ``idm``: the IDM reference with lane keeping (:class:`~emdp_drive.baselines.reference.IDMPolicy`);
* ``bc``: behaviour cloning on the inverse-kernel labels of the same logs' egos;
* ``ppo``: PPO in the eMDP of the same logs, ``--ppo-steps`` steps (0 skips it);
* ``cv``: constant velocity; ``random``: uniform random actions.

Each runs closed loop in every simulator of ``--simulators``
(:data:`emdp_drive.evaluation.replay_gap.SIMULATORS`): the eMDP (others replayed), live SUMO
(others driven by SUMO, reacting) and the eMDP with reactive replay (others replayed until the
ego intrudes, then braking along their logged paths: ``emdp_drive.envs.reactive``). Outputs in
``--out``: ``replay_gap.md`` (tables, and how much of the eMDP-vs-SUMO gap reactive replay
closes), ``replay_gap.json`` (every row and number), ``replay_gap.png``.

    python benchmarks/replay_gap.py                          # one scenario per family
    python benchmarks/replay_gap.py --seeds 3                # three: the committed table, 531 s
    python benchmarks/replay_gap.py --simulators emdp sumo   # without the reactive row
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from _files import atomic_write, atomic_write_bytes  # beside this script

from emdp_drive.evaluation import Scenario
from emdp_drive.evaluation.replay_gap import GapRow, GapTable, replay_gap
from emdp_drive.sources.sumo import list_scenarios, record_sumo

POLICIES = ("expert", "idm", "bc", "ppo", "cv", "random")


@dataclass(frozen=True)
class Args:
    """Settings of one run."""

    families: tuple[str, ...] = ()
    """SUMO scenario families (default: every shipped one)."""
    seeds: int = 1
    """Recordings (SUMO seeds 0..seeds-1) per family; one scenario each."""
    window: float = 15.0
    """Scenario length [s]."""
    ppo_steps: int = 10_000
    """PPO environment steps (0: no PPO row)."""
    bc_epochs: int = 30
    """Behaviour-cloning epochs."""
    gamma: float = 0.95
    """Discount of the return and of Lemma 5.2."""
    workers: int = 2
    """Live SUMO processes at a time."""
    simulators: tuple[str, ...] = ("emdp", "sumo", "reactive")
    """Simulators to run (``emdp`` always runs: it is the reference)."""
    out: str = "docs/results/replay-gap"
    """Output folder."""


def scenarios_of(args: Args) -> list[Scenario]:
    """One scenario per (family, seed)."""
    out = []
    for family in args.families or tuple(list_scenarios()):
        for seed in range(args.seeds):
            log = record_sumo(family, duration=args.window + 8.0, seed=seed)
            runs = log.presence_intervals(log.index_of("ego"))
            first, stop = runs[0]
            start = float(log.times[first]) + 1.0
            end = min(start + args.window, float(log.times[stop - 1]))
            out.append(Scenario(name=f"{family}-s{seed}", log=log, ego="ego", start=start, end=end))
    return out


def train_policies(args: Args, scenarios: list[Scenario], folder: Path) -> dict[str, Any]:
    """The policies by label (BC and PPO trained on the scenarios' egos in the eMDP)."""
    from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs
    from emdp_drive.baselines.reference import IDMPolicy
    from emdp_drive.envs import DrivingTask, EgoReplayEnv

    logs = [s.sub_log() for s in scenarios]
    policies: dict[str, Any] = {"expert": "expert", "idm": IDMPolicy(DrivingTask(logs))}
    env = EgoReplayEnv(logs, terminations=())
    observations, actions = expert_pairs(env)
    bc = BehaviourCloning(
        observation_shape=env.observation_space.shape,
        action_kind="continuous",
        num_actions=2,
        config=BCConfig(epochs=args.bc_epochs),
    )
    bc.fit(observations, actions)
    policies["bc"] = bc
    if args.ppo_steps > 0:
        from emdp_drive.baselines import training as tr

        venv = tr.driving_vec_env(logs, 16, seed=0)
        model = tr.make_ppo(venv, seed=0)
        model.learn(total_timesteps=args.ppo_steps)
        path = tr.save_model(model, folder / "ppo.zip")
        policies["ppo"] = str(path)  # each runner loads it (live SUMO: in every worker)
    policies["cv"] = "constant-velocity"
    policies["random"] = "random"
    return policies


def run(args: Args) -> GapTable:
    started = time.perf_counter()
    scenarios = scenarios_of(args)
    with tempfile.TemporaryDirectory(prefix="replay_gap_") as tmp:
        policies = train_policies(args, scenarios, Path(tmp))
        trained = time.perf_counter() - started
        timings = {}
        tables = []
        for label, policy in policies.items():
            begin = time.perf_counter()
            tables.append(
                replay_gap(
                    {label: policy},
                    scenarios,
                    simulators=args.simulators,
                    gamma=args.gamma,
                    workers=args.workers,
                )
            )
            timings[label] = time.perf_counter() - begin
    rows = tuple(r for t in tables for r in t.rows)
    table = GapTable(rows, tables[0].bounds, args.gamma, 1.0, tables[0].simulators)
    table.notes.append(
        f"{len(scenarios)} scenarios of {args.window:g} s, {platform.processor() or 'cpu'}, "
        f"{time.perf_counter() - started:.0f} s in all ({trained:.0f} s recording and training; "
        + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items())
        + ")"
    )
    return table


def load_table(path: Path) -> GapTable:
    """A :class:`GapTable` from a ``replay_gap.json`` (null: inf, or NaN for failed runs)."""
    data = json.loads(path.read_text())

    def number(value: Any, failed: bool) -> float:
        if value is None:
            return float("nan") if failed else float("inf")
        return float(value)

    rows = tuple(
        GapRow(
            simulator=r["simulator"],
            policy=r["policy"],
            scenario=r["scenario"],
            family=r["family"],
            metrics={
                k: number(v, r["termination"].startswith("error")) for k, v in r["metrics"].items()
            },
            value=number(r["value"], True),
            termination=r["termination"],
        )
        for r in data["rows"]
    )
    bounds = {k: (v["k_bar"], v["bound"]) for k, v in data["bounds"].items()}
    return GapTable(
        rows,
        bounds,
        data["gamma"],
        data["transition_lipschitz"],
        tuple(data["simulators"]),
        list(data.get("notes", [])),
    )


CLOSURE = (
    ("collided", "collision rate", "mean"),
    ("min_ttc", "share with min TTC < 1 s", "below 1"),
    ("ade", "ADE [m]", "mean"),
    ("value", "return V", "mean"),
)


def closure(table: GapTable) -> list[dict[str, Any]]:
    """Per policy and metric (:data:`CLOSURE`, over every scenario that ran in all three): the
    eMDP's, reactive replay's and live SUMO's value and the share of the eMDP-vs-SUMO gap that
    reactive replay closes, ``1 - |reactive - SUMO| / |eMDP - SUMO|`` (n/a when the eMDP
    already equals SUMO to 1e-6, relative)."""
    out: list[dict[str, Any]] = []
    if not {"sumo", "reactive"} <= set(table.simulators):
        return out
    for policy in dict.fromkeys(r.policy for r in table.rows):
        names = [
            r.scenario
            for r in table.rows
            if r.policy == policy and r.simulator == "emdp"
            and all(
                not table.row(s, policy, r.scenario).termination.startswith("error")
                for s in ("emdp", "sumo", "reactive")
            )
        ]  # fmt: skip
        for key, label, how in CLOSURE:
            values = {}
            for simulator in ("emdp", "reactive", "sumo"):
                rows = [table.row(simulator, policy, name) for name in names]
                numbers = [r.value if key == "value" else r.metrics[key] for r in rows]
                finite = [v for v in numbers if not math.isnan(v)]
                if not finite:
                    values[simulator] = float("nan")
                elif how == "below 1":  # min TTC 0: a collision; inf: never closing in
                    values[simulator] = float(np.mean([v < 1.0 for v in finite]))
                else:
                    values[simulator] = float(np.mean(finite))
            before = abs(values["emdp"] - values["sumo"])
            after = abs(values["reactive"] - values["sumo"])
            # equal up to rounding (the simulators' float32 vs float64 paths): nothing to close
            tiny = 1e-6 * max(1.0, abs(values["sumo"])) if math.isfinite(values["sumo"]) else 0.0
            share = 1.0 - after / before if tiny < before < math.inf else math.nan
            out.append({"policy": policy, "metric": label, **values, "closed": share})
    return out


def closure_markdown(rows: list[dict[str, Any]]) -> str:
    def fmt(value: float) -> str:
        if math.isnan(value):
            return "n/a"
        return "inf" if math.isinf(value) else f"{value:.3g}"

    lines = [
        "| policy | metric | eMDP | reactive | live SUMO | share of the gap closed |",
        "|" + "---|" * 6,
    ]
    for e in rows:
        closed = "n/a" if math.isnan(e["closed"]) else f"{100 * e['closed']:.0f} %"
        lines.append(
            f"| {e['policy']} | {e['metric']} | {fmt(e['emdp'])} | {fmt(e['reactive'])} | "
            f"{fmt(e['sumo'])} | {closed} |"
        )
    return "\n".join(lines)


def plot(table: GapTable, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = table.summary()
    policies = list(dict.fromkeys(e["policy"] for e in summary))

    def mean_over_families(simulator: str, key: str) -> list[float]:
        return [
            float(
                np.nanmean(
                    [e[key] for e in summary if e["policy"] == p and e["simulator"] == simulator]
                )
            )
            for p in policies
        ]

    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(len(policies))
    simulators = [s for s in ("emdp", "reactive", "sumo") if s in table.simulators]
    labels = {"emdp": "eMDP (replay)", "reactive": "eMDP, reactive replay", "sumo": "live SUMO"}
    width = 0.8 / len(simulators)
    for i, simulator in enumerate(simulators):
        shift = (i - (len(simulators) - 1) / 2) * width
        left.bar(
            x + shift, mean_over_families(simulator, "collided"), width, label=labels[simulator]
        )
    left.set_xticks(x, policies)
    left.set_ylabel("collision rate")
    left.set_title("collisions: replayed vs reacting traffic")
    left.legend()
    gaps = [max(v, 1e-6) for v in mean_over_families("sumo", "return_gap")]
    bounds = mean_over_families("sumo", "bound")
    right.bar(x - 0.2, gaps, 0.4, label="|V_SUMO - V_eMDP| (measured)")
    right.bar(x + 0.2, bounds, 0.4, label="Lemma 5.2 bound (K_bar of the log)")
    right.set_yscale("log")
    right.set_xticks(x, policies)
    right.set_ylabel(f"discounted return gap (gamma={table.gamma:g}) [m]")
    right.set_title("return gap against the bound")
    right.legend(fontsize=8)
    figure.tight_layout()
    atomic_write(path, lambda temp: figure.savefig(temp, format="png", dpi=90))
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    defaults = Args()
    parser.add_argument("--families", nargs="*", default=list(defaults.families))
    parser.add_argument("--seeds", type=int, default=defaults.seeds)
    parser.add_argument("--window", type=float, default=defaults.window)
    parser.add_argument("--ppo-steps", type=int, default=defaults.ppo_steps)
    parser.add_argument("--bc-epochs", type=int, default=defaults.bc_epochs)
    parser.add_argument("--gamma", type=float, default=defaults.gamma)
    parser.add_argument("--workers", type=int, default=defaults.workers)
    parser.add_argument("--out", default=defaults.out)
    parser.add_argument(
        "--simulators",
        nargs="+",
        default=list(defaults.simulators),
        help="names of emdp_drive.evaluation.replay_gap.SIMULATORS (emdp always runs)",
    )
    parser.add_argument(
        "--render", default=None, metavar="JSON", help="only redraw --out from this JSON"
    )
    parsed = parser.parse_args(argv)
    args = Args(
        families=tuple(parsed.families),
        seeds=parsed.seeds,
        window=parsed.window,
        ppo_steps=parsed.ppo_steps,
        bc_epochs=parsed.bc_epochs,
        gamma=parsed.gamma,
        workers=parsed.workers,
        out=parsed.out,
        simulators=tuple(parsed.simulators),
    )
    if parsed.render is not None:  # re-draw the table and plot from a saved JSON
        table = load_table(Path(parsed.render))
    else:
        table = run(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    command = (
        "python benchmarks/replay_gap.py"
        + (" " + " ".join(argv if argv is not None else sys.argv[1:])).rstrip()
    )
    args_dict: dict[str, Any] = asdict(args)
    if parsed.render is not None:  # keep the provenance of the run that made the numbers
        saved = json.loads(Path(parsed.render).read_text())
        command, args_dict = saved["command"], saved["args"]
    text = (
        f"# Replay gap: eMDP vs live SUMO\n\nRegenerate: `{command}`\n\n"
        + "## By policy, over every scenario\n\n"
        + table.markdown_by_policy()
        + "\n\n## By scenario family\n\n"
        + table.markdown()
        + "\n\n"
        + (
            "## How much of the eMDP-vs-SUMO gap reactive replay closes\n\n"
            + closure_markdown(closure(table))
            + "\n\n"
            if closure(table)
            else ""
        )
        + "\n".join(f"- {note}" for note in table.notes)
        + "\n"
    )
    atomic_write_bytes(out / "replay_gap.md", text.encode())
    data = {"args": args_dict, "command": command, **table.to_dict()}
    atomic_write_bytes(
        out / "replay_gap.json", json.dumps(data, indent=1, allow_nan=False).encode()
    )
    plot(table, out / "replay_gap.png")
    print(table.markdown_by_policy())
    print(table.markdown())
    if closure(table):
        print(closure_markdown(closure(table)))
    print("\n".join(table.notes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
