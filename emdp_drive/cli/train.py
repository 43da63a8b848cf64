"""``emdp-drive train``: the driving recipe (or behaviour cloning) over every log found.

    emdp-drive train --logs data/womd --out model.zip --seed 0
    emdp-drive train --logs 'runs/*.npz' --validation held/ --out model.zip --steps 100000
    emdp-drive train --logs data/womd --method bc --out bc.pt

Logs are files of any readable format, folders or quoted globs
(:mod:`emdp_drive.sources.collection`); the egos are chosen per log (``--egos``,
:mod:`emdp_drive.egos`). Without ``--validation`` a seeded fifth of the files (at least one)
is held out for validation, by file. PPO follows :func:`~emdp_drive.baselines.recipe.
train_driving_ppo` with :func:`~emdp_drive.baselines.presets.recipe_for` (the settings measured
for the kind of data: real human driving or simulated traffic); its checkpoints are scored on
the validation files and the best one is saved with its task layout, so ``emdp-drive eval
--policy MODEL`` rebuilds the task. BC fits
:class:`~emdp_drive.baselines.bc.BehaviourCloning` on the inverse-kernel labels of the same
demonstrations and saves a ``.pt`` with its layout.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from ..egos import EGO_SELECTORS, selection_summary
from ..errors import ConfigError
from ._command import Command

__all__ = ["TRAIN", "add_train_parser", "cmd_train", "split_for_validation"]


def split_for_validation(files: list[Path], seed: int) -> tuple[list[Path], list[Path]]:
    """(training files, validation files): a seeded fifth of ``files`` (at least one, none
    when there is a single file) goes to validation, by file."""
    from ..sources.collection import split_files

    if len(files) < 2:
        return files, []
    count = max(1, round(len(files) / 5))
    train, validation = split_files(files, (len(files) - count, count), seed=seed)
    return train, validation


def cmd_train(args: argparse.Namespace) -> int:
    """Handler of ``emdp-drive train``."""
    from ..baselines.presets import train_on_logs
    from ..sources.collection import load_logs, log_files

    out = Path(args.out)
    if out.exists() and out.is_dir():
        raise ConfigError(f"--out {out}: is a folder; give the model file, e.g. {out}/model.zip")
    if args.method == "bc" and out.suffix != ".pt":
        raise ConfigError(f"--out {out}: a BC model is a .pt file; e.g. --out {out.stem}.pt")
    if args.method == "ppo" and out.suffix != ".zip":
        raise ConfigError(f"--out {out}: a PPO model is a .zip file; e.g. --out {out.stem}.zip")
    files = log_files(args.logs)
    started = time.perf_counter()
    if args.validation:
        train_files, validation_files = files, log_files(args.validation)
    else:
        train_files, validation_files = split_for_validation(files, args.seed)
    train = load_logs(train_files)
    validation = load_logs(validation_files) if validation_files else train
    say = print if not args.quiet else (lambda *a, **k: None)
    say(
        f"emdp-drive train: {len(train_files)} training files ({selection_summary(train, args.egos)}), "
        f"{len(validation_files) or 'no'} validation files"
        + ("" if validation_files else " (the training files score the checkpoints)"),
        file=sys.stderr,
    )
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    path, facts = train_on_logs(
        train,
        validation,
        out,
        method=args.method,
        seed=args.seed,
        steps=args.steps,
        egos=args.egos,
        progress=not args.no_progress,
    )
    facts.update(
        seconds=round(time.perf_counter() - started, 1),
        train_files=[str(p) for p in train_files],
        validation_files=[str(p) for p in validation_files],
    )
    shown = {k: v for k, v in facts.items() if not k.endswith("_files")}
    if "validation_curve" in shown:  # (steps, ADE) pairs on one line each
        shown["validation_curve"] = [f"{s}: {ade:.3f} m" for s, ade in facts["validation_curve"]]
    say(json.dumps(shown, indent=1), file=sys.stderr)
    print(f"wrote {path}")
    return 0


def _add_train_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``emdp-drive train``."""
    parser.add_argument(
        "--logs", nargs="+", required=True, metavar="PATH", help="files, folders or quoted globs"
    )
    parser.add_argument("--out", required=True, help="model file: .zip (ppo) or .pt (bc)")
    parser.add_argument("--method", default="ppo", choices=("ppo", "bc"))
    parser.add_argument("--seed", type=int, default=0, help="seeds the split, the envs and PPO")
    parser.add_argument(
        "--steps", type=int, default=None, help="PPO timesteps (default: the recipe's)"
    )
    parser.add_argument(
        "--validation",
        nargs="+",
        default=None,
        metavar="PATH",
        help="logs that score the checkpoints (default: a seeded fifth of --logs, by file)",
    )
    parser.add_argument(
        "--egos",
        default="moving",
        choices=EGO_SELECTORS,
        help="which road users of each log are egos (default: moving)",
    )
    parser.add_argument(
        "--threads", type=int, default=1, help="torch threads (default 1: fastest on 2 cores)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--quiet", action="store_true", help="print only the path written")


TRAIN = Command(
    name="train",
    help="train the driving recipe (PPO in the eMDP) or BC over every log found",
    description="Train on logs of any readable format (files, folders, quoted globs); the "
    "model is saved with its task layout for `emdp-drive eval --policy MODEL`.",
    add_arguments=_add_train_arguments,
    handler=cmd_train,
)
add_train_parser = TRAIN.add_to
