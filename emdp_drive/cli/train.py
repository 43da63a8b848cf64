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
from typing import TYPE_CHECKING, Any

from ..egos import EGO_SELECTORS, selection_summary
from ..errors import ConfigError
from ._command import Command

if TYPE_CHECKING:
    from ..dataset import LogDataset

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
    from ..sources.collection import load_logs, log_files

    out = Path(args.out)
    if out.exists() and out.is_dir():
        raise ConfigError(f"--out {out}: is a folder; give the model file, e.g. {out}/model.zip")
    if args.method == "bc" and out.suffix != ".pt":
        raise ConfigError(f"--out {out}: a BC model is a .pt file; e.g. --out {out.stem}.pt")
    if args.method == "ppo" and out.suffix != ".zip":
        raise ConfigError(f"--out {out}: a PPO model is a .zip file; e.g. --out {out.stem}.zip")
    dataset = _open_dataset(args.logs)
    if args.shard_logs is not None and (dataset is None or args.shard_logs < 1):
        raise ConfigError(
            f"--shard-logs {args.shard_logs}: needs an int >= 1 and --logs one folder of saved "
            "logs (.npz, a LogDataset: `emdp-drive convert DIR --out DIR` writes one)"
        )
    if dataset is not None:
        sharded = _sharded_mode(dataset, args)
        if sharded is not None:
            return _train_sharded(dataset, sharded, args, out)
    files = log_files(args.logs)
    started = time.perf_counter()
    if args.validation:
        train_files, validation_files = files, log_files(args.validation)
    else:
        train_files, validation_files = split_for_validation(files, args.seed)
    train = load_logs(train_files)
    validation = load_logs(validation_files) if validation_files else train
    _say(
        args,
        f"emdp-drive train: {len(train_files)} training files ({selection_summary(train, args.egos)}), "
        f"{len(validation_files) or 'no'} validation files"
        + ("" if validation_files else " (the training files score the checkpoints)"),
    )
    files = {"train_files": train_files, "validation_files": validation_files}
    return _train_and_report(args, train, validation, out, started, files)


VALIDATION_FILES = 32
"""At most this many validation files are drawn from a dataset trained shard by shard."""


def _open_dataset(paths: list[str]) -> LogDataset | None:
    """``--logs`` as a :class:`~emdp_drive.dataset.LogDataset`: one folder with a manifest, or
    one that LogDataset opens (``.npz`` logs, the manifest then written); None otherwise."""
    from ..dataset import MANIFEST, LogDataset
    from ..errors import LogFormatError

    if len(paths) != 1 or not Path(paths[0]).is_dir():
        return None
    root = Path(paths[0])
    if not (root / MANIFEST).exists() and any(
        p.is_file() and p.suffix != ".npz" and not p.name.startswith(".") for p in root.iterdir()
    ):
        return None  # other formats beside the logs: read as files
    try:
        return LogDataset(root)
    except (ConfigError, LogFormatError, OSError):
        return None


def _sharded_mode(dataset: LogDataset, args: argparse.Namespace) -> int | None:
    """Logs per shard when ``dataset`` trains shard by shard (``--shard-logs``, or its estimate
    is more than half this machine's memory), else None; says which mode runs and why."""
    from ..baselines.presets import dataset_fits, require_whole
    from ..limits import available_memory

    fits, need = dataset_fits(dataset)
    size = f"about {need / 2**30:.3g} GiB loaded whole, {available_memory() / 2**30:.3g} GiB here"
    if args.method == "bc":
        if args.shard_logs is not None:
            raise ConfigError(
                "--shard-logs: BC fits on every pair at once and does not shard; drop "
                "--shard-logs or use --method ppo"
            )
        require_whole(dataset, "--method bc")
        return None  # whole
    if args.shard_logs is None and fits:
        _say(
            args, f"emdp-drive train: whole: the {len(dataset)} logs of {dataset.root} fit ({size})"
        )
        return None
    shard = min(64 if args.shard_logs is None else args.shard_logs, len(dataset))
    why = "--shard-logs" if args.shard_logs is not None else "more than half the memory"
    _say(
        args,
        f"emdp-drive train: sharded: {len(dataset)} logs of {dataset.root} in shards of "
        f"{shard} logs ({why}; {size})",
    )
    return shard


def _say(args: argparse.Namespace, text: str) -> None:
    if not args.quiet:
        print(text, file=sys.stderr)


def _train_sharded(
    dataset: LogDataset, shard_logs: int, args: argparse.Namespace, out: Path
) -> int:
    """``emdp-drive train`` over a dataset, shard by shard: validation files from
    ``--validation``, else a seeded fifth of the dataset's files, at most
    :data:`VALIDATION_FILES`, loaded whole; the rest trains."""
    from ..sources.collection import load_logs, log_files, split_files

    started = time.perf_counter()
    indices = list(range(len(dataset)))
    if args.validation:
        train, validation_files = dataset, log_files(args.validation)
        validation = load_logs(validation_files)
    else:
        count = min(max(1, round(len(dataset) / 5)), VALIDATION_FILES, len(dataset) - 1)
        kept, held = split_files(indices, (len(dataset) - count, count), seed=args.seed)
        train, validation_files = dataset.subset(kept), [dataset.paths[i] for i in held]
        validation = [dataset.load(i) for i in held] or [dataset.load(0)]  # one file: itself
    _say(
        args,
        f"emdp-drive train: {len(train)} training files (sharded), {len(validation_files)} "
        "validation files",
    )
    files = {"validation_files": validation_files}
    return _train_and_report(args, train, validation, out, started, files, shard_logs)


def _train_and_report(
    args: argparse.Namespace,
    train: Any,
    validation: Any,
    out: Path,
    started: float,
    files: dict[str, list[Path]],
    shard_logs: int | None = None,
) -> int:
    """Train by :func:`~emdp_drive.baselines.presets.train_on_logs` with ``--threads`` torch
    threads; the facts (and ``files`` by name) on stderr, the validation curve one checkpoint
    a line, and the path written on stdout."""
    from ..baselines.presets import train_on_logs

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
        shard_logs=shard_logs,
    )
    facts.update(
        seconds=round(time.perf_counter() - started, 1),
        **{name: [str(p) for p in paths] for name, paths in files.items()},
    )
    shown = {k: v for k, v in facts.items() if not k.endswith("_files")}
    if "validation_curve" in shown:  # (steps, ADE) pairs on one line each
        shown["validation_curve"] = [f"{s}: {ade:.3f} m" for s, ade in facts["validation_curve"]]
    _say(args, json.dumps(shown, indent=1))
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
    parser.add_argument(
        "--shard-logs",
        type=int,
        default=None,
        metavar="N",
        help="train PPO on --logs (one folder of .npz logs, a LogDataset) N logs at a time "
        "(default: only when the logs would not fit in memory, 64 a shard)",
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
