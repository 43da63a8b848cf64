"""Datasets larger than memory: start-up and resident memory of `ShardedVecEnv` against the logs.

Writes ``--logs`` synthetic logs (``lane_change_log``, 10 s, about 10 vehicles each) into
``--root`` once, then measures, each in a fresh child process so the memory figures are its own:

- opening the :class:`~emdp_drive.dataset.LogDataset` (the first open builds the manifest from the
  arrays' headers; later opens read the manifest) for the whole dataset and for a tenth of it;
- ``ShardedVecEnv`` (B = 64, 64 logs per shard, every vehicle an ego): construction time,
  env-steps/s over ``--rotations`` shard swaps, and the peak resident memory [MiB];
- for comparison, ``EgoReplayVecEnv`` holding a tenth of the logs at once: its construction
  time and peak resident memory (the whole dataset in one task scales from there).

    python benchmarks/bench_dataset.py                      # 10^4 logs in out/dataset (~1 min to write)
    python benchmarks/bench_dataset.py --logs 2000 --json out/bench_dataset.json
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import resource
import time
from pathlib import Path
from typing import Any


def write_logs(root: Path, count: int) -> None:
    from emdp_drive.synthetic import lane_change_log

    root.mkdir(parents=True, exist_ok=True)
    existing = len(list(root.rglob("*.npz")))
    for i in range(existing, count):
        log = lane_change_log(seed=i, duration=10.0, vehicles_per_lane=3)
        log.save(root / f"{i // 1000:03d}" / f"log{i:06d}.npz")


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _open(root: str, queue: Any) -> None:
    from emdp_drive.dataset import LogDataset

    start = time.perf_counter()
    data = LogDataset(root)
    queue.put({"logs": len(data), "open_s": time.perf_counter() - start})


def _sharded(root: str, rotations: int, queue: Any) -> None:
    import numpy as np

    from emdp_drive.envs import ShardedVecEnv

    start = time.perf_counter()
    env = ShardedVecEnv(root, 64, shard_logs=64, rotate_every=64 * 2000, seed=0, ego="all")
    built = time.perf_counter() - start
    env.reset()
    actions = np.zeros((64, 2), np.float32)
    steps, start = 0, time.perf_counter()
    while env.shard < rotations:
        env.step(actions)
        steps += 64
    rate = steps / (time.perf_counter() - start)
    env.close()
    queue.put({"build_s": built, "steps_per_s": rate, "peak_mib": _peak_mib(), "shards": env.shard})


def _in_ram(root: str, count: int, queue: Any) -> None:
    from emdp_drive.dataset import LogDataset
    from emdp_drive.envs import EgoReplayVecEnv

    data = LogDataset(root)
    start = time.perf_counter()
    logs = [data.load(i) for i in range(count)]
    env = EgoReplayVecEnv(logs, 64, seed=0, ego="all")
    built = time.perf_counter() - start
    env.reset()
    queue.put({"logs": count, "build_s": built, "peak_mib": _peak_mib()})


def _child(target: Any, *args: Any) -> dict[str, Any]:
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    process = context.Process(target=target, args=(*args, queue))
    process.start()
    result = queue.get(timeout=3600)
    process.join()
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, default=Path("out/dataset"))
    parser.add_argument("--logs", type=int, default=10_000)
    parser.add_argument("--rotations", type=int, default=5, help="shard swaps to time")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    from emdp_drive.dataset import MANIFEST

    start = time.perf_counter()
    write_logs(args.root, args.logs)
    written = time.perf_counter() - start
    (args.root / MANIFEST).unlink(missing_ok=True)
    tenth = args.root.parent / f"{args.root.name}_tenth"
    if not tenth.exists():  # a tenth of the dataset, as links (no copies)
        tenth.mkdir(parents=True)
        for path in sorted(args.root.rglob("*.npz"))[: args.logs // 10]:
            (tenth / path.name).symlink_to(path.resolve())
    (tenth / MANIFEST).unlink(missing_ok=True)
    results: dict[str, Any] = {"write_s": written}
    results["first_open"] = _child(_open, str(args.root))
    results["open"] = _child(_open, str(args.root))
    results["first_open_tenth"] = _child(_open, str(tenth))
    results["open_tenth"] = _child(_open, str(tenth))
    results["sharded"] = _child(_sharded, str(args.root), args.rotations)
    results["in_ram_tenth"] = _child(_in_ram, str(args.root), args.logs // 10)
    print(f"| measurement ({args.logs:,} logs; a tenth = {args.logs // 10:,}) | value |")
    print("|---|---:|")
    rows = [
        ("open the dataset, first time (builds the manifest)", results["first_open"]["open_s"], "s"),
        ("open the dataset again (reads the manifest)", results["open"]["open_s"], "s"),
        ("open a tenth of it again", results["open_tenth"]["open_s"], "s"),
        ("ShardedVecEnv: construct (B = 64, 64 logs per shard)", results["sharded"]["build_s"], "s"),
        ("ShardedVecEnv: env-steps/s over the swaps", results["sharded"]["steps_per_s"], "/s"),
        ("ShardedVecEnv: peak resident memory", results["sharded"]["peak_mib"], "MiB"),
        ("EgoReplayVecEnv over a tenth: construct", results["in_ram_tenth"]["build_s"], "s"),
        ("EgoReplayVecEnv over a tenth: peak resident memory", results["in_ram_tenth"]["peak_mib"], "MiB"),
    ]  # fmt: skip
    for name, value, unit in rows:
        print(f"| {name} | {value:,.2f} {unit} |")
    if args.json:
        from _files import atomic_write_bytes  # beside this script

        meta = {"python": platform.python_version(), "cpus": os.cpu_count(), **results}
        atomic_write_bytes(args.json, json.dumps(meta, indent=2).encode())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
