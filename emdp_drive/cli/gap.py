"""The ``emdp-drive gap`` subcommand: the replay gap (:mod:`emdp_drive.evaluation.replay_gap`) of one or
more policies on a suite, on saved logs, or on a shipped SUMO scenario recorded on the spot.

    emdp-drive gap --policy expert --policy idm --scenario highway --duration 20
    emdp-drive gap --policy model.zip --suite my_suite.toml --json gap.json

It prints the table (per scenario family, policy and simulator: ADE, collision rate, TTC, gap,
progress, the discounted return, |V_SUMO - V_eMDP| and Lemma 5.2's bound). Exit 0, or 2 on
bad input; a scenario whose SUMO run failed shows as ``(1 failed)`` in its row.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from .._atomic import atomic_write_bytes
from ..errors import EmdpError
from ._command import Command

__all__ = ["GAP", "add_gap_parser", "run_gap"]


def _scenarios(args: argparse.Namespace) -> list[Any]:
    from ..evaluation.runner import Scenario, _as_scenarios
    from ..sources.sumo import record_sumo

    if args.scenario is not None:
        if args.suite or args.logs:
            raise EmdpError("gap: give --scenario, --suite or logs, not several")
        log = record_sumo(args.scenario, duration=args.duration, seed=args.seed)
        first, stop = log.presence_intervals(log.index_of("ego"))[0]
        start = float(log.times[first])
        return [
            Scenario(
                name=f"{args.scenario}-s{args.seed}",
                log=log,
                ego="ego",
                start=start,
                end=float(log.times[stop - 1]),
            )
        ]
    if args.suite and args.logs:
        raise EmdpError("gap: give --scenario, --suite or logs, not several")
    target = args.suite or args.logs
    if not target:
        raise EmdpError("gap: give --scenario NAME, --suite FILE or saved logs (.npz)")
    return _as_scenarios(target, None)[0]


def run_gap(args: argparse.Namespace) -> int:
    """Handler of ``emdp-drive gap``."""
    from ..evaluation.replay_gap import replay_gap

    try:
        scenarios = _scenarios(args)
        policies = {Path(p).stem if p.endswith((".zip", ".pt")) else p: p for p in args.policy}
        table = replay_gap(
            policies,
            scenarios,
            simulators=tuple(args.simulators),
            gamma=args.gamma,
            transition_lipschitz=args.transition_lipschitz,
            workers=args.workers,
        )
    except EmdpError as exc:
        print(f"emdp-drive gap: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(table.markdown())
    for note in table.notes:
        print(f"note: {note}")
    for row in table.rows:
        if row.termination.startswith("error"):
            print(
                f"{row.simulator} {row.policy} {row.scenario}: {row.termination}", file=sys.stderr
            )
    if args.json:
        atomic_write_bytes(
            Path(args.json), json.dumps(table.to_dict(), indent=1, allow_nan=False).encode()
        )
        print(f"written: {args.json}")
    return 0


def _add_gap_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``emdp-drive gap``."""
    parser.add_argument(
        "--policy",
        action="append",
        required=True,
        help="expert | idm | constant-velocity | random | a saved model (.zip SB3 PPO, .pt BC); "
        "repeat for several",
    )
    parser.add_argument("logs", nargs="*", help="saved SUMO logs (.npz), one scenario each")
    parser.add_argument("--suite", default=None, help="a suite .toml of SUMO recordings")
    parser.add_argument(
        "--scenario", default=None, help="record this shipped SUMO scenario now (highway...)"
    )
    parser.add_argument("--duration", type=float, default=20.0, help="with --scenario: [s]")
    parser.add_argument("--seed", type=int, default=0, help="with --scenario: SUMO's seed")
    parser.add_argument(
        "--simulators",
        nargs="+",
        default=["emdp", "sumo"],
        help="rows besides emdp (sumo, reactive: the eMDP with reactive replay)",
    )
    parser.add_argument("--gamma", type=float, default=0.95, help="discount in (0, 1)")
    parser.add_argument("--transition-lipschitz", type=float, default=1.0, help="L_bar")
    parser.add_argument("--workers", type=int, default=2, help="SUMO processes at a time")
    parser.add_argument("--json", default=None, metavar="PATH", help="also write the JSON")


GAP = Command(
    name="gap",
    help="the replay gap: a policy's metrics and return in the eMDP vs live SUMO",
    description="Run policies in the eMDP and in live SUMO on the same scenarios and print "
    "the metric and return gaps against Lemma 5.2's bound (docs/replay_gap.md).",
    add_arguments=_add_gap_arguments,
    handler=run_gap,
    defaults={"handler": run_gap},
)
add_gap_parser = GAP.add_to
