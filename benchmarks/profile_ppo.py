"""Where SB3 PPO's training time goes on our vec env: env, policy forward, PPO update, the rest.

One ``PPO.learn`` per row (``MlpPolicy``, ``n_steps`` chosen so every row collects the same
number of samples per update, ``batch_size=256``, ``n_epochs=4``, CPU, one torch thread) on
:class:`emdp_drive.envs.EgoReplayVecEnv` behind the ``VecMonitor`` (and optionally
``VecNormalize``) wrappers the training helpers use. Four timers split the wall time:

- **env**: our ``step_async`` + ``step_wait`` and ``reset`` (the batched task, action
  validation, auto-reset, infos);
- **wrappers**: SB3's ``VecMonitor`` / ``VecNormalize`` around it, excluding our env;
- **policy forward**: ``policy.forward`` during rollout collection (the action sampling);
- **PPO update**: ``model.train()`` (the epochs of minibatch gradient steps);
- **rest**: everything else in ``learn`` (rollout-buffer writes, tensor conversion, callbacks,
  advantage computation), i.e. SB3's own Python loop.

    python benchmarks/profile_ppo.py                       # 8, 64 and 256 envs
    python benchmarks/profile_ppo.py --envs 8 64 --samples 16384 --json out/profile_ppo.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

PARTS = ("env", "wrappers", "policy forward", "PPO update", "rest")


class _Clock:
    """Accumulated seconds per part; nested timers subtract from their parent."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(PARTS, 0.0)

    def wrap(self, part: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[part] += time.perf_counter() - start

        return timed


def profile(num_envs: int, samples: int, normalize: bool) -> dict[str, Any]:
    """Seconds per part of one ``learn(samples)`` after a warm-up update."""
    import torch
    from bench_step import TERMS, benchmark_log
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from emdp_drive.envs import EgoReplayVecEnv

    torch.set_num_threads(1)
    raw = EgoReplayVecEnv(benchmark_log(), num_envs=num_envs, ego="all", seed=0, **TERMS)
    venv: Any = VecMonitor(raw)
    if normalize:
        venv = VecNormalize(venv, norm_obs=False, gamma=0.95)
    n_steps = max(2048 // num_envs, 4)  # the same 2,048 samples per update in every row
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=n_steps,
        batch_size=256,
        n_epochs=4,
        seed=0,
        device="cpu",
        verbose=0,
    )
    model.learn(n_steps * num_envs)  # warm-up: numba compile, allocation, the first update

    clock = _Clock()
    # our env's own methods (instance attributes shadow the class's, so wrappers call these)
    for name in ("step_async", "step_wait", "reset"):
        setattr(raw, name, clock.wrap("env", getattr(raw, name)))
    # the outermost wrapper's step/reset: its time minus the env's is the wrappers' share
    outer_seconds = {"t": 0.0}

    def outer(fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                outer_seconds["t"] += time.perf_counter() - start

        return timed

    for name in ("step_async", "step_wait", "reset"):
        setattr(venv, name, outer(getattr(venv, name)))
    model.policy.forward = clock.wrap("policy forward", model.policy.forward)  # type: ignore[method-assign]
    # the update calls evaluate_actions, not forward, so forward's time is the rollout's only
    model.train = clock.wrap("PPO update", model.train)  # type: ignore[method-assign]

    start = time.perf_counter()
    model.learn(samples, reset_num_timesteps=False)
    total = time.perf_counter() - start
    seconds = clock.seconds
    seconds["wrappers"] = max(outer_seconds["t"] - seconds["env"], 0.0)
    seconds["rest"] = max(total - sum(v for k, v in seconds.items() if k != "rest"), 0.0)
    return {
        "num_envs": num_envs,
        "n_steps": n_steps,
        "samples": samples,
        "normalize": normalize,
        "total_s": total,
        "steps_per_s": samples / total,
        "seconds": seconds,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--envs", type=int, nargs="+", default=[8, 64, 256])
    parser.add_argument("--samples", type=int, default=32768, help="env-steps timed per row")
    parser.add_argument("--no-normalize", action="store_true", help="without VecNormalize")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args(argv)

    rows = [profile(n, args.samples, not args.no_normalize) for n in args.envs]
    header = "| envs | env-steps/s | " + " | ".join(PARTS) + " |"
    print(header)
    print("|" + "---:|" * (len(PARTS) + 2))
    for row in rows:
        shares = " | ".join(f"{100 * row['seconds'][p] / row['total_s']:.0f} %" for p in PARTS)
        print(f"| {row['num_envs']} | {row['steps_per_s']:,.0f} | {shares} |")
    if args.json:
        from _files import atomic_write_bytes  # beside this script

        meta = {"python": platform.python_version(), "cpus": os.cpu_count(), "rows": rows}
        atomic_write_bytes(args.json, json.dumps(meta, indent=2).encode())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
