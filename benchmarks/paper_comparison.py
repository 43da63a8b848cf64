"""The paper's comparison (Sec. 6, Fig. 2): PPO on the eMDP against behaviour cloning (BC).

For driving and for every game in ``emdp_drive.games.GAMES`` whose port exists, and for each
seed: record 10 demonstrations of at most 500 steps, train PPO on their eMDP and BC on the same
demonstrations, and evaluate both closed loop in the eMDP next to three references (expert
replay = the upper bound, constant velocity / idle, random). Outputs in ``--out``:

* ``comparison.png``: cumulative eMDP return against processed frames (PPO's learning curve,
  mean ± std over seeds; BC and the references as horizontal lines),
* ``comparison.md``: the tables (mean ± std over seeds),
* ``comparison.json``: every number, per seed, with the settings.

Driving is trained on one SUMO log and evaluated on *held-out* logs of other seeds (synthetic
``lane_change_log`` logs when SUMO is not available; the output says which). Games are
evaluated, as in the paper, on the eMDP of the demonstrations.

    python benchmarks/paper_comparison.py --quick          # CI size: see docs/results/README.md
    python benchmarks/paper_comparison.py                  # full: see docs/results/README.md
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

from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import reference
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs
from emdp_drive.baselines.gamma import GammaAnnealingCallback
from emdp_drive.core import PENALTY_RULES
from emdp_drive.observation import ObservationConfig

METHODS = ("ppo", "bc", "expert-replay", "constant-velocity", "random")


@dataclass(frozen=True)
class Args:
    """Settings of one comparison run."""

    quick: bool = False
    """CI size: fewer steps, shorter games, object observations."""
    seeds: int = 3
    """Number of seeds (0, 1, ...); mean ± std is over them."""
    out: str = "docs/results/full"
    """Output folder."""
    tasks: tuple[str, ...] = ()
    """Only these tasks ("driving" and/or game names); empty = driving and every game."""
    num_demos: int = 10
    """Demonstrations per task (paper: 10)."""
    max_len: int = 500
    """Longest demonstration [steps] (paper: 500)."""
    ppo_steps: int = 100_000
    """PPO timesteps per task and seed (= processed frames)."""
    task_steps: tuple[str, ...] = ()
    """Per-task exceptions to ``ppo_steps``, as ``"task=steps"`` (e.g. ``"boxing=300000"``)."""
    curve_points: int = 8
    """Evaluations along PPO's training (the learning curve)."""
    game_obs: str = "objects"
    """Game observations for PPO and BC: "objects" (MLP on the object state) or "frames" (the
    paper's 80x80x4 frames and PaperCNN; about 200 PPO steps/s on 2 CPU cores)."""
    num_envs: int = 4
    """Parallel envs of PPO."""
    bc_epochs: int = 30
    """BC epochs."""
    gamma: float = 0.95
    """PPO's discount (the end value when annealing)."""
    anneal_gamma: bool = False
    """Anneal γ from 0 to ``gamma`` over the first 80 % of training (Sec. 4)."""
    scenario: str = "highway"
    """SUMO scenario of the driving task."""
    drive_duration: float = 50.0
    """Seconds of each driving log after warm-up (50 s = 500 steps at dt = 0.1 s)."""
    train_window: int = 20
    """PPO's driving episodes are windows of this many steps (reset anywhere, short horizons)."""
    eval_window: int = 100
    """Driving evaluation: episodes of this many steps from every ``eval_window``-th step."""
    heldout_logs: int = 2
    """Held-out driving logs per seed."""
    max_steer: float = 0.1
    """Steering range of the driving agent's bicycle [rad] (see ``highway_kernel``)."""
    divergence_distance: float = 5.0
    """A driving episode diverged when the ego got farther than this from the expert [m]."""
    drive_log_std: float = -2.5
    """PPO's initial log standard deviation of the driving actions (normalised units). The
    project default e^-1 = 0.37 explores so widely that PPO's mean action ends up biased
    (0.17 of full throttle after 10k steps, with the expert's mean acceleration at 0.05 m/s^2);
    e^-2.5 = 0.08 cut the training-log ADE at 10k steps from 8.9 m to 5.3 m."""
    keep_from: tuple[str, ...] = ()
    """``comparison.json`` files whose tasks this run does not run are carried over into the
    report (marked as kept, with that run's command), e.g. the driving row when only games are
    rerun; for a task in several files the first one listed wins."""
    assemble: bool = False
    """Run no task: only write the report of the ``keep_from`` files."""
    device: str = "auto"
    """Torch device of PPO and BC: "auto" = "cuda" when torch sees a GPU, else "cpu"."""
    lane_features: bool = True
    """Driving observations carry the ego's offset and heading to the nearest lane
    (``ObservationConfig(lane_features=True)``); off = neighbours and the ego's own state only."""

    @classmethod
    def quick_mode(cls, **changes: Any) -> Args:
        base = cls(
            quick=True,
            out="docs/results/quick",
            max_len=100,
            ppo_steps=10_000,
            curve_points=3,
            game_obs="objects",
            bc_epochs=30,
            drive_duration=30.0,
            heldout_logs=1,
        )
        return replace(base, **changes)


# -- helpers ---------------------------------------------------------------------------------


def _torch_setup() -> None:
    import torch

    torch.set_num_threads(1)


def torch_device(choice: str) -> str:
    """The torch device that ``Args.device`` names: "auto" -> "cuda" when torch sees a GPU."""
    if choice != "auto":
        return choice
    import torch

    return "cuda" if torch.cuda.is_available() else "cpu"


def _evaluate(
    policy: Any, env: Any, pins: list[tuple[int, int]], max_steps: int | None, args: Args
) -> dict:
    results = ev.run_episodes(
        policy, env, pins, max_steps=max_steps, divergence_distance=args.divergence_distance
    )
    return ev.summarise(results)


def _train_ppo(
    venv: Any, curve_eval: Any, args: Args, seed: int, frames: bool, **overrides: Any
) -> tuple[Any, list]:
    model = tr.make_ppo(
        venv,
        seed=seed,
        frames=frames,
        gamma=args.gamma,
        n_steps=256,
        batch_size=256,
        device=torch_device(args.device),
        **overrides,
    )
    every = max(args.ppo_steps // args.curve_points, 1)  # ppo_steps: this task's budget
    curve = tr.LearningCurveCallback(curve_eval, every=every)
    callbacks: list[Any] = [curve]
    if args.anneal_gamma:
        callbacks.append(GammaAnnealingCallback(0.0, args.gamma, fraction=0.8))
    model.learn(args.ppo_steps, callback=callbacks)
    return model, curve.curve


def task_budgets(args: Args) -> dict[str, int]:
    """``Args.task_steps`` as task -> PPO steps; SystemExit naming a malformed entry."""
    budgets = {}
    for entry in args.task_steps:
        task, _, steps = entry.partition("=")
        if not task or not steps.isdigit() or int(steps) < 1:
            raise SystemExit(f"--task-steps: {entry!r} is not task=steps (e.g. boxing=300000)")
        budgets[task] = int(steps)
    return budgets


def run_driving(args: Args, seed: int) -> dict[str, Any]:
    """Train on one log's 10 longest-present vehicles, evaluate on held-out logs."""
    train_logs, source = tr.driving_logs(args.scenario, [100 + seed], duration=args.drive_duration)
    held_logs, held_source = tr.driving_logs(
        args.scenario,
        [200 + 10 * seed + k for k in range(args.heldout_logs)],
        duration=args.drive_duration,
    )
    train_log = train_logs[0]
    egos = tr.longest_present(train_log, args.num_demos, min_steps=2 * args.train_window)
    observation = ObservationConfig(lane_features=args.lane_features)
    task = {
        "ego": egos,
        "kernel": tr.highway_kernel(train_log, args.max_steer),
        "observation": observation,
    }
    demo_env = tr.driving_env(train_log, seed=seed, window=args.max_len, **task)
    train_pins = ev.evaluation_pins(demo_env, window=args.eval_window)

    def curve_eval(model: Any) -> float:
        return _evaluate(model, demo_env, train_pins, args.eval_window, args)["return"]

    venv = tr.driving_vec_env(
        train_log, args.num_envs, seed=seed, gamma=args.gamma, window=args.train_window, **task
    )
    started = time.perf_counter()
    ppo, curve = _train_ppo(
        venv,
        curve_eval,
        args,
        seed,
        frames=False,
        policy_kwargs={"log_std_init": args.drive_log_std},
    )
    ppo_seconds = time.perf_counter() - started

    observations, actions = expert_pairs(demo_env)
    bc = BehaviourCloning.for_env(demo_env, BCConfig(epochs=args.bc_epochs, seed=seed))
    bc.fit(observations, actions)
    # agreement only for the policies that act on the observation alone (the references
    # read the simulator's state, which the expert's states here do not set)
    agreement = {
        name: ev.action_agreement(policy, observations, actions)
        for name, policy in (("ppo", ppo), ("bc", bc))
    }

    held_env = tr.driving_env(
        held_logs,
        seed=seed,
        ego=[e for log in held_logs for e in tr.longest_present(log, 10**6, 20)],
        kernel=tr.highway_kernel(train_log, args.max_steer),
        observation=observation,
    )
    held_pins = ev.evaluation_pins(held_env, window=args.eval_window)
    policies = {"ppo": ppo, "bc": bc, **reference.reference_policies(held_env, seed)}
    train_refs = {"ppo": ppo, "bc": bc, **reference.reference_policies(demo_env, seed)}
    train = {
        name: _evaluate(p, demo_env, train_pins, args.eval_window, args)
        for name, p in train_refs.items()
    }
    for name, share in agreement.items():
        train[name]["agreement"] = share
    return {
        "source": source,
        "heldout_source": held_source,
        "demonstrations": len(egos),
        "bc_pairs": len(actions),
        "ppo_seconds": ppo_seconds,
        "curve": curve,
        "train": train,
        "heldout": {
            name: _evaluate(p, held_env, held_pins, args.eval_window, args)
            for name, p in policies.items()
        },
        "heldout_episodes": len(held_pins),
    }


def run_game(args: Args, game: str, seed: int) -> dict[str, Any]:
    """Train PPO and BC on 10 recorded games; evaluate in their eMDP from each game's start."""
    from emdp_drive.games import record_demonstrations

    recording = record_demonstrations(game, n=args.num_demos, max_len=args.max_len, seed=seed)
    frames = args.game_obs == "frames"
    demo_env = tr.game_env(game, recording, seed=seed, obs=args.game_obs)
    pins = ev.evaluation_pins(demo_env)

    def curve_eval(model: Any) -> float:
        return _evaluate(model, demo_env, pins, None, args)["return"]

    venv = tr.game_vec_env(
        game, recording, args.num_envs, seed=seed, obs=args.game_obs, gamma=args.gamma
    )
    started = time.perf_counter()
    ppo, curve = _train_ppo(venv, curve_eval, args, seed, frames=frames)
    ppo_seconds = time.perf_counter() - started
    observations, actions = expert_pairs(demo_env)
    bc_config = BCConfig(epochs=args.bc_epochs, seed=seed, device=torch_device(args.device))
    bc = BehaviourCloning.for_env(demo_env, bc_config)
    bc.fit(observations, actions)
    policies = {"ppo": ppo, "bc": bc, **reference.reference_policies(demo_env, seed)}
    train = {name: _evaluate(p, demo_env, pins, None, args) for name, p in policies.items()}
    game = demo_env.unwrapped.game
    mapping = game.demo_to_agent(np.arange(len(game.demo_actions), dtype=np.int64))
    for name, policy in policies.items():
        if name != "expert-replay":  # it reads the simulator, not the observation
            train[name]["agreement"] = ev.action_agreement(
                policy, observations, actions, action_map=mapping
            )
    return {
        "demonstrations": int(recording.num_episodes),
        "bc_pairs": len(actions),
        "ppo_seconds": ppo_seconds,
        "curve": curve,
        "train": train,
    }


# -- reporting -------------------------------------------------------------------------------


def _mean_std(values: list[float]) -> tuple[float, float]:
    array = np.asarray(values, np.float64)
    return float(array.mean()), float(array.std())


def _fmt(values: list[float], digits: int = 1) -> str:
    mean, std = _mean_std(values)
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def _budgets_of(report: dict[str, Any]) -> dict[str, int]:
    """The tasks whose PPO budget differs from ``args.ppo_steps`` (kept tasks included)."""
    default = report["args"]["ppo_steps"]
    budgets = {}
    for task, runs in report["tasks"].items():
        kept = report.get("kept", {}).get(task)
        steps = runs[0].get("ppo_steps", kept["ppo_steps"] if kept else default)
        if steps != default:
            budgets[task] = steps
    return budgets


SCORES = {
    "pong": "balls met",
    "breakout": "balls met",
    "assault": "hits",
    "carnival": "hits",
    "boxing": "punches landed",
}
"""What each game's own score (``GamePort.points``) counts, per episode."""


def _cell(stats: list[dict[str, Any]], key: str, digits: int) -> str:
    """mean ± std of ``key`` over seeds, or "n/a" where a run lacks it."""
    if not all(key in s for s in stats):
        return "n/a"
    return _fmt([s[key] for s in stats], digits)


def behaviour_table(report: dict[str, Any]) -> list[str]:
    """What the policies do beside their return (issue 32): episode length against the
    expert's over the same starts, the share of episodes a termination ended, the share of
    the expert's states on which the policy takes the expert's action, and the game's own
    score (against expert replay's)."""
    lines = [
        "",
        "## Behaviour on the demonstrations (mean ± std over seeds)",
        "",
        "Episode length [steps] against the expert's over the same starts; terminated = share "
        "of episodes a termination ended; expert's action = share of the expert's states on "
        "which the policy (deterministic) takes the expert's action (games: the same action, "
        "the expert's mapped to the agent's set; driving: both normalised components within "
        "0.1; n/a for policies that read the simulator rather than the observation); score = "
        "the game's own points per episode ("
        + ", ".join(f"{g}: {w}" for g, w in SCORES.items())
        + "), n/a where a game has none.",
        "",
        "| task | policy | episode length | expert's length | terminated | expert's action | score |",
        "|---|---|---|---|---|---|---|",
    ]
    for task, runs in report["tasks"].items():
        for method in METHODS:
            stats = [r["train"][method] for r in runs]
            lines.append(
                f"| {task} | {method} | {_cell(stats, 'length', 1)} | "
                f"{_cell(stats, 'expert_length', 1)} | {_cell(stats, 'termination_rate', 2)} | "
                f"{_cell(stats, 'agreement', 2)} | {_cell(stats, 'score', 1)} |"
            )
    return lines


def markdown(report: dict[str, Any]) -> str:
    args = report["args"]
    lines = [
        "# PPO on the eMDP vs behaviour cloning",
        "",
        f"Mode: {'quick' if args['quick'] else 'full'}; seeds: {args['seeds']}; "
        f"{args['num_demos']} demonstrations of at most {args['max_len']} steps; PPO "
        f"{args['ppo_steps']} frames per task and seed"
        + "".join(f" ({t}: {n})" for t, n in sorted(_budgets_of(report).items()))
        + f"; game observations: {args['game_obs']}; "
        f"γ = {args['gamma']}{' (annealed from 0)' if args['anneal_gamma'] else ''}; "
        f"torch device: {report.get('machine', {}).get('device', 'cpu')}.",
        f"Regenerate: `{report['command']}` ({report['seconds']:.0f} s on this machine).",
        "",
        "## Cumulative eMDP return on the demonstrations (mean ± std over seeds; higher is better, 0 = expert)",
        "",
        "| task | PPO (eMDP) | BC | expert replay | constant velocity / idle | random | PPO > BC |",
        "|---|---|---|---|---|---|---|",
    ]
    for task, runs in report["tasks"].items():
        cells = []
        for method in METHODS:
            cells.append(_fmt([r["train"][method]["return"] for r in runs]))
        wins = sum(r["train"]["ppo"]["return"] > r["train"]["bc"]["return"] for r in runs)
        lines.append(f"| {task} | " + " | ".join(cells) + f" | {wins}/{len(runs)} seeds |")
    lines += behaviour_table(report)
    if "driving" in report["tasks"]:
        runs = report["tasks"]["driving"]
        lines += [
            "",
            f"## Driving on held-out logs ({runs[0]['heldout_source']}; trained on {runs[0]['source']})",
            "",
            f"{runs[0]['heldout_episodes']} episodes of {args['eval_window']} steps per seed from logs never "
            f"used for training; divergence = farther than {args['divergence_distance']} m from the "
            "expert at some step; collision = the ego's box overlapped a replayed vehicle.",
            "",
            "| policy | return | ADE [m] | FDE [m] | collision rate | divergence rate |",
            "|---|---|---|---|---|---|",
        ]
        for method in METHODS:
            stats = [r["heldout"][method] for r in runs]
            lines.append(
                f"| {method} | {_fmt([s['return'] for s in stats])} | {_fmt([s['ade'] for s in stats], 2)} | "
                f"{_fmt([s['fde'] for s in stats], 2)} | {_fmt([s['collision_rate'] for s in stats], 2)} | "
                f"{_fmt([s['divergence_rate'] for s in stats], 2)} |"
            )
    sources: dict[str, list[str]] = {}
    for task, kept in report.get("kept", {}).items():
        when = f"PPO {kept['ppo_steps']} frames"
        if np.isfinite(kept["seconds"]):
            when += f", {kept['seconds']:.0f} s"
        sources.setdefault(f"`{kept['command']}` ({when})", []).append(task)
    for source, names in sources.items():
        lines += [
            "",
            f"Rows kept from an earlier run, not rerun here: {', '.join(names)}: {source}.",
        ]
    if report["skipped"]:
        lines += [
            "",
            "Games whose port does not exist yet (not run): " + ", ".join(report["skipped"]) + ".",
        ]
    lines += [
        "",
        "Notes: BC is trained on the expert's (observation, action) pairs (driving: inverse bicycle "
        "kernel; games: the demonstrator's own, smaller action set, mapped to the agent's set only "
        "to act in the eMDP). PPO's x-axis is environment steps (= processed frames); BC is drawn "
        "as a line at its final return. Returns include the termination penalty of "
        f"the core (rule {report.get('penalty', 'last')!r}: 'held' charges a terminated "
        "episode, for every step left, the distance between its state held where it ended "
        "and the expert's state at that step; 'last' charged its last distance again).",
        "",
    ]
    return "\n".join(lines)


def plot(report: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(report["tasks"])
    columns = min(4, len(tasks))
    rows = int(np.ceil(len(tasks) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(4 * columns, 3.2 * rows), squeeze=False)
    styles = {
        "bc": ("tab:orange", "--"),
        "constant-velocity": ("tab:gray", ":"),
        "random": ("tab:red", ":"),
    }
    for ax, task in zip(axes.flat, tasks, strict=False):
        runs = report["tasks"][task]
        steps = np.array([p[0] for p in runs[0]["curve"]])
        values = np.array([[p[1] for p in r["curve"]] for r in runs])
        mean, std = values.mean(0), values.std(0)
        ax.plot(steps, mean, color="tab:blue", label="PPO (eMDP)")
        ax.fill_between(steps, mean - std, mean + std, color="tab:blue", alpha=0.2)
        for method, (colour, style) in styles.items():
            level = np.mean([r["train"][method]["return"] for r in runs])
            ax.axhline(level, color=colour, linestyle=style, label=method)
        ax.axhline(
            np.mean([r["train"]["expert-replay"]["return"] for r in runs]),
            color="k",
            lw=0.8,
            label="expert",
        )
        ax.set_title(task)
        ax.set_xlabel("frames")
        ax.set_ylabel("cumulative eMDP return")
    for ax in list(axes.flat)[len(tasks) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    _atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)


def _atomic(path: Path, write: Any) -> None:
    atomic_write(path, lambda tmp: write(str(tmp)))


def _write_text(path: Path, text: str) -> None:
    def write(tmp: str) -> None:
        Path(tmp).write_text(text)

    _atomic(path, write)


def parse(argv: list[str] | None) -> Args:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="CI size (a few minutes on 2 cores)")
    parser.add_argument("--seeds", type=int, help="number of seeds (default 3)")
    parser.add_argument("--out", help="output folder")
    parser.add_argument("--tasks", nargs="*", help="only these tasks: driving and/or game names")
    parser.add_argument("--ppo-steps", type=int, help="PPO frames per task and seed")
    parser.add_argument(
        "--task-steps", nargs="*", help="per-task PPO frames, task=steps (e.g. boxing=300000)"
    )
    parser.add_argument("--game-obs", choices=("frames", "objects"))
    parser.add_argument("--anneal-gamma", action="store_true", help="γ-annealing from 0 (Sec. 4)")
    parser.add_argument(
        "--device", help='torch device of PPO and BC (default "auto": CUDA when torch sees one)'
    )
    parser.add_argument(
        "--keep-from",
        nargs="+",
        help="comparison.json files whose other tasks are carried over into the report",
    )
    parser.add_argument(
        "--assemble", action="store_true", help="run no task: the report of the --keep-from files"
    )
    parser.add_argument(
        "--no-lane-features", action="store_true", help="driving observations without lane features"
    )
    ns = parser.parse_args(argv)
    changes = {
        key: value
        for key, value in (
            ("seeds", ns.seeds),
            ("out", ns.out),
            ("tasks", tuple(ns.tasks) if ns.tasks else None),
            ("ppo_steps", ns.ppo_steps),
            ("task_steps", tuple(ns.task_steps) if ns.task_steps else None),
            ("game_obs", ns.game_obs),
            ("anneal_gamma", ns.anneal_gamma or None),
            ("device", ns.device),
            ("keep_from", tuple(ns.keep_from) if ns.keep_from else None),
            ("assemble", ns.assemble or None),
            ("lane_features", False if ns.no_lane_features else None),
        )
        if value is not None
    }
    return Args.quick_mode(**changes) if ns.quick else replace(Args(), **changes)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    _torch_setup()
    from emdp_drive.games import GAMES, available_games

    ready = set(available_games())
    wanted = list(args.tasks) if args.tasks else ["driving", *GAMES]
    skipped = [name for name in wanted if name != "driving" and name not in ready]
    tasks = [name for name in wanted if name == "driving" or name in ready]
    if args.assemble:
        if not args.keep_from:
            raise SystemExit("--assemble: give the reports to assemble with --keep-from")
        tasks = []
    earlier = []
    for name in args.keep_from:  # read first: a wrong path fails before the hour of training
        path = Path(name)
        if not path.is_file():
            raise SystemExit(f"--keep-from: {path} is not a file (give a comparison.json)")
        earlier.append(json.loads(path.read_text()))
    started = time.perf_counter()
    flags = " ".join(sys.argv[1:]) if argv is None else " ".join(argv)
    report: dict[str, Any] = {
        "penalty": PENALTY_RULES[0],
        "args": asdict(args),
        "tasks": {},
        "skipped": skipped,
        "command": ("python benchmarks/paper_comparison.py " + flags).strip(),
    }
    budgets = task_budgets(args)
    unknown = sorted(set(budgets) - set(tasks))
    if unknown:
        raise SystemExit(f"--task-steps: {unknown} are not among the tasks run ({tasks})")
    out = Path(args.out)
    for task in tasks:
        runs = []
        task_args = replace(args, ppo_steps=budgets.get(task, args.ppo_steps))
        for seed in range(args.seeds):
            t0 = time.perf_counter()
            if task == "driving":
                run = run_driving(task_args, seed)
            else:
                run = run_game(task_args, task, seed)
            run["ppo_steps"] = task_args.ppo_steps
            runs.append(run)
            print(
                f"{task:<10} seed {seed}: PPO {run['train']['ppo']['return']:10.1f}  BC "
                f"{run['train']['bc']['return']:10.1f}  constant {run['train']['constant-velocity']['return']:10.1f}  "
                f"({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
            if task == "driving" and seed == 0:
                print(f"driving logs: {run['source']}", flush=True)
        report["tasks"][task] = runs
        # the tasks so far, so a run cut short keeps what it finished
        _write_text(out / "comparison.partial.json", json.dumps(report, indent=1, default=float))
    report["seconds"] = time.perf_counter() - started
    report["kept"] = {}
    carried: dict[str, Any] = {}
    for other in earlier:
        for task, runs in other["tasks"].items():
            if task in report["tasks"] or task in carried:
                continue
            carried[task] = runs
            report["kept"][task] = other.get("kept", {}).get(task) or {
                "command": other.get("command", ""),
                "ppo_steps": runs[0].get("ppo_steps", other["args"]["ppo_steps"]),
                "seconds": other.get("seconds", float("nan")),
            }
    if carried:
        order = ["driving", *GAMES]
        merged = {**carried, **report["tasks"]}
        report["tasks"] = {t: merged[t] for t in sorted(merged, key=order.index)}
    report["machine"] = {
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "torch_threads": 1,
        "device": torch_device(args.device),
    }
    _write_text(out / "comparison.json", json.dumps(report, indent=1, default=float))
    _write_text(out / "comparison.md", markdown(report))
    plot(report, out / "comparison.png")
    (out / "comparison.partial.json").unlink(missing_ok=True)
    print(markdown(report))
    print(f"wrote {out}/comparison.{{md,json,png}} in {report['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
