"""The ``emdp-drive`` command line: record with real simulators, convert, info, and one-line
errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import _real_logs
import numpy as np
import pytest

from emdp_drive.cli import commands as cli
from emdp_drive.log_replay import DrivingLog, load_log


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_parser_has_the_subcommands():
    parser = cli.build_parser()
    args = parser.parse_args(
        ["record", "sumo", "--scenario", "highway", "--duration", "5", "--out", "a.npz"]
    )
    assert args.func is cli.cmd_record_sumo and args.duration == 5.0 and args.seed == 0
    args = parser.parse_args(["record", "highway-env", "--duration", "2", "--out", "a.npz"])
    assert args.func is cli.cmd_record_highway_env and args.env == "highway-v0"
    assert parser.parse_args(["info", "a.npz"]).func is cli.cmd_info
    assert parser.parse_args(["convert", "a.xml", "--out", "b.npz"]).func is cli.cmd_convert


def test_every_command_is_declared_once_and_plugs_into_another_cli():
    """``build_parser`` adds :func:`~emdp_drive.cli.commands.subcommands` in their order; a
    :class:`~emdp_drive.cli._command.Command` sets ``func`` and its defaults on the namespace."""
    import argparse

    from emdp_drive.cli._command import Command

    names = [command.name for command in cli.subcommands()]
    assert names == ["record", "convert", "info", "eval", "fidelity", "gap", "train", "compile"]
    subparsers = next(
        a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction)
    )
    assert list(subparsers.choices) == names

    def arguments(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--rate", type=float, default=1.5, help="per second [1/s]")

    def handler(args: argparse.Namespace) -> int:
        return 0

    demo = Command(
        name="demo",
        help="a demo",
        description="A demo command.",
        add_arguments=arguments,
        handler=handler,
        defaults={"progress": False},
    )
    other = argparse.ArgumentParser(prog="other")
    parser = demo.add_to(other.add_subparsers(dest="command"))
    assert parser.description == "A demo command." and parser.prog == "other demo"
    args = other.parse_args(["demo", "--rate", "2"])
    assert args.func is handler and args.rate == 2.0 and args.progress is False


def test_record_sumo_then_info(tmp_path, capsys):
    out = tmp_path / "log.npz"
    code, stdout, _ = _run(
        capsys, "record", "sumo", "--scenario", "highway", "--duration", "6", "--seed", "2",
        "--out", str(out), "--no-progress",
    )  # fmt: skip
    assert code == 0 and "wrote" in stdout
    log = load_log(out)
    assert log.num_steps == 61 and log.metadata["seed"] == 2 and log.ids[log.ego] == "ego"
    code, stdout, _ = _run(capsys, "info", str(out))
    assert code == 0
    for needle in (
        "vehicles:",
        "duration:       6.00 s",
        "dt:             0.1 s",
        "lane changes:",
        "ego candidates: ego",
    ):
        assert needle in stdout
    code, stdout, _ = _run(capsys, "info", str(out), "--json")
    facts = json.loads(stdout)
    assert facts["num_vehicles"] == log.num_vehicles and facts["num_steps"] == 61
    assert facts["ego_candidates"][0] == "ego"
    assert facts["num_lanes"] == 3


def test_info_counts_lane_changes_of_a_real_log(tmp_path, capsys):
    log = _real_logs.sumo_log("highway")
    path = log.save(tmp_path / "highway.npz")
    code, stdout, _ = _run(capsys, "info", str(path), "--json")
    assert code == 0
    facts = json.loads(stdout)
    recorded = {k: v for k, v in log.metadata["lane_changes"].items() if v > 0}
    assert facts["lane_changes"] == recorded
    assert facts["lane_changes_total"] == sum(recorded.values()) > 0
    assert facts["mean_vehicles_per_step"] == pytest.approx(log.valid.sum(1).mean())


@pytest.mark.filterwarnings("ignore:.*out of date:DeprecationWarning")
def test_record_highway_env(tmp_path, capsys):
    out = tmp_path / "hw.csv"
    code, stdout, _ = _run(
        capsys, "record", "highway-env", "--env", "highway-v0", "--duration", "2", "--vehicles", "5",
        "--out", str(out), "--no-progress",
    )  # fmt: skip
    assert code == 0, stdout
    log = cli._load_any(str(out), None)
    assert log.num_steps == 31 and log.num_vehicles == 6 and log.ids[log.ego] == "ego"


def test_convert_fcd_to_csv_to_npz(tmp_path, capsys):
    log, fcd = _real_logs.sumo_recording("onramp")
    csv_path, npz_path = tmp_path / "log.csv", tmp_path / "log.npz"
    code, _, _ = _run(capsys, "convert", str(fcd), "--out", str(csv_path), "--no-progress")
    assert code == 0
    code, _, _ = _run(capsys, "convert", str(csv_path), "--out", str(npz_path), "--no-progress")
    assert code == 0
    back: DrivingLog = load_log(npz_path)
    # no --routes: every type falls back to SUMO's passenger size, positions shift accordingly
    assert back.num_vehicles == log.num_vehicles
    np.testing.assert_array_equal(back.valid, log.valid)
    assert np.allclose(back.length[back.valid], 5.0)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["info", "{tmp}/missing.npz"], "no such file"),
        (["info", "{tmp}/broken.xml"], "broken.xml:3"),
        (["info", "{tmp}/notes.txt"], "unknown log format"),
        (
            ["record", "sumo", "--scenario", "atlantis", "--duration", "1", "--out", "{tmp}/a.npz"],
            "unknown SUMO scenario",
        ),
        (
            [
                "record",
                "highway-env",
                "--env",
                "nope-v0",
                "--duration",
                "1",
                "--out",
                "{tmp}/a.npz",
            ],
            "unknown env",
        ),
        (
            ["record", "highway-env", "--duration", "1", "--config", "{{", "--out", "{tmp}/a.npz"],
            "--config",
        ),
        (["convert", "{tmp}/broken.xml", "--out", "{tmp}/a.npz"], "broken.xml:3"),
    ],
)
def test_errors_print_one_line_and_exit_2(tmp_path, capsys, argv, needle):
    (tmp_path / "broken.xml").write_text('<fcd-export>\n<timestep time="0">\n<vehicle id="a"/>\n')
    (tmp_path / "notes.txt").write_text("hello")
    code, stdout, stderr = _run(capsys, *[a.format(tmp=tmp_path) for a in argv])
    assert code == 2 and stdout == ""
    assert stderr.startswith("emdp-drive: error: ") and stderr.count("\n") == 1
    assert needle in stderr and "Traceback" not in stderr


def test_bad_arguments_exit_2_via_argparse(capsys):
    code, _, stderr = _run(
        capsys, "record", "sumo", "--scenario", "highway", "--duration", "-3", "--out", "a.npz"
    )
    assert code == 2 and "must be a positive number" in stderr
    code, _, _ = _run(capsys, "frobnicate")
    assert code == 2


def test_console_script_has_no_traceback(tmp_path):
    broken = tmp_path / "broken.csv"
    broken.write_text("t,id,x\n0,a,1\n")
    result = subprocess.run(
        [sys.executable, "-m", "emdp_drive.cli", "info", str(broken)],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert result.returncode == 2
    assert "lacks column" in result.stderr and "Traceback" not in result.stderr


# -- hostile input (issue 15) -------------------------------------------------------------------


def test_out_suffix_and_collisions_are_checked_before_any_simulation(tmp_path, capsys, monkeypatch):
    """Before: a bad ``--out`` was noticed only after SUMO had run, and ``--out`` equal to
    ``--fcd-out`` overwrote the FCD silently."""
    import emdp_drive.sources.highway_env as highway_env
    import emdp_drive.sources.sumo as sumo

    def must_not_run(*args, **kwargs):
        raise AssertionError("the simulator ran before --out was checked")

    monkeypatch.setattr(sumo, "record_sumo", must_not_run)
    monkeypatch.setattr(highway_env, "record_highway_env", must_not_run)
    base = ["record", "sumo", "--scenario", "highway", "--duration", "5"]
    code, _, err = _run(capsys, *base, "--out", str(tmp_path / "log.txt"))
    assert code == 2 and "--out" in err and ".npz, .csv or .parquet" in err
    same = str(tmp_path / "run.csv")
    code, _, err = _run(capsys, *base, "--fcd-out", same, "--out", same)
    assert code == 2 and "is also --fcd-out" in err
    (tmp_path / "folder.npz").mkdir()
    code, _, err = _run(capsys, *base, "--out", str(tmp_path / "folder.npz"))
    assert code == 2 and "is a folder" in err
    code, _, err = _run(
        capsys, "record", "highway-env", "--duration", "1", "--out", str(tmp_path / "a.xml")
    )
    assert code == 2 and "--out" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["info", "{tmp}/a.npz", "--candidates", "-1"],
        [
            "record",
            "highway-env",
            "--duration",
            "1",
            "--simulation-frequency",
            "0",
            "--out",
            "a.npz",
        ],
        [
            "record",
            "highway-env",
            "--duration",
            "1",
            "--simulation-frequency",
            "-15",
            "--out",
            "a.npz",
        ],
        ["record", "highway-env", "--duration", "1", "--vehicles", "-2", "--out", "a.npz"],
    ],
)
def test_negative_counts_are_refused_by_the_parser(tmp_path, capsys, argv):
    code, _, err = _run(capsys, *[a.format(tmp=tmp_path) for a in argv])
    assert code == 2 and "must be >=" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "config, needle",
    [
        ('{"policy_frequency": 0}', "'policy_frequency'"),
        ('{"simulation_frequency": 0}', "'simulation_frequency'"),
        ('{"simulation_frequency": -15}', "'simulation_frequency'"),
        ('{"vehicles_count": "many"}', "'vehicles_count' must be an integer"),
        ('{"simulation_frequency": 5, "policy_frequency": 10}', "exceeds"),
    ],
)
def test_highway_env_config_errors_exit_2_naming_the_key(tmp_path, capsys, config, needle):
    """Before: ZeroDivisionError, a numpy concatenate error, or "unknown env 'highway-v0'"."""
    code, _, err = _run(
        capsys, "record", "highway-env", "--duration", "1", "--config", config,
        "--out", str(tmp_path / "a.npz"),
    )  # fmt: skip
    assert code == 2, err
    assert needle in err and "unknown env" not in err and "Traceback" not in err


def test_write_errors_name_the_target_not_the_temp_file(tmp_path, capsys, monkeypatch):
    source = tmp_path / "in.npz"
    _real_logs.sumo_log("highway").save(source)

    def full_disk(file, **arrays):
        raise OSError(28, "No space left on device", getattr(file, "name", str(file)))

    monkeypatch.setattr(np, "savez_compressed", full_disk)
    out = tmp_path / "out.npz"
    code, _, err = _run(capsys, "convert", str(source), "--out", str(out), "--no-progress")
    assert code == 2
    assert str(out) in err and ".tmp" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.npz"]


def test_an_unexpected_exception_exits_3_with_its_traceback(capsys, monkeypatch):
    def broken(args):
        raise RuntimeError("a bug")

    monkeypatch.setattr(cli, "cmd_info", broken)
    code, _, err = _run(capsys, "info", "whatever.npz")
    assert code == cli.EXIT_INTERNAL == 3
    assert "Traceback" in err and "internal error" in err
