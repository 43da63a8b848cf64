"""Real human driving through the two user commands: ``emdp-drive train`` then ``emdp-drive eval``.

For each seed the scenario files of ``--data`` are shuffled with the seed and split by file
(``--split``, default 16 train / 4 validation / 4 held-out); then, as separate processes, exactly
as a user types them:

    emdp-drive train --logs TRAIN... --validation VAL... --seed S --out ppo.zip
    emdp-drive train --logs TRAIN... --validation VAL... --seed S --method bc --out bc.pt
    emdp-drive eval --policy ppo.zip|bc.pt|idm|constant-velocity --suite HELD_OUT/ --egos moving
        [--on-collision end|continue] --report R --no-clips --max-plots 0

and reads each report's top-level ``"summary"`` (ADE, FDE, collision and off-road rates over
every scored ego). Both collision rules are scored: ``continue`` (eval's default: collisions
counted, the episode runs on; the fair one for ADE) and ``end`` (App. D's termination).
Outputs in ``--out``: ``cli.json`` and ``cli.md``; the held-out files of each seed are listed.

    python benchmarks/real_cli.py --data ../shared/data/womd --out docs/results/real-cli
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from emdp_drive.sources.collection import log_files, split_files

POLICIES = ("ppo", "bc", "idm", "cv")
RULES = ("continue", "end")
METRICS = ("ade", "fde", "collision_rate", "off_road_rate", "episodes")


def write(path: Path, text: str) -> None:
    """``text`` to ``path`` whole or not at all (a temporary file, then a rename)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def run(command: list[str], log: Path) -> float:
    """Run one CLI command, its output to ``log``; seconds it took. Exit 1 (a failed threshold
    of the report) is a result, anything else an error."""
    started = time.perf_counter()
    with log.open("w") as out:
        code = subprocess.call(command, stdout=out, stderr=subprocess.STDOUT)
    if code not in (0, 1):
        raise SystemExit(f"{' '.join(command)} exited {code}; see {log}")
    return time.perf_counter() - started


def one_seed(data: Path, seed: int, split: tuple[int, int, int], work: Path) -> dict[str, Any]:
    """Train and score one seed; its row of ``cli.json``."""
    train, validation, held = split_files(log_files([str(data)]), split, seed=seed)
    folder = work / f"held-{seed}"
    folder.mkdir()
    for path in held:  # the suite is a folder, as a user would pass it
        (folder / path.name).symlink_to(path.resolve())
    cli = [sys.executable, "-m", "emdp_drive.cli"]
    logs = ["--logs", *map(str, train), "--validation", *map(str, validation)]
    models = {"ppo": work / f"ppo-{seed}.zip", "bc": work / f"bc-{seed}.pt"}
    seconds = {
        method: run(
            [*cli, "train", *logs, "--seed", str(seed), "--method", method, "--out", str(path)]
            + ["--no-progress"],
            work / f"train-{method}-{seed}.txt",
        )
        for method, path in models.items()
    }
    policy = {**{k: str(v) for k, v in models.items()}, "idm": "idm", "cv": "constant-velocity"}
    scores: dict[str, dict[str, dict[str, float]]] = {rule: {} for rule in RULES}
    for rule in RULES:
        for name in POLICIES:
            report = work / f"report-{name}-{rule}-{seed}"
            run(
                [*cli, "eval", "--policy", policy[name], "--suite", str(folder)]
                + ["--egos", "moving", "--on-collision", rule, "--report", str(report)]
                + ["--no-clips", "--max-plots", "0", "--no-progress"],
                work / f"eval-{name}-{rule}-{seed}.txt",
            )
            summary = json.loads((report / "report.json").read_text())["summary"]
            scores[rule][name] = {k: summary[k] for k in METRICS}
    return {
        "seed": seed,
        "train_seconds": {k: round(v, 1) for k, v in seconds.items()},
        "files": {
            "train": [p.name for p in train],
            "validation": [p.name for p in validation],
            "held_out": [p.name for p in held],
        },
        "scores": scores,
    }


def markdown(rows: list[dict[str, Any]], command: str) -> str:
    """``cli.md``: per rule, each seed's held-out ADE / collision rate per policy, and the
    counts of the issue's test (PPO's ADE below IDM's, CV's and BC's; collisions within IDM's
    + 0.005)."""
    lines = [
        "# Real driving through `emdp-drive train` and `emdp-drive eval --egos moving`",
        "",
        f"Regenerate: `{command}`. Per seed the files are split by file (train / validation / "
        "held-out, shuffled with the seed); PPO and BC are trained by `emdp-drive train` "
        "(BC with `--method bc`), every policy is scored by `emdp-drive eval --egos moving` on "
        "the held-out folder (every moving vehicle an ego over its whole presence, the others "
        "replayed). ADE [m] against the logged expert; collision rate = the share of egos whose "
        "box overlapped a replayed one.",
        "",
    ]
    for rule in RULES:
        label = (
            "ends the episode (App. D's termination; it flatters the ADE of policies that collide)"
            if rule == "end"
            else "is counted and the episode runs on (eval's default)"
        )
        lines += [f"## `--on-collision {rule}`: a collision {label}", ""]
        lines += [
            "| seed | episodes | " + " | ".join(POLICIES) + " |",
            "|---" * (len(POLICIES) + 2) + "|",
        ]
        wins = {"idm": 0, "cv": 0, "bc": 0, "collisions": 0}
        for row in rows:
            s = row["scores"][rule]
            cells = [f"{s[p]['ade']:.3f} / {s[p]['collision_rate']:.3f}" for p in POLICIES]
            lines.append(f"| {row['seed']} | {s['ppo']['episodes']} | " + " | ".join(cells) + " |")
            for other in ("idm", "cv", "bc"):
                wins[other] += s["ppo"]["ade"] < s[other]["ade"]
            wins["collisions"] += s["ppo"]["collision_rate"] <= s["idm"]["collision_rate"] + 0.005
        n = len(rows)
        lines += [
            "",
            f"Cells: held-out ADE [m] / collision rate. PPO's ADE below IDM's / CV's / BC's in "
            f"{wins['idm']}/{n} / {wins['cv']}/{n} / {wins['bc']}/{n} seeds; its collision rate "
            f"at most IDM's + 0.005 in {wins['collisions']}/{n}.",
            "",
        ]
    lines += ["Training time per seed [s]: "]
    lines += [
        "- seed {seed}: ppo {ppo}, bc {bc}".format(seed=r["seed"], **r["train_seconds"])
        for r in rows
    ]
    lines += ["", "Held-out files per seed:"]
    lines += [f"- seed {r['seed']}: {', '.join(r['files']['held_out'])}" for r in rows]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", required=True, type=Path, help="a folder of real scenarios")
    parser.add_argument("--split", default="16,4,4", help="train,validation,held-out file counts")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--out", required=True, type=Path)
    args = parser.parse_args(argv)
    split = tuple(int(n) for n in args.split.split(","))
    if len(split) != 3:
        parser.error("--split: three counts, e.g. 16,4,4")
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            work = Path(tmp) / f"seed-{seed}"
            work.mkdir()
            rows.append(one_seed(args.data, seed, split, work))  # type: ignore[arg-type]
            print(f"seed {seed}: {json.dumps(rows[-1]['scores']['continue'])}", flush=True)
    command = "python benchmarks/real_cli.py " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    facts = {
        "command": command,
        "seconds": round(time.perf_counter() - started, 1),
        "cpus": os.cpu_count(),
        "split": list(split),
        "rows": rows,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    write(args.out / "cli.json", json.dumps(facts, indent=1) + "\n")
    write(args.out / "cli.md", markdown(rows, command))
    print(markdown(rows, command))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
