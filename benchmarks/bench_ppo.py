"""End-to-end SB3 PPO throughput: our vec env against CartPole-v1 and highway-fast-v0.

The same PPO settings (``MlpPolicy``, 8 envs, ``n_steps=128``, ``batch_size=256``,
``n_epochs=4``, CPU, one torch thread) train on each env in this one run. CartPole is SB3's
own ceiling here (its env costs almost nothing), so ``ours / CartPole`` says how much of the
training time our env still takes; ``ours / highway-env`` is the speed-up a highway-env user sees.

    python benchmarks/bench_ppo.py                 # full: 32k steps (highway-env: 2k)
    python benchmarks/bench_ppo.py --quick         # 8k steps (highway-env: 1k)
    python benchmarks/bench_ppo.py --json out/bench_ppo.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np


def ppo_rate(make_env, timesteps: int) -> float:
    """Env-steps/s of ``PPO.learn(timesteps)`` after a short warm-up (first update, compile)."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    env = make_env()
    model = PPO(
        "MlpPolicy", env, n_steps=128, batch_size=256, n_epochs=4, seed=0, device="cpu", verbose=0
    )
    model.learn(128 * env.num_envs)  # warm-up: allocation, numba compile, first update
    start = time.perf_counter()
    model.learn(timesteps, reset_num_timesteps=False)
    return timesteps / (time.perf_counter() - start)


def make_ours():
    from bench_step import TERMS, benchmark_log

    from emdp_drive.envs import EgoReplayVecEnv

    return EgoReplayVecEnv(benchmark_log(), num_envs=8, ego="all", seed=0, **TERMS)


def make_cartpole():
    from stable_baselines3.common.env_util import make_vec_env

    return make_vec_env("CartPole-v1", n_envs=8, seed=0)


def make_highway():
    import highway_env  # noqa: F401  (registers the envs)
    from stable_baselines3.common.env_util import make_vec_env

    return make_vec_env("highway-fast-v0", n_envs=8, seed=0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--no-highway", action="store_true")
    args = parser.parse_args(argv)
    steps = 8192 if args.quick else 32768
    rates = {
        "EgoReplayVecEnv (ours)": ppo_rate(make_ours, steps),
        "CartPole-v1": ppo_rate(make_cartpole, steps),
    }
    if not args.no_highway:
        rates["highway-fast-v0"] = ppo_rate(make_highway, 1024 if args.quick else 2048)
    ours, cartpole = rates["EgoReplayVecEnv (ours)"], rates["CartPole-v1"]
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores; PPO MlpPolicy, 8 envs, n_steps 128"
    )
    print(f"| {'env':<24} | {'env-steps/s':>12} | {'ours / this':>11} |")
    print(f"|{'-' * 26}|{'-' * 14}|{'-' * 13}|")
    for name, rate in rates.items():
        print(f"| {name:<24} | {rate:>12,.0f} | {ours / rate:>10.2f}x |")
    print(f"\nours reaches {100 * ours / cartpole:.0f}% of SB3's CartPole ceiling")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.json.with_suffix(".tmp")
        tmp.write_text(json.dumps({"date": time.strftime("%Y-%m-%d"), "rates": rates}, indent=2))
        tmp.replace(args.json)
    return 0 if np.isfinite(ours) else 1


if __name__ == "__main__":
    raise SystemExit(main())
