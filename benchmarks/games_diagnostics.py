"""Why a game seed loses to BC (issue 19): learning curves, per-component distances, variants.

For one game and seed, with the settings of ``paper_comparison.py`` (10 demonstrations of at
most 500 steps, object observations, 4 envs, γ = 0.95), this trains

* ``ppo``: plain PPO on the eMDP, evaluated at each of ``--checkpoints`` (one run; the learning
  rate is constant, so its first checkpoint is the comparison's PPO at that budget),
* ``bc-init``: PPO whose actor starts as a BC network fitted in the *agent's* action set
  (labels mapped by ``demo_to_agent``), trained for the first checkpoint's budget,
* ``anneal``: PPO with γ annealed from 0 to 0.95 over 80 % of the first checkpoint's budget
  (paper Sec. 4, :class:`~emdp_drive.baselines.gamma.GammaAnnealingCallback`),

and evaluates each, BC and expert replay on every demonstration from its first step. Next to the
return it reports where the return goes: the mean per step of each responsive component's
weighted gap ``|w_i (s_r - s_r,e)_i|``, its share of the summed squared distance, and the totals
of the port's shaping terms and of the termination penalty.

    python benchmarks/games_diagnostics.py --game boxing --seed 0
    python benchmarks/games_diagnostics.py --game tennis --seed 1 --out docs/results/games-curves

Writes ``{game}-seed{seed}.json`` and ``.md`` in ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from _files import atomic_write  # beside this script
from stable_baselines3.common.callbacks import BaseCallback

from emdp_drive.baselines import reference
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs
from emdp_drive.baselines.gamma import GammaAnnealingCallback


def breakdown(policy: Any, env: Any) -> dict[str, Any]:
    """Roll ``policy`` from step 0 of every demonstration: the mean return per demonstration,
    the per-component gaps and the mean of each reward term."""
    base = env.unwrapped
    game = base.game
    weights = np.asarray(game.distance_weights, np.float64)
    kept = np.flatnonzero(weights)
    names = (
        [game.responsive_fields[i] for i in kept]
        if len(game.responsive_fields) == len(weights)
        else [f"c{i}" for i in kept]
    )
    gaps, total, steps = np.zeros(len(kept)), 0.0, 0
    squares = np.zeros(len(kept))
    terms: dict[str, float] = {}
    terminated_episodes = 0
    for episode in range(base.recording.num_episodes):
        obs, info = env.reset(options={"episode": episode, "start": 0})
        while True:
            action, _ = policy.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            agent = base.sim.responsive[0]
            weighted = weights[kept] * (agent[kept] - info["expert"][kept])
            gaps += np.abs(weighted)
            squares += weighted**2
            steps += 1
            total += float(reward)
            for name, value in info["reward_terms"].items():
                terms[name] = terms.get(name, 0.0) + float(value)
            if terminated or truncated:
                terminated_episodes += bool(terminated)
                break
    share = squares / max(squares.sum(), 1e-12)
    episodes = base.recording.num_episodes
    return {
        "return": total / episodes,
        "steps": steps,
        "terminated_episodes": terminated_episodes,
        "mean_gap": dict(zip(names, (gaps / max(steps, 1)).tolist(), strict=True)),
        "squared_share": dict(zip(names, share.tolist(), strict=True)),
        "terms": {name: value / episodes for name, value in terms.items()},
    }


class CheckpointCallback(BaseCallback):
    """Evaluate ``evaluate(model)`` at the first rollout end at or past each checkpoint."""

    def __init__(self, evaluate: Any, checkpoints: list[int]) -> None:
        super().__init__()
        self.evaluate = evaluate
        self.pending = sorted(int(c) for c in checkpoints)
        self.results: list[dict[str, Any]] = []

    def _on_rollout_end(self) -> None:
        while self.pending and self.model.num_timesteps >= self.pending[0]:
            self.pending.pop(0)
            row = {"timesteps": int(self.model.num_timesteps), **self.evaluate(self.model)}
            self.results.append(row)
            print(f"  {row['timesteps']:>8} steps: return {row['return']:10.1f}", flush=True)

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        if self.pending:  # learn() may stop right at the last checkpoint without a rollout end
            self._on_rollout_end()


def run(game: str, seed: int, checkpoints: list[int], variants: list[str]) -> dict[str, Any]:
    from emdp_drive.games import record_demonstrations

    recording = record_demonstrations(game, n=10, max_len=500, seed=seed)
    env = tr.game_env(game, recording, seed=seed, obs="objects")
    observations, demo_actions = expert_pairs(env)
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=30, seed=seed))
    bc.fit(observations, demo_actions)
    report: dict[str, Any] = {
        "game": game,
        "seed": seed,
        "checkpoints": checkpoints,
        "bc": breakdown(bc, env),
        "expert-replay": breakdown(reference.ExpertReplayPolicy(env), env),
        "idle": breakdown(reference.ConstantVelocityPolicy(env), env),
    }
    print(f"{game} seed {seed}: BC {report['bc']['return']:.1f}", flush=True)

    def evaluate(model: Any) -> dict[str, Any]:
        return breakdown(model, env)

    def train(name: str, budget: list[int], **setup: Any) -> None:
        venv = tr.game_vec_env(game, recording, 4, seed=seed, obs="objects", gamma=0.95)
        model = tr.make_ppo(venv, seed=seed, gamma=0.95, n_steps=256, batch_size=256)
        callbacks: list[Any] = [CheckpointCallback(evaluate, budget)]
        if setup.get("bc_init"):
            agent_bc = BehaviourCloning(
                env.observation_space.shape,
                "discrete",
                int(env.action_space.n),
                None,
                BCConfig(epochs=30, seed=seed),
            )
            agent_bc.fit(observations, env.unwrapped.game.demo_to_agent(demo_actions))
            tr.init_actor_from_bc(model, agent_bc)
            report["bc-agent-set"] = breakdown(agent_bc, env)
        if setup.get("anneal"):
            callbacks.append(GammaAnnealingCallback(0.0, 0.95, fraction=0.8))
        print(f"{name}:", flush=True)
        started = time.perf_counter()
        model.learn(max(budget), callback=callbacks)
        report[name] = {"seconds": time.perf_counter() - started, "curve": callbacks[0].results}

    if "ppo" in variants:
        train("ppo", checkpoints)
    if "bc-init" in variants:
        train("bc-init", checkpoints[:1], bc_init=True)
    if "anneal" in variants:
        train("anneal", checkpoints[:1], anneal=True)
    return report


def markdown(report: dict[str, Any]) -> str:
    rows = [
        ("BC", report["bc"]),
        ("expert replay", report["expert-replay"]),
        ("idle", report["idle"]),
    ]
    if "bc-agent-set" in report:
        rows.append(("BC in the agent's set", report["bc-agent-set"]))
    for name in ("ppo", "bc-init", "anneal"):
        for point in report.get(name, {}).get("curve", []):
            rows.append((f"{name} @ {point['timesteps']}", point))
    components = list(report["bc"]["mean_gap"])
    terms = sorted({t for _, r in rows for t in r["terms"]})
    head = [
        "policy",
        "return",
        *[f"gap {c}" for c in components],
        *[f"{c} share" for c in components],
        *terms,
        "terminated",
    ]
    lines = [
        f"# {report['game']}, seed {report['seed']}",
        "",
        "Every demonstration from its first step; gap = mean per step of the weighted "
        "component gap |w (s_r - s_r,e)|; share = its part of the summed squared distance; "
        "return and term columns are means per demonstration (the comparison's return).",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for name, r in rows:
        cells = [name, f"{r['return']:.1f}"]
        cells += [f"{r['mean_gap'][c]:.2f}" for c in components]
        cells += [f"{100 * r['squared_share'][c]:.0f} %" for c in components]
        cells += [f"{r['terms'].get(t, 0.0):.1f}" for t in terms]
        cells.append(str(r["terminated_episodes"]))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(folder: Path) -> Path:
    """``curves.png`` in ``folder``: every ``*-seed*.json`` there, PPO's return at each
    checkpoint, the variants' points and BC / idle / expert replay as lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    reports = [json.loads(p.read_text()) for p in sorted(folder.glob("*-seed*.json"))]
    fig, axes = plt.subplots(1, len(reports), figsize=(4.5 * len(reports), 3.4), squeeze=False)
    for ax, report in zip(axes.flat, reports, strict=True):
        curve = report.get("ppo", {}).get("curve", [])
        ax.plot(
            [p["timesteps"] for p in curve],
            [p["return"] for p in curve],
            "o-",
            color="tab:blue",
            label="PPO (eMDP)",
        )
        for name, marker, colour in (("bc-init", "s", "tab:green"), ("anneal", "^", "tab:purple")):
            for point in report.get(name, {}).get("curve", []):
                ax.plot(point["timesteps"], point["return"], marker, color=colour, label=name)
        for name, colour, style in (
            ("bc", "tab:orange", "--"),
            ("idle", "tab:gray", ":"),
            ("expert-replay", "k", "-"),
        ):
            ax.axhline(report[name]["return"], color=colour, linestyle=style, lw=1, label=name)
        ax.set_xscale("log")
        ax.set_title(f"{report['game']}, seed {report['seed']}")
        ax.set_xlabel("PPO steps (frames)")
        ax.set_ylabel("eMDP return per demonstration")
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    path = folder / "curves.png"
    atomic_write(path, lambda tmp: fig.savefig(str(tmp), dpi=110, format="png"))
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--game", help="the game to diagnose (omit with --plot)")
    parser.add_argument(
        "--plot", action="store_true", help="only draw curves.png from the JSON files in --out"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--checkpoints", type=int, nargs="+", default=[100_000, 300_000, 1_000_000])
    parser.add_argument(
        "--variants",
        nargs="+",
        default=["ppo", "bc-init", "anneal"],
        choices=["ppo", "bc-init", "anneal"],
    )
    parser.add_argument("--out", default="docs/results/games-curves")
    ns = parser.parse_args(argv)
    if ns.plot:
        print(f"wrote {plot(Path(ns.out))}")
        return 0
    if not ns.game:
        parser.error("--game is required (or --plot)")
    import torch

    torch.set_num_threads(1)
    started = time.perf_counter()
    report = run(ns.game, ns.seed, ns.checkpoints, ns.variants)
    report["seconds"] = time.perf_counter() - started
    report["command"] = "python benchmarks/games_diagnostics.py " + " ".join(
        sys.argv[1:] if argv is None else argv
    )
    out = Path(ns.out)
    stem = f"{ns.game}-seed{ns.seed}"
    text = markdown(report) + f"\nRegenerate: `{report['command']}` ({report['seconds']:.0f} s).\n"
    atomic_write(
        out / f"{stem}.json", lambda tmp: Path(tmp).write_text(json.dumps(report, indent=1))
    )
    atomic_write(out / f"{stem}.md", lambda tmp: Path(tmp).write_text(text))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
