"""`make demo`: record driving logs, train PPO on the eMDP by the library's recipe, compare it
with BC, constant velocity and IDM on a held-out log, and write a report to ``out/demo/``.

Steps (26 s on 2 idle cores once the batched step is compiled, measured December 22 with
``time python examples/demo.py``; a first run without numba's cache compiles it first, about
35 s more, as a phase of its own that says so; ``emdp-drive compile``, which ``make`` runs at
install, does it ahead). One bar, with its ETA, covers the whole run: its total is the planned
work of every phase (:func:`plan`: logs, evaluation episodes, PPO timesteps really trained,
policies scored, each weighted by its measured seconds), its description names the phase that
runs, and the report ends with each phase's time:

1. record three SUMO ``highway`` logs (train, validation, held out); without SUMO, synthetic
   ``lane_change_log`` logs (the output says so);
2. print the reference policies' returns on the training eMDP (expert replay, IDM, constant
   velocity, random);
3. train PPO by :func:`~emdp_drive.baselines.recipe.train_driving_ppo` (a residual on IDM,
   checkpoints scored on the validation log) and BC on the same demonstrations;
4. evaluate everything on the held-out log and write ``report.md`` (table and what it says),
   ``curve.png`` (PPO's validation ADE along training against BC, CV and IDM) and ``ppo.gif``
   (the PPO ego in green, the logged expert as a red ghost);
5. score the saved model on the packaged suite ``basic`` (what ``emdp-drive eval --policy
   out/demo/ppo.zip --suite basic`` reports) beside IDM and expert replay, and say in the report
   which of its scenes the model was not trained on and why it fails them (a few seconds);
6. Pong: PPO on the eMDP of 10 demonstrations against BC on the same demonstrations
   (``--game-steps``, 0 skips it).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from emdp_drive._atomic import atomic_write
from emdp_drive._media import frame_ms_for, write_gif
from emdp_drive._progress import Phase, PlannedBar
from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines.reference import reference_policies
from emdp_drive.log_replay import DrivingLog
from emdp_drive.observation import ObservationConfig
from emdp_drive.render import TopDownView

DEFAULT_OUT = Path("out/demo")
GIF_VIEW = TopDownView(width_px=800, height_px=400, min_span_m=80.0, max_length_m=100.0)
"""The frames of ``ppo.gif``: as large as the evaluation report's clips."""
PPO_RECIPE = {"num_envs": 16, "checkpoints": 5}
"""The driving recipe's settings here besides ``steps`` (``--ppo-steps``)."""
REFERENCES = 4
"""Reference policies on a driving eMDP (expert replay, IDM, constant velocity, random)."""
HELD_OUT_POLICIES = 6
"""Policies scored on the held-out log (PPO selected and last, BC and the references)."""
GAME_ENVS, GAME_N_STEPS = 4, 256
"""Pong's PPO: envs and rollout steps per env (``make_ppo``'s default)."""
GAME_POLICIES = 5
"""Policies scored on Pong (PPO, BC and the game's references: expert replay, constant
velocity, random)."""

SECONDS = {
    "logs": 0.3,
    "references": 0.014,
    "PPO": 1.44e-4,
    "BC": 1.8,
    "held-out": 0.05,
    "gif": 2.4,
    "curve": 0.2,
    "suite": 0.17,
    "Pong PPO": 3.1e-4,
    "Pong BC": 0.9,
    "Pong evaluation": 0.24,
}
"""Seconds per unit of each phase (a log, an episode, a PPO timestep, a policy scored): the
phases' times at the end of ``report.md`` in a 24 s run, December 22, on 2 cores with one other
job running. They weigh each phase's units on the one bar; its ETA comes from the rate it
measures, so on a slower machine only their ratios matter."""


def plan(args: argparse.Namespace, stale: Sequence[str] = ()) -> list[Phase]:
    """The demo's phases, their units of work (logs, episodes, PPO timesteps really trained,
    policies scored) and each unit's weight (:data:`SECONDS`), before any of it runs: the
    total of its one progress bar. ``stale``: the :data:`emdp_drive.warmup.GROUPS` numba's
    cache lacks (``driving``), whose compilation is then a first phase of its own, weighed by
    its measured seconds; Pong's few seconds of compiling, if any, are part of its phase."""
    from emdp_drive import warmup
    from emdp_drive.baselines.recipe import DrivingRecipe, planned_timesteps

    recipe = DrivingRecipe(steps=args.ppo_steps, **PPO_RECIPE)
    phases = []
    if stale:
        seconds = sum(warmup.GROUPS[name].seconds for name in stale)
        phases.append(Phase("compiling the batched step (first run only)", 1, seconds))
    phases += [
        Phase("recording the SUMO logs", 3, SECONDS["logs"]),
        Phase("reference policies", REFERENCES * args.episodes, SECONDS["references"]),
        Phase("PPO (eMDP)", recipe.timesteps_trained, SECONDS["PPO"]),
        Phase("BC", 1, SECONDS["BC"]),
        Phase("held-out log", HELD_OUT_POLICIES, SECONDS["held-out"]),
        Phase("ppo.gif", 1, SECONDS["gif"]),
        Phase("curve.png", 3, SECONDS["curve"]),
        Phase("packaged suite", 3, SECONDS["suite"]),
    ]
    if args.game_steps > 0:
        rollout = GAME_ENVS * GAME_N_STEPS
        pong = planned_timesteps(args.game_steps, args.game_steps, rollout)
        phases += [
            Phase("Pong PPO", pong, SECONDS["Pong PPO"]),
            Phase("Pong BC", 1, SECONDS["Pong BC"]),
            Phase("Pong evaluation", GAME_POLICIES, SECONDS["Pong evaluation"]),
        ]
    return phases


def _logs(seed: int, duration: float, bar: PlannedBar) -> tuple[list[DrivingLog], str]:
    """(train, validation, held-out) logs of SUMO seeds seed, seed + 1, seed + 2."""
    try:
        from emdp_drive.baselines.training import driving_logs

        seeds = [seed, seed + 1, seed + 2]
        logs, source = driving_logs(
            "highway", seeds, duration=duration, each=lambda _log: bar.update()
        )
        return logs, source
    except ImportError as exc:  # sources.sumo or SB3 missing
        from emdp_drive.synthetic import lane_change_log

        source = f"synthetic lane_change_log (emdp_drive.sources.sumo not importable: {exc})"
        return [lane_change_log(seed=seed + k, duration=duration) for k in range(3)], source


def _table(rows: dict[str, dict[str, float]], episodes: int) -> str:
    lines = [
        "| policy | mean return | std | ADE [m] | collision rate | divergence rate |",
        "|---|---|---|---|---|---|",
    ]
    for name, s in rows.items():
        lines.append(
            f"| {name} | {s['return']:.1f} | {s['return_std']:.1f} | {s['ade']:.2f} | "
            f"{s['collision_rate']:.2f} | {s['divergence_rate']:.2f} |"
        )
    return "\n".join(lines) + f"\n\n({episodes} held-out episodes)\n"


def _atomic(path: Path, write: Any) -> None:
    atomic_write(path, lambda tmp: write(str(tmp)))


def _game_section(args: argparse.Namespace, bar: PlannedBar) -> str:
    """Pong on object states: PPO on the eMDP against BC on the same 10 demonstrations (the
    paper's Fig. 2 in miniature); prints and returns a markdown section."""
    from emdp_drive.baselines import training as tr
    from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs
    from emdp_drive.games import record_demonstrations

    bar.start("Pong PPO")
    recording = record_demonstrations("pong", n=10, max_len=300, seed=args.seed)
    env = tr.game_env("pong", recording, seed=args.seed, obs="objects")
    venv = tr.game_vec_env("pong", recording, GAME_ENVS, seed=args.seed, obs="objects")
    bar.write(f"\nPong: PPO for {args.game_steps} steps on the eMDP of 10 demonstrations, and BC")
    model = tr.make_ppo(venv, seed=args.seed, n_steps=GAME_N_STEPS)
    model.learn(args.game_steps, callback=tr.ProgressBar(bar=bar))
    bar.start("Pong BC")
    bc = BehaviourCloning.for_env(env, BCConfig(seed=args.seed))
    bc.fit(*expert_pairs(env))
    bar.update()
    bar.start("Pong evaluation")
    pins = ev.evaluation_pins(env)
    policies = {"PPO (eMDP)": model, "BC": bc, **reference_policies(env, args.seed)}
    returns = {}
    for name, policy in policies.items():
        returns[name] = ev.summarise(ev.run_episodes(policy, env, pins))["return"]
        bar.update()
    lines = ["| policy | eMDP return (0 = expert) |", "|---|---:|"]
    lines += [f"| {name} | {value:.0f} |" for name, value in returns.items()]
    verdict = (
        f"PPO on the eMDP {'beats' if returns['PPO (eMDP)'] > returns['BC'] else 'does not beat'} "
        f"BC on Pong ({returns['PPO (eMDP)']:.0f} against {returns['BC']:.0f}, "
        f"{len(pins)} demonstrations)."
    )
    table = "\n".join(lines)
    bar.write(table + "\n" + verdict)
    return f"\n## Pong\n\n{table}\n\n{verdict}\n"


def curve_figure(
    curve: list[tuple[int, float]], references: dict[str, float], window: int
) -> tuple[Any, list[str]]:
    """``curve.png``: PPO's validation ADE [m] at each checkpoint (steps [frames]) against the
    references' ADE [m] (BC, IDM, constant velocity: horizontal lines).

    The y-range fits the curve, padded to a span of at least 10 % of its highest value, and the
    references within one such span of it; a reference farther away is not a legend entry of
    a line out of sight but a note with an arrow and its value at the top (or bottom) edge. Returns the
    matplotlib figure (no pyplot state) and the names drawn off scale.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    styles = {"BC": ("--", "tab:orange"), "IDM": ("-", "tab:green")}
    steps, values = zip(*curve, strict=True)
    low, high = min(values), max(values)
    span = max(high - low, 0.1 * high, 1e-3)
    shown = {
        n: v for n, v in references.items() if np.isfinite(v) and low - span <= v <= high + span
    }
    off_scale = [n for n in references if n not in shown]
    low, high = min(low, *shown.values()), max(high, *shown.values())
    middle, half = 0.5 * (low + high), 0.5 * max(high - low, span)
    figure = Figure(figsize=(6.4, 3.6), dpi=100)
    ax = figure.add_subplot()
    ax.plot(steps, values, marker="o", label="PPO (eMDP), residual on IDM")
    for name, value in shown.items():
        style, colour = styles.get(name, (":", "gray"))
        ax.axhline(value, linestyle=style, color=colour, label=f"{name} ({value:.2f} m)")
    ax.set_ylim(middle - 1.4 * half, middle + 1.4 * half)
    above = [n for n in off_scale if not references[n] < low]
    below = [n for n in off_scale if references[n] < low]
    for arrow, names, y, va, step in (
        (1.0, above, 0.97, "top", -0.075),
        (0.0, below, 0.03, "bottom", 0.075),
    ):
        for k, name in enumerate(names):
            ax.text(
                0.98,
                y + k * step,
                f"{'↑' if arrow else '↓'} {name}: {references[name]:.2f} m (off scale)",
                transform=ax.transAxes,
                ha="right",
                va=va,
                fontsize=8,
                color="0.25",
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.7", "alpha": 0.9},
            )
    ax.set_xlabel("PPO steps (frames)")
    ax.set_ylabel(f"validation ADE [m]\n({window}-step episodes; lower is better)", fontsize=9)
    ax.set_title("PPO's validation ADE along training, against the references", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    figure.tight_layout()
    return figure, off_scale


def _why(result: Any) -> str:
    """What broke in one suite scenario, from its metrics, in a few words."""
    m, failed = result.metrics, {c.metric for c in result.failures}
    if not failed:
        return "passes"
    words = []
    if m["collided"]:
        words.append(f"collides at t = {m['collision_time']:.1f} s")
    if "progress" in failed:
        rollout = result.rollout
        last = int(np.flatnonzero(rollout.valid[0])[-1])
        words.append(
            f"falls behind ({m['progress']:.0%} of the logged progress; ends at "
            f"{rollout.ego[0, last, 3]:.1f} m/s, the logged ego at {rollout.expert[0, last, 3]:.1f} m/s)"
        )
    if "max_lateral_deviation" in failed:
        words.append(f"leaves the logged line by up to {m['max_lateral_deviation']:.1f} m")
    if not words:
        words.append(f"drifts {m['ade']:.1f} m from the logged ego on average")
    return "; ".join(words)


def suite_section(
    model: Any,
    trained_on: set[str],
    window_s: float,
    suite: str = "basic",
    each: Any = None,
) -> tuple[str, dict[str, Any]]:
    """The report's section on the packaged ``suite``: the model (a saved file, a policy or a
    reference policy's name) beside IDM
    (its base policy) and expert replay, which scenes it was not trained on (``trained_on``:
    the training logs' ``metadata['scenario']``) and why it fails them. ``each()`` is called
    after each of the three evaluations (a progress bar's step). Returns the markdown and
    the three reports by name."""
    from emdp_drive.evaluation import evaluate, load_suite
    from emdp_drive.layout import load_policy

    saved = isinstance(model, (str, Path)) and Path(model).suffix in (".zip", ".pt")
    policy = load_policy(model) if saved else model
    reports = {}
    for name, actor in (("PPO", policy), ("IDM", "idm"), ("expert replay", "expert")):
        reports[name] = evaluate(actor, suite)
        if each is not None:
            each()
    scenes = {s.name: s.log.metadata.get("scenario", s.name) for s in load_suite(suite).scenarios}
    ppo, idm, expert = (reports[k] for k in ("PPO", "IDM", "expert replay"))
    lines = [
        "| scenario | scene in training logs | scored over [s] | PPO ADE [m] | IDM ADE [m] | "
        "expert replay ADE [m] | what the PPO ego does |",
        "|---|---|---:|---:|---:|---:|---|",
    ]
    for r in ppo.results:
        scene = scenes.get(r.name, r.name)
        lines.append(
            f"| {r.name} | {'yes' if scene in trained_on else 'no'} ({scene}) | "
            f"{r.metrics['duration']:.1f} | {r.metrics['ade']:.2f} | "
            f"{idm[r.name].metrics['ade']:.2f} | {expert[r.name].metrics['ade']:.2f} | {_why(r)} |"
        )
    unseen = [r.name for r in ppo.results if scenes.get(r.name) not in trained_on]
    limit = next((c.limit for r in ppo.results for c in r.checks if c.metric == "ade"), None)
    gap = max(abs(r.metrics["ade"] - idm[r.name].metrics["ade"]) for r in ppo.results)
    durations = [r.metrics["duration"] for r in ppo.results]
    passed = len(ppo.results) - len(ppo.failed)
    text = (
        f"\n## The packaged suite `{suite}`\n\n"
        f"`emdp-drive eval --policy ppo.zip --suite {suite}` scores this model on the packaged "
        f"regression suite: {passed}/{len(ppo.results)} scenarios pass. The suite tests what the "
        "demo did not train:\n\n" + "\n".join(lines) + "\n\n"
        f"- **Other roads.** The model was trained on SUMO `{', '.join(sorted(trained_on)) or '-'}` "
        f"only; {len(unseen)} of the {len(ppo.results)} scenarios "
        f"({', '.join(unseen) or 'none'}) are scenes it never saw.\n"
        f"- **Longer episodes, tighter limits.** Training and the held-out table use "
        f"{window_s:.0f} s episodes; the suite scores each ego over its whole presence "
        f"({min(durations):.0f}-{max(durations):.0f} s)"
        + (f" against ADE <= {limit:g} m" if limit is not None else "")
        + f", a limit meant for replaying the logged ego (expert replay passes "
        f"{len(expert.results) - len(expert.failed)}/{len(expert.results)}).\n"
        f"- **A residual on IDM.** PPO's ADE is within {gap:.2f} m of IDM's on every scenario: "
        "the short run keeps it close to its base, so it fails where IDM fails. That IDM "
        "(`IDMPolicy`, `desired_speed='hold'`) keeps its speed unless it must brake, so once "
        "stopped behind the leader it does not drive on again (stop_and_go above).\n"
    )
    return text, reports


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The demo's options (``--help`` lists them)."""
    parser = argparse.ArgumentParser(prog="python examples/demo.py", description=__doc__)
    parser.add_argument("--episodes", type=int, default=20, help="episodes per reference policy")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--ppo-steps", type=int, default=40_000, help="PPO training steps")
    parser.add_argument("--duration", type=float, default=40.0, help="seconds per log")
    parser.add_argument("--window", type=int, default=100, help="evaluation episode length [steps]")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="report folder")
    parser.add_argument(
        "--game-steps", type=int, default=20_000, help="PPO steps on Pong (0 skips the game)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    started = time.perf_counter()
    print("loading torch and SB3 ...", flush=True)
    import torch

    torch.set_num_threads(1)
    from emdp_drive import warmup
    from emdp_drive.baselines import training as tr
    from emdp_drive.baselines.bc import BCConfig, BehaviourCloning, expert_pairs
    from emdp_drive.baselines.recipe import DrivingRecipe, ValidationScorer, train_driving_ppo

    stale = warmup.stale(["driving"])
    phases = plan(args, stale)
    bar = PlannedBar(phases, enabled=not args.no_progress)
    if stale:
        bar.start(phases[0].name)
        bar.write(
            f"compiling {warmup.GROUPS['driving'].what} once (about "
            f"{warmup.GROUPS['driving'].seconds:.0f} s on 2 cores; later runs load it from "
            "numba's cache; `emdp-drive compile` does it ahead, make runs it at install)"
        )
        warmup.warm_up(stale, say=None)

    bar.start("recording the SUMO logs")
    (train_log, val_log, held_log), source = _logs(args.seed, args.duration, bar)
    say = bar.write
    say(f"logs: {source}")
    say(
        f"training log: {train_log.num_vehicles} vehicles, {train_log.duration:.1f} s at "
        f"dt = {train_log.dt} s; every vehicle present for 4 s or more is an ego"
    )
    bar.start("reference policies")
    egos = tr.longest_present(train_log, 10**6, min_steps=40)
    task = {"kernel": tr.highway_kernel(train_log), "observation": ObservationConfig()}
    env = tr.driving_env(train_log, ego=egos, seed=args.seed, **task)
    demos = env.unwrapped.task.demos
    say(
        f"eMDP: {demos.num_episodes} demonstrations, {demos.num_start_pairs()} start states; "
        "reward = -||(dx, dy, 20 dheading, dspeed)|| per step\n"
    )
    say(f"the reference policies on the training eMDP ({args.episodes} episodes each)")
    say(f"{'policy':<20}{'mean return':>14}{'std':>10}{'ADE [m]':>10}{'collisions':>12}")
    rng = np.random.default_rng(args.seed)
    pins = [
        (int(e), int(rng.integers(0, demos.lengths[e] - 1)))
        for e in rng.integers(0, demos.num_episodes, args.episodes)
    ]
    for name, policy in reference_policies(env, args.seed).items():
        results = ev.run_episodes(policy, env, pins, max_steps=args.window)
        summary = ev.summarise(results)
        bar.update(args.episodes)
        say(
            f"{name:<20}{summary['return']:>14.2f}{summary['return_std']:>10.2f}"
            f"{summary['ade']:>10.2f}{sum(r.collided for r in results):>9}/{args.episodes}"
        )

    bar.start("PPO (eMDP)")
    say(f"\ntraining PPO for {args.ppo_steps} steps (residual on IDM) and BC")
    validation = ValidationScorer(
        [val_log], tr.longest_present(val_log, 10**6, 20), task, args.window
    )
    recipe = DrivingRecipe(steps=args.ppo_steps, **PPO_RECIPE)
    trained = train_driving_ppo(
        [train_log],
        validation,
        ego=egos,
        task_kwargs=task,
        recipe=recipe,
        seed=args.seed,
        progress=bar,
    )
    bar.start("BC")
    observations, actions = expert_pairs(env)
    bc = BehaviourCloning.for_env(env, BCConfig(seed=args.seed))
    bc.fit(observations, actions)
    args.out.mkdir(parents=True, exist_ok=True)
    trained.save(args.out / "ppo.zip")  # with its layout: emdp-drive eval --policy ppo.zip
    bc.save(args.out / "bc.pt", layout=env)
    bar.update()

    bar.start("held-out log")
    held_env = tr.driving_env(
        held_log,
        ego=tr.longest_present(held_log, 10**6, min_steps=40),
        seed=args.seed,
        render_mode="rgb_array",
        view=GIF_VIEW,
        **task,
    )
    held = ValidationScorer([held_log], tr.longest_present(held_log, 10**6, 40), task, args.window)
    references = reference_policies(held_env, args.seed)
    policies = {
        "PPO (eMDP, selected)": trained.policy,
        "PPO (eMDP, last)": trained.last,
        "BC": bc,
        "IDM": references["idm"],
        "constant velocity": references["constant-velocity"],
        "random": references["random"],
    }
    rows = {}
    for name, policy in policies.items():
        rows[name] = held(policy)
        bar.update()
    table = _table(rows, len(held.pins))
    ade = {name: row["ade"] for name, row in rows.items()}
    ppo_ade, last_ade = ade["PPO (eMDP, selected)"], ade["PPO (eMDP, last)"]
    verdict = (
        f"On the held-out log PPO's last policy has ADE {last_ade:.2f} m against BC's "
        f"{ade['BC']:.2f} m, constant velocity's {ade['constant velocity']:.2f} m and IDM's "
        f"{ade['IDM']:.2f} m: {'below' if last_ade < ade['BC'] else 'above'} BC, "
        f"{'below' if last_ade < ade['constant velocity'] else 'above'} constant velocity and "
        f"{'below' if last_ade < ade['IDM'] else 'above'} IDM. The validation log chose the "
        f"checkpoint at step {trained.selected_step} (0 = IDM itself; ADE {ppo_ade:.2f} m): "
        + (
            "PPO starts at IDM and its updates did not improve on it in this short run (the "
            "full comparison, docs/results/driving/, selects a later checkpoint in 12 of 12 "
            "runs, with 200k steps on more logs)."
            if trained.selected_step == 0
            else "PPO's updates improved on IDM on the validation log."
        )
    )
    say("\nheld-out log:\n" + table + "\n" + verdict)

    bar.start("ppo.gif")
    frames: list[np.ndarray] = []
    held_pins = ev.evaluation_pins(held_env, window=args.window, limit=1)
    ev.run_episodes(trained.last, held_env, held_pins, max_steps=args.window, frames=frames)
    write_gif(args.out / "ppo.gif", frames[::2], frame_ms=frame_ms_for(train_log.dt, 2))
    bar.update()
    bar.start("curve.png")
    references = {}
    for name in ("BC", "IDM", "constant velocity"):
        references[name] = validation(policies[name])["ade"]
        bar.update()
    figure, _ = curve_figure(list(trained.curve), references, args.window)
    _atomic(args.out / "curve.png", lambda tmp: figure.savefig(tmp, format="png"))

    bar.start("packaged suite")
    trained_on = {str(log.metadata.get("scenario")) for log in (train_log, val_log)}
    suite_text, _ = suite_section(
        args.out / "ppo.zip", trained_on, args.window * train_log.dt, each=bar.update
    )
    say(suite_text)
    game_text = _game_section(args, bar) if args.game_steps > 0 else ""
    bar.close()
    phase_times = ", ".join(f"{name} {seconds:.1f} s" for name, seconds in bar.seconds.items())
    report = (
        "# emdp_drive demo\n\n"
        f"Logs: {source}. Trained PPO for {args.ppo_steps} steps on the eMDP of the training log "
        "(as a residual on IDM, checkpoints scored on a validation log) and BC on the same "
        f"demonstrations; evaluated on a held-out log in {args.window}-step episodes (ADE = mean "
        "ego-to-expert distance; divergence = more than 5 m away).\n\n"
        + table
        + "\n"
        + verdict
        + "\n\n![validation ADE along training](curve.png)\n\n"
        + "![PPO with the logged expert as a ghost](ppo.gif)\n"
        + suite_text
        + game_text
        + f"\nRuntime: {time.perf_counter() - started:.0f} s ({phase_times}).\n"
    )
    _atomic(args.out / "report.md", lambda tmp: Path(tmp).write_text(report))
    print(f"wrote {args.out}/report.md, curve.png, ppo.gif, ppo.zip, bc.pt")
    print(f"Runtime: {time.perf_counter() - started:.0f} s ({phase_times})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
