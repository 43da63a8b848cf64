"""The ``emdp-drive eval`` and ``emdp-drive fidelity`` subcommands and the evaluation report.

``emdp-drive eval --policy model.zip|expert|constant-velocity|random --suite scenarios.toml
--report out/`` runs :func:`emdp_drive.evaluate.evaluate`, writes ``report.md``,
``report.html`` and ``report.json`` with a metrics table, per-scenario plots (ego vs expert
path, gap and distance over time) and GIF clips of the failing scenarios (ego, replayed traffic
and the expert ghost), and exits 1 when a threshold fails (0 when all pass, 2 on bad input, 3 on an internal error,
never 1 for a crash), so it can gate CI.

``emdp-drive fidelity log.npz`` prints the kernel-vs-log one-step divergence ``K_bar`` and the
Lemma 5.2 value-error bound.

The main CLI wires these in with :func:`add_eval_parser` and :func:`add_fidelity_parser`; each
sets ``func`` (and ``handler``) on its namespace to a function ``Namespace -> int`` exit code.
:func:`main` is a stand-alone entry point with just these two commands.
"""

from __future__ import annotations

import argparse
import html
import io
import json
import os
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import atomic_write_bytes
from .errors import EmdpError
from .evaluate import REFERENCE_POLICIES, Report, ScenarioResult, evaluate

__all__ = [
    "add_eval_parser",
    "add_fidelity_parser",
    "main",
    "run_eval",
    "run_fidelity",
    "write_report",
]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3

SB3_ALGORITHMS = ("ppo", "a2c", "sac", "td3", "dqn")

# table columns: (metric, header, format)
_COLUMNS = (
    ("ade", "ADE [m]", "{:.2f}"),
    ("fde", "FDE [m]", "{:.2f}"),
    ("max_lateral_deviation", "max lat. [m]", "{:.2f}"),
    ("collided", "collision", "{:.0f}"),
    ("min_ttc", "min TTC [s]", "{:.2f}"),
    ("min_gap", "min gap [m]", "{:.2f}"),
    ("progress", "progress", "{:.2f}"),
    ("max_off_road", "off-road [m]", "{:.2f}"),
    ("max_abs_lat_accel", "max |lat. acc.| [m/s²]", "{:.2f}"),
    ("max_abs_lon_jerk", "max |jerk| [m/s³]", "{:.1f}"),
)


def _md_cell(text: str) -> str:
    """``text`` as one markdown table cell: a raw ``|`` would split it in two (GFM)."""
    return text.replace("|", "\\|")


# --------------------------------------------------------------------------------------------
# Atomic writes
# --------------------------------------------------------------------------------------------


def _atomic_write(path: Path, data: bytes) -> Path:
    """Write ``data`` atomically (:func:`emdp_drive._atomic.atomic_write_bytes`)."""
    return atomic_write_bytes(path, data)


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def _plot_png(result: ScenarioResult) -> bytes:
    """Path (ego vs expert) and gap / distance over time, as PNG bytes (Agg backend)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    rollout = result.rollout
    assert rollout is not None
    valid = rollout.valid[0]
    scenario_steps = rollout.expert_valid[0]
    time = np.arange(rollout.num_steps) * rollout.dt
    ego, expert = rollout.ego[0], rollout.expert[0]
    figure = Figure(figsize=(10, 3.2), dpi=90)
    path_ax, gap_ax, dist_ax = figure.subplots(1, 3)
    if result.road is not None:
        start, end, _ = result.road.segments()
        for s, e in zip(start, end, strict=True):  # lane segments, drawn once per report
            path_ax.plot(
                [s[0], e[0]], [s[1], e[1]], color="0.85", lw=4, solid_capstyle="butt", zorder=0
            )
    path_ax.plot(
        expert[scenario_steps, 0], expert[scenario_steps, 1], "--", color="tab:red", label="expert"
    )
    path_ax.plot(ego[valid, 0], ego[valid, 1], color="tab:green", label="ego")
    span = np.ptp(expert[scenario_steps, :2], axis=0)
    if span.min() > 0.1 * span.max():  # a straight road drawn to scale is a thin line
        path_ax.set_aspect("equal", adjustable="datalim")
    path_ax.set_title("path [m]")
    path_ax.legend(loc="best", fontsize=7)
    metrics_series = _series(result)
    gap = np.where(np.isfinite(metrics_series["gap"]), metrics_series["gap"], np.nan)
    gap_ax.plot(time[valid], gap[valid], color="tab:blue")
    gap_ax.set_title("min gap to others [m]")
    gap_ax.set_xlabel("t [s]")
    dist_ax.plot(time[valid], metrics_series["displacement"][valid], color="tab:purple")
    dist_ax.set_title("distance to expert [m]")
    dist_ax.set_xlabel("t [s]")
    if np.isfinite(result.metrics["collision_time"]):
        for ax in (gap_ax, dist_ax):
            ax.axvline(result.metrics["collision_time"], color="tab:red", lw=1, ls=":")
    figure.suptitle(f"{result.name} ({'PASS' if result.passed else 'FAIL'})", fontsize=10)
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def _series(result: ScenarioResult) -> dict[str, np.ndarray]:
    from .metrics import compute_metrics

    assert result.rollout is not None
    metrics = compute_metrics(result.rollout, roads=[result.road])
    return {k: v[0] for k, v in metrics.series.items()}


def _clip_gif(result: ScenarioResult, max_frames: int = 80) -> bytes:
    """Top-down frames of the rollout with the expert ghost, as GIF bytes (real time, looping;
    :func:`emdp_drive._media.gif_bytes`)."""
    from ._media import frame_ms_for, gif_bytes
    from .render import TopDownView, render_topdown

    rollout = result.rollout
    assert rollout is not None
    steps = np.flatnonzero(rollout.valid[0])
    stride = max(1, int(np.ceil(steps.size / max_frames)))
    view = TopDownView(width_px=320, height_px=160, pixels_per_metre=4.0)
    size = (float(rollout.ego_length[0]), float(rollout.ego_width[0]))
    frames = []
    for t in steps[::stride]:  # frames of one clip, outside any simulation step
        others = {k: v[0, t] for k, v in rollout.others.items()}
        frames.append(
            render_topdown(
                rollout.ego[0, t],
                size,
                others,
                expert=rollout.expert[0, t],
                road=result.road,
                view=view,
            )
        )
    return gif_bytes(frames, frame_ms=frame_ms_for(rollout.dt, stride))


# --------------------------------------------------------------------------------------------
# Report documents
# --------------------------------------------------------------------------------------------


def _cell(result: ScenarioResult, metric: str, fmt: str) -> str:
    value = result.metrics[metric]
    text = fmt.format(value) if np.isfinite(value) else "inf"
    if any(c.metric == metric for c in result.failures):
        text += " ✗"
    return text


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def _markdown(report: Report, assets: dict[str, dict[str, str]]) -> str:
    lines = [
        f"# Scenario regression report: {report.policy}",
        "",
        f"Suite: {report.suite or '(ad hoc)'} — **{'PASS' if report.passed else 'FAIL'}** "
        f"({len(report.results) - len(report.failed)}/{len(report.results)} scenarios passed)",
        "",
        "| scenario | result | " + " | ".join(_md_cell(h) for _, h, _ in _COLUMNS) + " |",
        "|---|---|" + "---|" * len(_COLUMNS),
    ]
    for r in report.results:
        cells = " | ".join(_cell(r, m, f) for m, _, f in _COLUMNS)
        lines.append(f"| {_md_cell(r.name)} | {'PASS' if r.passed else '**FAIL**'} | {cells} |")
    lines += ["", "✗ marks a metric that broke its threshold.", ""]
    for r in report.results:
        lines += [f"## {r.name}", ""]
        lines.append(f"ego `{r.ego_id}`, {r.steps} steps, ended by: {r.termination}")
        lines.append("")
        for c in r.checks:
            mark = "ok" if c.passed else "FAILED"
            lines.append(f"- `{c.name}`: {c.value:.4g} (limit {c.limit:.4g}) {mark}")
        for key, label in (("plot", "plot"), ("clip", "clip")):
            if key in assets.get(r.name, {}):
                lines += ["", f"![{r.name} {label}]({assets[r.name][key]})"]
        lines.append("")
    return "\n".join(lines)


def _html(report: Report, assets: dict[str, dict[str, str]]) -> str:
    esc = html.escape
    head = "".join(f"<th>{esc(h)}</th>" for _, h, _ in _COLUMNS)
    rows = []
    for r in report.results:
        status = "PASS" if r.passed else "FAIL"
        cells = "".join(f"<td>{esc(_cell(r, m, f))}</td>" for m, _, f in _COLUMNS)
        rows.append(
            f'<tr class="{status.lower()}"><td>{esc(r.name)}</td><td>{status}</td>{cells}</tr>'
        )
    sections = []
    for r in report.results:
        checks = "".join(
            f"<li>{esc(c.name)}: {c.value:.4g} (limit {c.limit:.4g}) {'ok' if c.passed else '<b>FAILED</b>'}</li>"
            for c in r.checks
        )
        images = "".join(
            f'<img src="{esc(path)}" alt="{esc(r.name)} {key}">'
            for key, path in assets.get(r.name, {}).items()
        )
        sections.append(
            f"<h2>{esc(r.name)}</h2><p>ego <code>{esc(r.ego_id)}</code>, {r.steps} steps, "
            f"ended by: {esc(r.termination)}</p><ul>{checks}</ul>{images}"
        )
    verdict = "PASS" if report.passed else "FAIL"
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>emdp-drive eval: {esc(report.policy)}</title><style>"
        "body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}"
        "tr.fail{background:#fde2e2}tr.pass{background:#e6f6e6}img{display:block;margin:8px 0}"
        "</style></head><body>"
        f"<h1>Scenario regression report: {esc(report.policy)}</h1>"
        f"<p>Suite: {esc(report.suite or '(ad hoc)')} — <b>{verdict}</b> "
        f"({len(report.results) - len(report.failed)}/{len(report.results)} passed)</p>"
        f"<table><tr><th>scenario</th><th>result</th>{head}</tr>{''.join(rows)}</table>"
        f"{''.join(sections)}</body></html>"
    )


def write_report(
    report: Report, folder: str | os.PathLike[str], *, plots: bool = True, clips: bool = True
) -> dict[str, Path]:
    """Write ``report.md``, ``report.html``, ``report.json``, ``plots/*.png`` (every scenario)
    and ``clips/*.gif`` (failing scenarios) into ``folder``; every file is written atomically.

    Returns the written documents by kind (``markdown``, ``html``, ``json``).
    """
    folder = Path(folder)
    assets: dict[str, dict[str, str]] = {}
    for r in report.results:  # per scenario, outside any simulation step
        if r.rollout is None:
            continue
        slug = _slug(r.name)
        if plots:
            _atomic_write(folder / "plots" / f"{slug}.png", _plot_png(r))
            assets.setdefault(r.name, {})["plot"] = f"plots/{slug}.png"
        if clips and not r.passed:
            _atomic_write(folder / "clips" / f"{slug}.gif", _clip_gif(r))
            assets.setdefault(r.name, {})["clip"] = f"clips/{slug}.gif"
    out = {
        "markdown": _atomic_write(folder / "report.md", _markdown(report, assets).encode()),
        "html": _atomic_write(folder / "report.html", _html(report, assets).encode()),
        "json": _atomic_write(
            folder / "report.json", json.dumps(report.to_dict(), indent=2, allow_nan=False).encode()
        ),
    }
    return out


# --------------------------------------------------------------------------------------------
# Commands
# --------------------------------------------------------------------------------------------


def _load_policy(spec: str, algo: str) -> Any:
    """A reference policy name, or a saved model with its task layout
    (:func:`emdp_drive.layout.load_policy`)."""
    from .layout import load_policy

    if spec in REFERENCE_POLICIES:
        return spec
    if Path(spec).suffix not in (".zip", ".pt"):
        raise EmdpError(
            f"--policy {spec!r}: expected {', '.join(REFERENCE_POLICIES)}, a saved SB3 model "
            "(.zip) or a BC policy (.pt)"
        )
    return load_policy(spec, algo)


def run_eval(args: argparse.Namespace) -> int:
    """Handler of ``emdp-drive eval``: evaluate, write the report, return the exit status."""
    try:
        policy = _load_policy(args.policy, args.algo)
        report = evaluate(
            policy,
            args.suite,
            batch_size=args.batch_size,
            executor=args.executor,
            action=args.action,
            progress=not args.no_progress,
        )
        paths = write_report(report, args.report, clips=not args.no_clips)
    except EmdpError as exc:
        print(f"emdp-drive eval: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_USAGE
    except Exception:  # a crash must never read as "a threshold failed" (exit 1)
        traceback.print_exc()
        print(
            "emdp-drive eval: internal error (the traceback above is a bug; please report it)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL
    print(report.summary())
    print(f"report: {paths['markdown']} and {paths['html']}")
    return EXIT_OK if report.passed else EXIT_FAILED


def run_fidelity(args: argparse.Namespace) -> int:
    """Handler of ``emdp-drive fidelity``: print K_bar and the Lemma 5.2 bound."""
    from .diagnostics import one_step_divergence, value_error_bound
    from .log_replay import load_log

    try:
        log = load_log(args.log)
        result = one_step_divergence(log, match=args.match, heading_weight=args.heading_weight)
        bound = value_error_bound(
            args.gamma, args.reward_lipschitz, result.k_bar, args.transition_lipschitz
        )
    except EmdpError as exc:
        print(f"emdp-drive fidelity: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    unreachable = int((~result.reachable).sum())
    print(f"log: {args.log} ({log.num_vehicles} vehicles, {log.num_steps} steps, dt {log.dt:g} s)")
    print(f"transitions: {result.distances.size} ({unreachable} beyond the kernel's limits)")
    print(f"one-step divergence: mean {result.mean:.6g} m, K_bar (max) {result.k_bar:.6g} m")
    print(f"pooled Wasserstein-1 (next positions): {result.pooled_w1:.6g} m")
    print(
        f"value-error bound (Lemma 5.2, gamma={args.gamma:g}, L_R={args.reward_lipschitz:g}, "
        f"L_bar={args.transition_lipschitz:g}): {bound:.6g}"
    )
    return EXIT_OK


def add_eval_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``eval`` to an ``argparse`` subparsers object; returns its parser."""
    parser = subparsers.add_parser(
        "eval",
        help="run a policy on a scenario suite and write a pass/fail report",
        description="Closed-loop scenario regression test; exits 1 when a threshold fails.",
    )
    parser.add_argument(
        "--policy",
        required=True,
        help=f"{' | '.join(REFERENCE_POLICIES)} | a saved SB3 model (.zip) | a BC policy (.pt); "
        "a model is evaluated in the task layout saved with it",
    )
    parser.add_argument(
        "--suite",
        required=True,
        help="scenario suite: a .toml file or the name of a packaged suite (basic)",
    )
    parser.add_argument("--report", required=True, help="output folder of the report")
    parser.add_argument(
        "--algo", default="ppo", choices=SB3_ALGORITHMS, help="SB3 class of a .zip model"
    )
    parser.add_argument(
        "--action",
        default=None,
        choices=("continuous", "discrete"),
        help="the model's action set (default: the task layout saved with the model, else "
        "continuous; a value that contradicts the saved layout is an error)",
    )
    parser.add_argument("--batch-size", type=int, default=16, help="scenarios per batched task")
    parser.add_argument("--executor", default="local", choices=("local", "ray"))
    parser.add_argument(
        "--no-clips", action="store_true", help="skip the GIFs of failing scenarios"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run_eval, handler=run_eval)
    return parser


def add_fidelity_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``fidelity`` to an ``argparse`` subparsers object; returns its parser."""
    parser = subparsers.add_parser(
        "fidelity",
        help="kernel-vs-log one-step divergence and the Lemma 5.2 value-error bound",
        description="Estimate K_bar from a log and print the eMDP value-error bound.",
    )
    parser.add_argument("log", help="a saved DrivingLog (.npz)")
    parser.add_argument("--gamma", type=float, default=0.95, help="discount in (0, 1)")
    parser.add_argument("--reward-lipschitz", type=float, default=1.0, help="L_R")
    parser.add_argument(
        "--transition-lipschitz",
        type=float,
        default=1.0,
        help="L_bar = min(L, L^); gamma*L_bar < 1",
    )
    parser.add_argument("--match", default="heading", choices=("heading", "position"))
    parser.add_argument("--heading-weight", type=float, default=0.0, help="[m/rad] in the distance")
    parser.set_defaults(func=run_fidelity, handler=run_fidelity)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point with the ``eval`` and ``fidelity`` commands."""
    parser = argparse.ArgumentParser(prog="emdp-drive")
    subparsers = parser.add_subparsers(dest="command", required=True)
    add_eval_parser(subparsers)
    add_fidelity_parser(subparsers)
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
