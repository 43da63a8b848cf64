"""`make demo`: build a log, run reference policies through `EgoReplayEnv`, print their returns."""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np

from .env import EgoReplayEnv
from .log_replay import DrivingLog
from .synthetic import lane_change_log

Policy = Callable[[EgoReplayEnv, np.ndarray], np.ndarray]


def run_policy(
    env: EgoReplayEnv, policy: Policy, episodes: int, seed: int
) -> tuple[list[float], int, list[int]]:
    """Roll ``policy(env, obs)`` for ``episodes`` episodes; returns, collisions, episode lengths."""
    returns, lengths, collisions = [], [], 0
    obs, _ = env.reset(seed=seed)
    for _ in range(episodes):
        total, steps = 0.0, 0
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(env, obs))
            total += reward
            steps += 1
            if terminated or truncated:
                collisions += int(info["termination_terms"].get("collision", False))
                break
        returns.append(total)
        lengths.append(steps)
        obs, _ = env.reset()
    return returns, collisions, lengths


def reference_policies(seed: int) -> dict[str, Policy]:
    """Expert replay (tracks the log through the inverse kernel), constant velocity, random."""
    rng = np.random.default_rng(seed)
    return {
        "expert-replay": lambda env, obs: env.expert_action(),
        "constant-velocity": lambda env, obs: np.zeros(2, np.float32),
        "random": lambda env, obs: rng.uniform(-1, 1, 2).astype(np.float32),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m emdp_drive.demo", description=__doc__)
    parser.add_argument("--episodes", type=int, default=20, help="episodes per policy")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    log: DrivingLog = lane_change_log(seed=args.seed, duration=40.0)
    print(
        f"log: {log.num_vehicles} vehicles, {log.duration:.1f} s at dt = {log.dt} s "
        f"({log.metadata['source']}); every vehicle is an ego candidate"
    )
    env = EgoReplayEnv(log, ego="all", seed=args.seed)
    print(
        f"eMDP: {env.task.demos.num_episodes} demonstrations, "
        f"{env.task.demos.num_start_pairs()} start states; reward = -||ego - expert|| [m] per step; "
        "collision ends an episode\n"
    )
    print(f"{'policy':<20}{'mean return':>14}{'std':>10}{'mean length':>14}{'collisions':>12}")
    for name, policy in reference_policies(args.seed).items():
        returns, collisions, lengths = run_policy(env, policy, args.episodes, args.seed)
        print(
            f"{name:<20}{np.mean(returns):>14.2f}{np.std(returns):>10.2f}"
            f"{np.mean(lengths):>14.1f}{collisions:>9}/{args.episodes}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
