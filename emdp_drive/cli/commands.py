"""The ``emdp-drive`` command: record, convert and inspect driving logs.

    emdp-drive record sumo --scenario highway --duration 300 --seed 0 --out log.npz
    emdp-drive record highway-env --env highway-v0 --duration 60 --out log.npz
    emdp-drive convert fcd.xml.gz --net net.xml --routes rou.xml --out log.npz
    emdp-drive info log.npz
    emdp-drive gap --policy idm --scenario highway   # eMDP vs live SUMO (docs/replay_gap.md)
    emdp-drive compile                               # numba's cache, once after install

Adding a subcommand: declare it as a :class:`~emdp_drive.cli._command.Command` (its name, help,
description, a function that adds its own options, and its handler, which takes the parsed
``argparse.Namespace`` and returns an exit code) and list it in :func:`subcommands`. Handlers
raise :class:`~emdp_drive.errors.EmdpError` for user mistakes; :func:`main` prints those as one
line and returns 2. Any other exception is a bug: :func:`main` prints its traceback and returns
3, so it never looks like a result (``eval`` uses 1 for "a threshold failed"). SIGTERM stops a
command cleanly (temp files removed, a simulator child stopped) and returns 143.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from .._process import Terminated, sigterm_raises
from ..driving_log import DrivingLog
from ..errors import ConfigError, EmdpError
from ._command import Command
from .compile import COMPILE
from .eval import EVAL, FIDELITY
from .gap import GAP
from .train import TRAIN

__all__ = [
    "build_parser",
    "cmd_convert",
    "cmd_info",
    "cmd_record_highway_env",
    "cmd_record_sumo",
    "main",
    "subcommands",
]

EXIT_USAGE = 2
"""Exit code for user errors (bad arguments, malformed files), like argparse's own."""
EXIT_INTERNAL = 3
"""Exit code for an unexpected exception (a bug): never 1, which ``eval`` uses for a failure."""
_OUT_SUFFIXES = (".npz", ".csv", ".parquet", ".pq")


# -- helpers --------------------------------------------------------------------------------------


def _progress_default() -> bool:
    return sys.stderr.isatty()


def _load_any(path: str, args: argparse.Namespace) -> DrivingLog:
    """A log from any file :mod:`emdp_drive.sources.detect` recognises (format by content);
    SUMO FCD takes the ``--routes``/``--net``/``--step-length`` options."""
    from .._stream import check_input_file
    from ..sources.detect import detect_format, read_any

    check_input_file(path, "a log (see docs/sources.md)")  # a pipe or device is named, not read
    if detect_format(path) == "sumo-fcd":
        from ..sources.sumo import read_fcd

        return read_fcd(
            path,
            route_files=getattr(args, "routes", None) or (),
            net_file=getattr(args, "net", None),
            step_length=getattr(args, "step_length", None),
            progress=getattr(args, "progress", False),
        )
    return read_any(path, clean=not getattr(args, "no_clean", False))


def _check_out(out: str, *others: tuple[str, str | None]) -> None:
    """Refuse an output path before any work: a suffix we cannot write, a folder, or the same
    file as another of the command's paths (``others``: (option, path) pairs)."""
    if not out.lower().endswith(_OUT_SUFFIXES):
        raise ConfigError(f"--out {out}: output must end in .npz, .csv or .parquet")
    if Path(out).is_dir():
        raise ConfigError(f"--out {out}: is a folder; give a file name ending in .npz")
    for option, other in others:
        if other is not None and os.path.abspath(other) == os.path.abspath(out):
            raise ConfigError(
                f"--out {out}: is also {option}; the log would overwrite it, give another name"
            )


def _write_any(log: DrivingLog, out: str) -> Path:
    _check_out(out)
    name = out.lower()
    if name.endswith(".npz"):
        return log.save(out)
    from ..sources.tabular import write_table

    return write_table(log, out)


def _report_written(log: DrivingLog, path: Path) -> None:
    print(
        f"wrote {path}: {log.num_vehicles} vehicles, {log.duration:.2f} s at dt = {log.dt:g} s"
        + (f", ego {str(log.ids[log.ego])!r}" if log.ego is not None else "")
    )


# -- record ---------------------------------------------------------------------------------------


def cmd_record_sumo(args: argparse.Namespace) -> int:
    """``record sumo``: run SUMO on a scenario and save the log."""
    from ..sources.sumo import record_sumo

    _check_out(args.out, ("--fcd-out", args.fcd_out))
    if args.sublane is not None:
        lanechange_duration, lateral_resolution = None, args.sublane
    else:
        lanechange_duration, lateral_resolution = args.lanechange_duration, None
    log = record_sumo(
        args.scenario,
        duration=args.duration,
        seed=args.seed,
        step_length=args.step_length,
        begin=args.begin,
        lanechange_duration=lanechange_duration,
        lateral_resolution=lateral_resolution,
        fcd_out=args.fcd_out,
        progress=args.progress,
    )
    _report_written(log, _write_any(log, args.out))
    return 0


def cmd_record_highway_env(args: argparse.Namespace) -> int:
    """``record highway-env``: run a highway-env env and save the log."""
    from ..sources.highway_env import record_highway_env

    _check_out(args.out)
    config: dict[str, Any] = {}
    if args.config:
        try:
            config = json.loads(args.config)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"--config: not valid JSON ({exc.msg}); pass a JSON object") from None
        if not isinstance(config, dict):
            raise ConfigError("--config: pass a JSON object, e.g. '{\"vehicles_count\": 20}'")
    if args.vehicles is not None:
        config["vehicles_count"] = args.vehicles
    if args.simulation_frequency is not None:
        config["simulation_frequency"] = args.simulation_frequency
    log = record_highway_env(
        args.env,
        duration=args.duration,
        seed=args.seed,
        config=config,
        ego_driver=args.ego_driver,
        progress=args.progress,
    )
    _report_written(log, _write_any(log, args.out))
    return 0


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return value


MAX_RECORD_SECONDS = 1e6
"""The longest ``record --duration`` [s] (11.6 days): at SUMO's 0.1 s step that is
``Limits.max_steps`` (1e7) steps, the longest log a reader accepts."""


def _duration(text: str) -> float:
    """An argparse type: seconds to record, positive and at most :data:`MAX_RECORD_SECONDS`."""
    value = _positive_float(text)
    if value > MAX_RECORD_SECONDS:
        raise argparse.ArgumentTypeError(
            f"{text!r} is beyond the maximum of {MAX_RECORD_SECONDS:g} s (11.6 days); record "
            "shorter runs"
        )
    return value


def _count(minimum: int) -> Any:
    """An argparse type: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{text!r} must be >= {minimum}")
        return value

    return parse


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def _add_progress(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=_progress_default(),
        help="show a progress bar (default: when stderr is a terminal)",
    )


def _add_record_sumo_arguments(sumo: argparse.ArgumentParser) -> None:
    """The options of ``emdp-drive record sumo``."""
    sumo.add_argument(
        "--scenario",
        required=True,
        help="shipped scenario (highway, onramp, grid), a folder or a .sumocfg",
    )
    sumo.add_argument("--duration", type=_duration, required=True, help="seconds to record")
    sumo.add_argument("--seed", type=_seed, default=0, help="SUMO's --seed (default 0)")
    sumo.add_argument(
        "--step-length", type=_positive_float, default=0.1, help="simulation step [s] (0.1)"
    )
    sumo.add_argument("--begin", type=float, default=0.0, help="simulation begin time [s] (0)")
    sumo.add_argument(
        "--lanechange-duration",
        type=_positive_float,
        default=3.0,
        help="seconds a lane change takes (SUMO's --lanechange.duration, default 3)",
    )
    sumo.add_argument(
        "--sublane",
        type=_positive_float,
        default=None,
        metavar="METRES",
        help="use the sublane model with this --lateral-resolution instead",
    )
    sumo.add_argument("--fcd-out", default=None, help="also keep SUMO's FCD XML here")
    sumo.add_argument("--out", required=True, help="output log (.npz, .csv or .parquet)")
    _add_progress(sumo)


def _add_record_highway_env_arguments(highway: argparse.ArgumentParser) -> None:
    """The options of ``emdp-drive record highway-env``."""
    highway.add_argument("--env", default="highway-v0", help="env id (highway-v0, merge-v0...)")
    highway.add_argument("--duration", type=_duration, required=True, help="seconds to record")
    highway.add_argument("--seed", type=_seed, default=0, help="env.reset seed (default 0)")
    highway.add_argument("--vehicles", type=_count(0), default=None, help="config vehicles_count")
    highway.add_argument(
        "--simulation-frequency",
        type=_count(1),
        default=None,
        help="config simulation_frequency [Hz]",
    )
    highway.add_argument("--config", default=None, help="more env config as a JSON object")
    highway.add_argument(
        "--ego-driver",
        choices=("idm", "idle"),
        default="idm",
        help="idm: the ego drives by IDM/MOBIL (default); idle: constant IDLE action",
    )
    highway.add_argument("--out", required=True, help="output log (.npz, .csv or .parquet)")
    _add_progress(highway)


def _add_record_sources(record: argparse.ArgumentParser) -> None:
    """The subcommands of ``emdp-drive record``: one per simulator."""
    sources = record.add_subparsers(dest="source", metavar="SOURCE", required=True)
    for source in (
        Command(
            name="sumo",
            help="run SUMO (the eclipse-sumo wheel) on a scenario",
            add_arguments=_add_record_sumo_arguments,
            handler=cmd_record_sumo,
        ),
        Command(
            name="highway-env",
            help="run a highway-env environment",
            add_arguments=_add_record_highway_env_arguments,
            handler=cmd_record_highway_env,
        ),
    ):
        source.add_to(sources)


# -- convert --------------------------------------------------------------------------------------


def cmd_convert(args: argparse.Namespace) -> int:
    """``convert``: read any supported log format and write another; a folder converts every
    scenario in it into ``--out`` (a folder) as ``.npz``."""
    if Path(args.input).is_dir() or not Path(args.out).suffix:  # into a folder
        from ..sources.detect import convert_folder

        parallel = {"executor": args.executor, "workers": args.workers, "progress": args.progress}
        for item in convert_folder(args.input, args.out, **parallel):
            if item.log is not None and item.out is not None:
                _report_written(item.log, item.out)
            else:
                print(f"skipped {item.source}: {item.skipped}")
        return 0
    _check_out(args.out)
    log = _load_any(args.input, args)
    _report_written(log, _write_any(log, args.out))
    return 0


def _add_convert_arguments(convert: argparse.ArgumentParser) -> None:
    """The options of ``emdp-drive convert``."""
    convert.add_argument("input", help="input log (any format, see docs/sources.md) or a folder")
    convert.add_argument(
        "--out",
        required=True,
        help="output log (.npz, .csv or .parquet), or a folder (no suffix) for a folder or a "
        "file of several scenarios",
    )
    convert.add_argument(
        "--executor",
        choices=("local", "process", "ray"),
        default="local",
        help="a folder: read files one at a time (local), in a process pool, or as Ray tasks",
    )
    convert.add_argument(
        "--workers", type=int, default=None, help="parallel readers (default: CPUs)"
    )
    convert.add_argument("--net", default=None, help="SUMO net.xml for the road (FCD input)")
    convert.add_argument(
        "--routes", nargs="*", default=(), help="SUMO route files with vTypes (FCD input)"
    )
    convert.add_argument(
        "--step-length", type=_positive_float, default=None, help="FCD step [s] if not inferable"
    )
    _add_progress(convert)


# -- info -----------------------------------------------------------------------------------------


def cmd_info(args: argparse.Namespace) -> int:
    """``info``: print what a log holds (``--extensions``: what is registered)."""
    from ..sources.summary import format_summary, summarize

    if args.extensions:
        _print_extensions(args.json)
        if args.log is None:
            return 0
    if args.log is None:
        raise ConfigError("info: give a log file (or --extensions)")
    log = _load_any(args.log, args)
    summary = summarize(log, limit=args.candidates)
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2, sort_keys=True))
    else:
        print(format_summary(summary, name=args.log))
    return 0


def _print_extensions(as_json: bool) -> None:
    """Every registered format, kernel, term, feature, game, policy kind and model format, with
    where it came from (built in, registered, an installed package's entry point)."""
    from ..registry import KINDS, extensions

    found = extensions()
    if as_json:
        print(json.dumps({kind: dict(pairs) for kind, pairs in found.items()}, indent=2))
        return
    for kind, pairs in found.items():
        print(f"{KINDS[kind].kind}s:")
        for name, origin in pairs:
            print(f"  {name:<24} {origin}")


def _add_info_arguments(info: argparse.ArgumentParser) -> None:
    """The options of ``emdp-drive info``."""
    info.add_argument("log", nargs="?", help="a log in any supported format (see docs/sources.md)")
    info.add_argument(
        "--extensions",
        action="store_true",
        help="list the registered formats, kernels, terms, features, games, policy kinds and "
        "model formats (installed packages' entry points included) with their origin",
    )
    info.add_argument("--json", action="store_true", help="print JSON instead of text")
    info.add_argument("--candidates", type=_count(0), default=5, help="ego candidates to list (5)")
    info.add_argument(
        "--no-clean",
        action="store_true",
        help="show a real log as the file has it (no speed/heading repair, no static freezing)",
    )


# -- entry point ----------------------------------------------------------------------------------


def subcommands() -> tuple[Command, ...]:
    """Every ``emdp-drive`` subcommand, in the order ``emdp-drive --help`` lists them. Made anew
    each call, so that a parser gets the handlers this module holds when it is built."""
    return (
        Command(
            name="record",
            help="record a log with a traffic simulator",
            add_arguments=_add_record_sources,
            handler=None,  # each source sets its own
        ),
        Command(
            name="convert",
            help="convert any supported log (or a folder of them) into .npz / CSV / Parquet",
            add_arguments=_add_convert_arguments,
            handler=cmd_convert,
        ),
        Command(
            name="info",
            help="vehicles, duration, dt, lane changes, egos; --extensions: what is registered",
            add_arguments=_add_info_arguments,
            handler=cmd_info,
            defaults={"progress": False},
        ),
        EVAL,
        FIDELITY,
        GAP,
        TRAIN,
        COMPILE,
    )


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr (the command, the mistake,
    where the help is) and exit 2, like every other user mistake; ``--help`` prints the usage.
    Its subcommands' parsers are of this class too (``add_subparsers`` uses the parent's)."""

    def error(self, message: str) -> NoReturn:
        text = " ".join(message.split())
        self.exit(EXIT_USAGE, f"{self.prog}: error: {text} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``emdp-drive`` argument parser with every subcommand."""
    parser = OneLineParser(
        prog="emdp-drive",
        description="Record, convert and inspect driving logs for the expert-induced MDP.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in subcommands():
        command.add_to(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 2 user error, 130 interrupted)."""
    parser = build_parser()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except SystemExit as exc:  # argparse already printed usage and the error
        return int(exc.code) if isinstance(exc.code, int) else EXIT_USAGE
    try:
        with sigterm_raises():
            return int(args.func(args))
    except Terminated:
        print("emdp-drive: terminated", file=sys.stderr)
        return 128 + 15
    except EmdpError as exc:
        message = " ".join(str(exc).split())  # one line, whatever the message held
        print(f"emdp-drive: error: {message}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # e.g. `emdp-drive info log.npz | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        print(f"emdp-drive: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("emdp-drive: interrupted", file=sys.stderr)
        return 130
    except Exception:  # a bug, not a user error nor a result: say so, never exit 1
        traceback.print_exc()
        print(
            "emdp-drive: internal error (the traceback above is a bug; please report it)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":
    raise SystemExit(main())
