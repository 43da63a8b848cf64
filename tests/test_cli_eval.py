"""`emdp-drive eval`: reports, plots, clips, exit codes, atomic writes, parser wiring."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import pytest
from PIL import Image

from emdp_drive import cli_eval
from emdp_drive.cli_eval import add_eval_parser, add_fidelity_parser, main, write_report
from emdp_drive.evaluate import evaluate, load_suite

SUITE = Path(__file__).resolve().parents[1] / "emdp_drive" / "suites" / "basic" / "suite.toml"


def test_failing_policy_exits_1_and_writes_the_report_with_clips(tmp_path, capsys):
    out = tmp_path / "report"
    code = main(
        [
            "eval",
            "--policy",
            "constant-velocity",
            "--suite",
            str(SUITE),
            "--report",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 1
    assert "FAIL cut_in" in capsys.readouterr().out
    markdown = (out / "report.md").read_text()
    for name in ("car_following", "cut_in", "merge", "stop_and_go"):
        assert f"| {name} | **FAIL** |" in markdown
        assert (out / "plots" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
        with Image.open(out / "clips" / f"{name}.gif") as clip:
            assert clip.format == "GIF" and clip.n_frames > 10
    assert "![cut_in clip](clips/cut_in.gif)" in markdown
    html = (out / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and 'src="clips/stop_and_go.gif"' in html
    data = json.loads((out / "report.json").read_text())
    assert data["passed"] is False
    assert data["scenarios"][1]["metrics"]["collided"] == 1.0
    assert not list(out.rglob("*.tmp"))


def test_passing_policy_exits_0_without_clips(tmp_path):
    out = tmp_path / "ok"
    assert (
        main(
            [
                "eval",
                "--policy",
                "expert",
                "--suite",
                str(SUITE),
                "--report",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    assert "**PASS**" in (out / "report.md").read_text()
    assert not (out / "clips").exists()
    assert len(list((out / "plots").glob("*.png"))) == 4


def test_bad_inputs_exit_2_with_the_reason(tmp_path, capsys):
    assert (
        main(
            [
                "eval",
                "--policy",
                "expert",
                "--suite",
                str(tmp_path / "none.toml"),
                "--report",
                str(tmp_path),
            ]
        )
        == 2
    )
    assert "no such suite file" in capsys.readouterr().err
    assert (
        main(["eval", "--policy", "planner.pkl", "--suite", str(SUITE), "--report", str(tmp_path)])
        == 2
    )
    assert "saved SB3 model (.zip)" in capsys.readouterr().err


def test_report_writes_are_atomic(tmp_path, monkeypatch):
    cut_in = load_suite(SUITE)["cut_in"]
    write_report(evaluate("expert", [cut_in]), tmp_path, plots=False)
    before = (tmp_path / "report.md").read_bytes()

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(cli_eval.os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        write_report(evaluate("constant-velocity", [cut_in]), tmp_path, plots=False, clips=False)
    assert (tmp_path / "report.md").read_bytes() == before  # the old report is intact
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]


def test_parsers_plug_into_another_cli(tmp_path):
    parser = argparse.ArgumentParser(prog="emdp-drive")
    subparsers = parser.add_subparsers(dest="command")
    subparsers.add_parser("record")
    add_eval_parser(subparsers)
    add_fidelity_parser(subparsers)
    args = parser.parse_args(
        [
            "eval",
            "--policy",
            "expert",
            "--suite",
            str(SUITE),
            "--report",
            str(tmp_path),
            "--no-progress",
            "--no-clips",
        ]
    )
    assert args.func is cli_eval.run_eval and args.handler is cli_eval.run_eval
    assert args.func(args) == 0
    fidelity = parser.parse_args(["fidelity", str(SUITE.parent / "merge.npz")])
    assert fidelity.gamma == 0.95 and fidelity.func is cli_eval.run_fidelity


def test_saved_sb3_model_runs_from_the_command_line(tmp_path):
    from stable_baselines3 import PPO

    from emdp_drive.env import EgoReplayEnv

    env = EgoReplayEnv(SUITE.parent / "cut_in.npz")
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=16, seed=0, device="cpu")
    model.save(tmp_path / "model.zip")
    out = tmp_path / "sb3"
    code = main(
        [
            "eval",
            "--policy",
            str(tmp_path / "model.zip"),
            "--suite",
            str(SUITE),
            "--report",
            str(out),
            "--no-progress",
            "--no-clips",
        ]
    )
    assert code in (0, 1)
    data = json.loads((out / "report.json").read_text())
    assert data["policy"] == "model.zip" and len(data["scenarios"]) == 4


def _eval_args(suite: Path, report: Path) -> list[str]:
    return ["eval", "--policy", "expert", "--suite", str(suite), "--report", str(report),
            "--no-progress"]  # fmt: skip


def test_non_finite_suite_time_exits_2_with_a_message(tmp_path, capsys):
    """Before: ``start = nan`` crashed with a raw ValueError and exit 1, the code of a failed
    threshold."""
    suite = tmp_path / "suite.toml"
    suite.write_text(f'[[scenario]]\nlog = "{SUITE.parent / "car_following.npz"}"\nstart = nan\n')
    code = main(_eval_args(suite, tmp_path / "report"))
    err = capsys.readouterr().err
    assert code == 2
    assert "field 'start' must be a finite number" in err and "Traceback" not in err


def test_a_crash_exits_3_never_1(tmp_path, capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(cli_eval, "evaluate", broken)
    code = main(_eval_args(SUITE, tmp_path / "report"))
    assert code == cli_eval.EXIT_INTERNAL == 3
    assert "internal error" in capsys.readouterr().err


def _gfm_cells(row: str) -> list[str]:
    """A GFM table row's cells: split on the pipes that are not escaped."""
    import re

    return [cell.strip() for cell in re.split(r"(?<!\\)\|", row.strip().strip("|"))]


def test_report_table_is_a_table_and_json_holds_only_numbers(tmp_path):
    """Before: two headers held raw ``|`` (15 header cells, 12 delimiters: no table) and
    report.json stored infinities as the string "inf"."""
    out = tmp_path / "report"
    assert main(_eval_args(SUITE, out) + ["--no-clips"]) == 0  # expert: no collision -> inf
    rows = [line for line in (out / "report.md").read_text().splitlines() if line.startswith("|")]
    header, delimiter, *body = rows
    assert len(_gfm_cells(header)) == len(_gfm_cells(delimiter)) == 12
    assert all(set(cell) <= set("-:") for cell in _gfm_cells(delimiter))
    assert all(len(_gfm_cells(row)) == 12 for row in body) and len(body) == 4
    assert r"max \|jerk\|" in header

    def refuse(constant):
        raise AssertionError(f"non-standard JSON constant {constant}")

    data = json.loads((out / "report.json").read_text(), parse_constant=refuse)

    def leaves(value):
        if isinstance(value, dict):
            for item in value.values():
                yield from leaves(item)
        elif isinstance(value, list):
            for item in value:
                yield from leaves(item)
        else:
            yield value

    assert not [v for v in leaves(data) if isinstance(v, str) and "inf" in v.lower()]
    metrics = data["scenarios"][0]["metrics"]
    assert metrics["collision_time"] is None  # +inf: never collided
    assert isinstance(metrics["ade"], float)
