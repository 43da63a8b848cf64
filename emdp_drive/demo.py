"""`make demo`: record a driving log, train PPO on its eMDP, compare it with BC and constant
velocity on a held-out log, and write a small report to ``out/demo/``.

Steps (a few minutes on 2 cores):

1. record two SUMO ``highway`` logs (one to train on, one held out); without SUMO, two
   synthetic ``lane_change_log`` logs (the output says so);
2. print the reference policies' returns on the training eMDP (expert replay, constant
   velocity, random);
3. train PPO for ``--ppo-steps`` steps and BC on the same demonstrations;
4. evaluate everything on the held-out log and write ``report.md`` (table), ``returns.png``
   (PPO's learning curve against the references) and ``ppo.gif`` (the PPO ego in green, the
   logged expert as a red ghost).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import atomic_write
from .baselines import evaluation as ev
from .baselines.reference import reference_policies
from .env import ObservationConfig
from .log_replay import DrivingLog

DEFAULT_OUT = Path("out/demo")


def _logs(seed: int, duration: float) -> tuple[DrivingLog, DrivingLog, str]:
    try:
        from .baselines.training import driving_logs

        (train,), source = driving_logs("highway", [seed], duration=duration)
        (held,), _ = driving_logs("highway", [seed + 1], duration=duration)
        return train, held, source
    except ImportError as exc:  # sources.sumo or SB3 missing
        from .synthetic import lane_change_log

        source = f"synthetic lane_change_log (emdp_drive.sources.sumo not importable: {exc})"
        return (
            lane_change_log(seed=seed, duration=duration),
            lane_change_log(seed=seed + 1, duration=duration),
            source,
        )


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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m emdp_drive.demo", description=__doc__)
    parser.add_argument("--episodes", type=int, default=20, help="episodes per reference policy")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--ppo-steps", type=int, default=30_000, help="PPO training steps")
    parser.add_argument("--duration", type=float, default=40.0, help="seconds per log")
    parser.add_argument("--window", type=int, default=100, help="evaluation episode length [steps]")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="report folder")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    from .baselines import training as tr
    from .baselines.bc import BCConfig, BehaviourCloning, expert_pairs

    started = time.perf_counter()
    train_log, held_log, source = _logs(args.seed, args.duration)
    print(f"logs: {source}")
    print(
        f"training log: {train_log.num_vehicles} vehicles, {train_log.duration:.1f} s at "
        f"dt = {train_log.dt} s; every vehicle present for 4 s or more is an ego candidate"
    )
    egos = tr.longest_present(train_log, 10**6, min_steps=40)
    kernel = tr.highway_kernel(train_log)
    observation = ObservationConfig(lane_features=True)  # SUMO logs carry their lanes
    env = tr.driving_env(
        train_log, ego=egos, kernel=kernel, seed=args.seed, observation=observation
    )
    demos = env.unwrapped.task.demos
    print(
        f"eMDP: {demos.num_episodes} demonstrations, {demos.num_start_pairs()} start states; "
        "reward = -||ego - expert|| [m] per step\n"
    )
    print(f"{'policy':<20}{'mean return':>14}{'std':>10}{'mean length':>14}{'collisions':>12}")
    rng = np.random.default_rng(args.seed)
    pins = [
        (int(e), int(rng.integers(0, demos.lengths[e] - 1)))
        for e in rng.integers(0, demos.num_episodes, args.episodes)
    ]
    for name, policy in reference_policies(env, args.seed).items():
        results = ev.run_episodes(policy, env, pins, max_steps=args.window)
        returns = [r.ret for r in results]
        print(
            f"{name:<20}{np.mean(returns):>14.2f}{np.std(returns):>10.2f}"
            f"{np.mean([r.length for r in results]):>14.1f}"
            f"{sum(r.collided for r in results):>9}/{args.episodes}"
        )

    print(f"\ntraining PPO for {args.ppo_steps} steps and BC on the same demonstrations ...")
    curve_pins = ev.evaluation_pins(env, window=args.window)[:15]

    def curve_eval(model: Any) -> float:
        return ev.summarise(ev.run_episodes(model, env, curve_pins, max_steps=args.window))[
            "return"
        ]

    venv = tr.driving_vec_env(
        train_log, 4, seed=args.seed, ego=egos, kernel=kernel, window=20, observation=observation
    )
    # narrow exploration: with e^-1 the learned mean action drifts (benchmarks/paper_comparison.py)
    ppo = tr.make_ppo(venv, seed=args.seed, policy_kwargs={"log_std_init": -2.5})
    curve = tr.LearningCurveCallback(curve_eval, every=max(args.ppo_steps // 5, 1))
    ppo.learn(args.ppo_steps, callback=[curve, tr.ProgressBar("PPO (eMDP)")])
    observations, actions = expert_pairs(env)
    bc = BehaviourCloning.for_env(env, BCConfig(seed=args.seed))
    bc.fit(observations, actions)
    args.out.mkdir(parents=True, exist_ok=True)
    tr.save_model(ppo, args.out / "ppo.zip")
    bc.save(args.out / "bc.pt")

    held_env = tr.driving_env(
        held_log,
        ego=tr.longest_present(held_log, 10**6, min_steps=40),
        kernel=kernel,
        seed=args.seed,
        render_mode="rgb_array",
        observation=observation,
    )
    held_pins = ev.evaluation_pins(held_env, window=args.window, limit=40)
    policies = {"PPO (eMDP)": ppo, "BC": bc, **reference_policies(held_env, args.seed)}
    rows = {
        name: ev.summarise(ev.run_episodes(p, held_env, held_pins, max_steps=args.window))
        for name, p in policies.items()
    }
    table = _table(rows, len(held_pins))
    print("\nheld-out log:\n" + table)

    frames: list[np.ndarray] = []
    ev.run_episodes(ppo, held_env, held_pins[:1], max_steps=args.window, frames=frames)
    import imageio.v2 as imageio
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _atomic(
        args.out / "ppo.gif",
        lambda tmp: imageio.mimsave(tmp, frames[::2], format="GIF", duration=0.2),
    )
    fig, ax = plt.subplots(figsize=(6, 3.5))
    steps, values = zip(*curve.curve, strict=True)
    ax.plot(steps, values, marker="o", label="PPO (eMDP), training log")
    for name, style in (("constant-velocity", ":"), ("expert-replay", "-")):
        level = curve_eval(reference_policies(env, args.seed)[name])
        ax.axhline(level, linestyle=style, color="gray", label=name)
    ax.axhline(curve_eval(bc), linestyle="--", color="tab:orange", label="BC")
    ax.set_xlabel("PPO steps (frames)")
    ax.set_ylabel(f"eMDP return per {args.window}-step episode")
    ax.legend(fontsize=8)
    fig.tight_layout()
    _atomic(args.out / "returns.png", lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)
    report = (
        "# emdp_drive demo\n\n"
        f"Logs: {source}. Trained PPO for {args.ppo_steps} steps on the eMDP of the training log "
        f"and BC on the same demonstrations; evaluated on a held-out log in {args.window}-step "
        "episodes (ADE = mean ego-to-expert distance; divergence = more than 5 m away).\n\n"
        + table
        + "\n![learning curve](returns.png)\n\n![PPO with the expert ghost](ppo.gif)\n"
        + f"\nRuntime: {time.perf_counter() - started:.0f} s.\n"
    )
    _atomic(args.out / "report.md", lambda tmp: Path(tmp).write_text(report))
    print(f"wrote {args.out}/report.md, returns.png, ppo.gif, ppo.zip, bc.pt")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
