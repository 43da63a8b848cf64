"""Env-steps/s of the batched game ports against ale-py's ``ALE/Pong-v5``, measured side by side.

Each game runs as one :class:`emdp_drive.games.vec_env.GameVecEnv` of B envs (default 256) with
80×80×4 uint8 frame stacks and uniformly random actions; a timed step is everything SB3 would
see: action check, the batched kernel, replay and render, masked auto-reset of the finished envs
with their ``terminal_observation``, and the fresh observation copy. The reference is one
``ALE/Pong-v5`` env (its defaults: frameskip 4, sticky actions 0.25, 210×160 RGB observations)
stepping random actions for a few thousand steps, resetting when an episode ends, in the same
process and run; ale-py's ``AtariVectorEnv`` (84×84×4 grey stacks, C++ threads) is an optional
second reference. Env-steps are agent steps (one eMDP step = one ALE step of 4 frames).

Each measurement is repeated ``--repeats`` times and the median reported, as the machine may be
shared. The table gives, per row, B, the median env-steps/s and its ratio to the single ALE
Pong env; ``--json PATH`` writes every repeat with the settings and the machine.

    python benchmarks/bench_games.py --quick              # ~30 s
    python benchmarks/bench_games.py --json bench.json    # full
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from emdp_drive.games import GAMES, available_games
from emdp_drive.games.vec_env import GameVecEnv


@dataclass(frozen=True)
class Args:
    """Settings of one benchmark run."""

    quick: bool = False
    """Short run: fewer timed steps and one repeat."""
    num_envs: int = 256
    """B, envs per batched game env."""
    steps: int = 200
    """Timed batched steps per game and repeat (env-steps = B × steps)."""
    warmup: int = 10
    """Untimed batched steps before timing (first-touch allocation, caches)."""
    ale_steps: int = 5000
    """Timed steps of the single ALE Pong env per repeat."""
    ale_vector: bool = True
    """Also time ale-py's ``AtariVectorEnv`` when it is available."""
    ale_vector_envs: int = 16
    """Envs of the ``AtariVectorEnv`` reference."""
    repeats: int = 3
    """Repeats of each measurement; the median is reported."""
    games: tuple[str, ...] = ()
    """Only these games; empty = every installed port."""
    num_demos: int = 10
    """Recorded games per port (paper: 10)."""
    max_len: int = 500
    """Length of each recorded game [steps] (paper: 500)."""
    seed: int = 0
    """Seed of the recordings, the start sampling and the random actions."""
    json: str | None = None
    """Write the results to this JSON file."""

    def sized(self) -> Args:
        """These settings, shrunk when ``quick``."""
        if not self.quick:
            return self
        values = asdict(self)
        values.update(steps=min(self.steps, 40), ale_steps=min(self.ale_steps, 1500), repeats=1)
        return Args(**values)


def time_game(name: str, args: Args) -> list[float]:
    """Env-steps/s of ``GameVecEnv(name, B)`` with random actions, one value per repeat."""
    env = GameVecEnv(
        name, args.num_envs, num_demos=args.num_demos, max_len=args.max_len, seed=args.seed
    )
    count = int(env.action_space.n)
    rng = np.random.default_rng(args.seed)
    env.reset()
    for _ in range(args.warmup):
        env.step(rng.integers(0, count, args.num_envs))
    rates = []
    for _ in range(args.repeats):
        begin = time.perf_counter()
        for _ in range(args.steps):
            env.step(rng.integers(0, count, args.num_envs))
        rates.append(args.num_envs * args.steps / (time.perf_counter() - begin))
    return rates


def time_ale_pong(args: Args) -> list[float]:
    """Env-steps/s of one ``ALE/Pong-v5`` env with random actions (resets included)."""
    import ale_py
    import gymnasium

    gymnasium.register_envs(ale_py)
    env = gymnasium.make("ALE/Pong-v5")
    env.reset(seed=args.seed)
    count = int(env.action_space.n)
    rng = np.random.default_rng(args.seed)
    for _ in range(args.warmup):
        env.step(int(rng.integers(count)))
    rates = []
    for _ in range(args.repeats):
        begin = time.perf_counter()
        for _ in range(args.ale_steps):
            _, _, terminated, truncated, _ = env.step(int(rng.integers(count)))
            if terminated or truncated:
                env.reset()
        rates.append(args.ale_steps / (time.perf_counter() - begin))
    env.close()
    return rates


def time_ale_vector(args: Args) -> list[float] | None:
    """Env-steps/s of ale-py's ``AtariVectorEnv("pong")``, or None when it cannot be built."""
    try:
        from ale_py.vector_env import AtariVectorEnv

        env = AtariVectorEnv("pong", num_envs=args.ale_vector_envs)
    except Exception as exc:  # optional reference: a missing build must not stop the run
        print(f"AtariVectorEnv skipped: {type(exc).__name__}: {exc}", file=sys.stderr)
        return None
    env.reset(seed=args.seed)
    count = int(env.single_action_space.n)
    rng = np.random.default_rng(args.seed)
    batches = max(1, args.ale_steps // args.ale_vector_envs)
    for _ in range(args.warmup):
        env.step(rng.integers(0, count, args.ale_vector_envs))
    rates = []
    for _ in range(args.repeats):
        begin = time.perf_counter()
        for _ in range(batches):
            env.step(rng.integers(0, count, args.ale_vector_envs))
        rates.append(args.ale_vector_envs * batches / (time.perf_counter() - begin))
    env.close()
    return rates


def machine() -> dict[str, Any]:
    """What ran the benchmark (the load average says how shared the cores were)."""
    import ale_py

    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "ale_py": ale_py.__version__,
        "cpu_count": os.cpu_count(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


def run(args: Args) -> dict[str, Any]:
    """Time the references and every game; returns the JSON-ready results."""
    games = list(args.games) or available_games()
    unknown = sorted(set(games) - set(GAMES))
    if unknown:
        raise SystemExit(f"bench_games: unknown games {unknown}; known: {', '.join(GAMES)}")
    rows: list[dict[str, Any]] = []
    started = machine()
    # the references first and again last, so a change of load during the run shows
    ale_before = time_ale_pong(args)
    for name in games:
        rates = time_game(name, args)
        rows.append(
            {"name": name, "kind": "emdp_drive GameVecEnv", "B": args.num_envs, "rates": rates}
        )
    vector = time_ale_vector(args) if args.ale_vector else None
    if vector is not None:
        rows.append(
            {
                "name": "ALE Pong AtariVectorEnv",
                "kind": "ale-py",
                "B": args.ale_vector_envs,
                "rates": vector,
            }
        )
    ale_after = time_ale_pong(args)
    ale_rates = ale_before + ale_after
    reference = statistics.median(ale_rates)
    rows.insert(0, {"name": "ALE/Pong-v5", "kind": "ale-py", "B": 1, "rates": ale_rates})
    for row in rows:
        row["median"] = statistics.median(row["rates"])
        row["ratio_vs_ale_pong"] = row["median"] / reference
    return {
        "settings": asdict(args),
        "machine": started,
        "load_average_after": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "ale_pong_env_steps_per_s": reference,
        "rows": rows,
    }


def print_table(results: dict[str, Any]) -> None:
    """Markdown table: game, B, env-steps/s (median), ratio vs the single ALE Pong env."""
    print("| game | B | env-steps/s | × ALE Pong |")
    print("|---|---:|---:|---:|")
    for row in results["rows"]:
        print(
            f"| {row['name']} | {row['B']} | {row['median']:,.0f} | {row['ratio_vs_ale_pong']:.1f} |"
        )
    load = results["machine"]["load_average"]
    if load:
        print(
            f"\nload average before: {load[0]:.2f}, after: {results['load_average_after'][0]:.2f} "
            f"on {results['machine']['cpu_count']} cores"
        )


def parse_args(argv: list[str] | None = None) -> Args:
    """Command-line flags, one per :class:`Args` field (``--no-ale-vector`` turns it off)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    defaults = Args()
    for field in fields(Args):
        flag = "--" + field.name.replace("_", "-")
        default = getattr(defaults, field.name)
        if isinstance(default, bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default)
        elif field.name == "games":
            parser.add_argument(flag, nargs="*", default=list(default))
        elif field.name == "json":
            parser.add_argument(flag, default=None, metavar="PATH")
        else:
            parser.add_argument(flag, type=type(default), default=default)
    values = vars(parser.parse_args(argv))
    values["games"] = tuple(values["games"])
    return Args(**values).sized()


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    results = run(args)
    print_table(results)
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
