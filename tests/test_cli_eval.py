"""`emdp-drive eval`: reports, plots, clips, exit codes, atomic writes, parser wiring."""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from emdp_drive.cli import eval as cli_eval
from emdp_drive.cli.eval import add_eval_parser, add_fidelity_parser, main, write_report
from emdp_drive.evaluation import evaluate, load_suite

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
        assert f"| [{name}](#scenario-{name}) | **FAIL** |" in markdown
        assert f'<a id="scenario-{name}"></a>' in markdown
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


def test_saved_sb3_model_runs_from_the_command_line(tmp_path, capsys):
    """A plain SB3 ``model.save`` (no task layout) is scored, with one line saying so."""
    from stable_baselines3 import PPO

    from emdp_drive.envs import EgoReplayEnv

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
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "no task layout saved with this model" in warnings[0]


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
    assert len(_gfm_cells(header)) == len(_gfm_cells(delimiter)) == 13
    assert all(set(cell) <= set("-:") for cell in _gfm_cells(delimiter))
    assert all(len(_gfm_cells(row)) == 13 for row in body) and len(body) == 4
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


# --------------------------------------------------------------------------------------------
# Issue 16: the report people would rather read: units, thresholds, provenance, links, JUnit
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def failing_report(tmp_path_factory):
    """constant-velocity on the basic suite: every scenario fails; written by the CLI."""
    out = tmp_path_factory.mktemp("cv") / "report"
    junit = out.parent / "ci" / "results.xml"
    code = main(
        [
            "eval",
            "--policy",
            "constant-velocity",
            "--suite",
            "basic",
            "--report",
            str(out),
            "--no-progress",
            "--junit",
            str(junit),
        ]
    )
    assert code == 1
    return out, junit


class _Page(HTMLParser):
    """The structure of report.html, read with the standard library's parser."""

    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()
        self.links: list[str] = []
        self.images: list[str] = []
        self.headers: list[str] = []
        self.rows: list[list[str]] = []
        self.provenance: dict[str, str] = {}
        self._stack: list[str] = []
        self._text: list[str] = []
        self._term = ""

    def handle_starttag(self, tag, attrs):
        attributes = dict(attrs)
        if "id" in attributes:
            self.ids.add(attributes["id"])
        if tag == "a" and "href" in attributes:
            self.links.append(attributes["href"])
        if tag == "img":
            self.images.append(attributes["src"])
        if tag == "tr":
            self.rows.append([])
        if tag in ("td", "th", "dt", "dd"):
            self._text = []
        self._stack.append(tag)

    def handle_endtag(self, tag):
        text = " ".join("".join(self._text).split())
        if tag == "th" and len(self.rows) == 1:
            self.headers.append(text)
        elif tag == "td":
            self.rows[-1].append(text)
        elif tag == "dt":
            self._term = text
        elif tag == "dd":
            self.provenance[self._term] = text
        if self._stack:
            self._stack.pop()

    def handle_data(self, data):
        self._text.append(data)


def _check_in_browser(browser: str, page: Path, shot: Path) -> None:
    """Chromium draws the page; the FAIL cells come out red and there is text."""
    run = subprocess.run(
        [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--window-size=1280,900",
            f"--screenshot={shot}",
            page.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0 and shot.is_file(), run.stderr[-2000:]
    with Image.open(shot) as image:
        pixels = np.asarray(image.convert("RGB")).astype(int)
    assert pixels.shape[:2] == (900, 1280)
    verdict_red = np.abs(pixels - [0xFB, 0xD5, 0xD5]).sum(-1) <= 6  # tr.fail td.verdict
    assert verdict_red.sum() > 500, "the FAIL cells are styled"
    dark = (pixels.sum(-1) < 200).mean()
    assert 0.005 < dark < 0.5, "text is drawn"


def test_html_report_has_units_thresholds_links_and_provenance(failing_report, tmp_path):
    """The page is parsed with html.parser always; where Debian's ``chromium`` is installed a
    headless Chromium also draws it (.ci/run installs no browser, so CI never needs one)."""
    out, _ = failing_report
    text = (out / "report.html").read_text()
    page = _Page()
    page.feed(text)
    page.close()
    metric_headers = page.headers[3:]
    assert len(metric_headers) >= 10
    assert all(h.endswith("]") and "[" in h for h in metric_headers), metric_headers  # units
    assert "ADE [m]" in metric_headers and "min TTC [s]" in metric_headers
    body = [row for row in page.rows[1:] if row]
    assert [row[0] for row in body] == ["car_following", "cut_in", "merge", "stop_and_go"]
    ade = metric_headers.index("ADE [m]") + 3
    assert all(row[ade].endswith("≤ 1.00") for row in body), "the threshold under each value"
    assert text.count('class="broken"') >= 4
    for name in ("car_following", "cut_in", "merge", "stop_and_go"):
        assert f"#scenario-{name}" in page.links and f"scenario-{name}" in page.ids
        assert f"plots/{name}.png" in page.images and f"clips/{name}.gif" in page.images
        assert (out / "plots" / f"{name}.png").is_file()
    assert "summary" in page.ids and "#summary" in page.links
    facts = page.provenance
    assert facts["package"].startswith("emdp_drive ") and facts["policy"] == "constant-velocity"
    assert facts["suite"].startswith("basic") and len(facts["suite_sha256"]) == 64
    assert facts["date"].endswith("+00:00")
    if (Path(cli_eval.__file__).resolve().parents[1] / ".git").exists():
        assert len(facts["git_commit"].split("+")[0]) == 40
    data = json.loads((out / "report.json").read_text())
    assert data["provenance"] == facts
    browser = shutil.which("chromium")
    if browser is not None:
        _check_in_browser(browser, out / "report.html", tmp_path / "report.png")


def test_junit_xml_lists_each_scenario_as_a_test(failing_report):
    out, copy = failing_report
    root = ET.parse(out / "junit.xml").getroot()
    assert copy.read_bytes() == (out / "junit.xml").read_bytes()  # --junit PATH
    assert root.tag == "testsuites" and root.get("tests") == "4" and root.get("failures") == "4"
    (suite,) = root.findall("testsuite")
    assert suite.get("name") == "basic" and suite.get("errors") == "0"
    cases = suite.findall("testcase")
    assert [c.get("name") for c in cases] == ["car_following", "cut_in", "merge", "stop_and_go"]
    assert {c.get("classname") for c in cases} == {"emdp_drive.basic"}
    messages = {c.get("name"): c.find("failure").get("message") for c in cases}
    assert "allow_collision" in messages["cut_in"] and "max_off_road" in messages["merge"]
    assert "min_ttc: 0 s (limit ≥ 0.5 s) FAILED" in messages["cut_in"]
    properties = {p.get("name"): p.get("value") for p in suite.find("properties")}
    assert properties["policy"] == "constant-velocity" and "date" in properties
    assert "ade = " in cases[0].find("system-out").text


def test_junit_xml_of_a_passing_run_has_no_failures(tmp_path):
    report = evaluate("expert", "basic")
    root = ET.fromstring(cli_eval.junit_xml(report, {"policy": "expert"}))
    assert root.get("failures") == "0"
    assert not root.findall(".//failure") and len(root.findall(".//testcase")) == 4
    write_report(report, tmp_path, plots=False, clips=False)
    assert ET.parse(tmp_path / "junit.xml").getroot().get("tests") == "4"


def test_provenance_hashes_the_policy_file(tmp_path):
    model = tmp_path / "model.zip"
    model.write_bytes(b"not really a model")
    report = evaluate("expert", [load_suite(SUITE)["merge"]], keep_rollouts=False)
    facts = cli_eval.collect_provenance(report, policy=model, suite=SUITE)
    assert facts["policy"] == str(model)
    assert facts["policy_sha256"] == hashlib.sha256(b"not really a model").hexdigest()
    assert facts["suite_sha256"] == hashlib.sha256(SUITE.read_bytes()).hexdigest()
    bare = cli_eval.collect_provenance(report)
    assert "policy_sha256" not in bare and bare["policy"] == "expert"


def test_scenario_plot_is_to_scale_with_traffic_thresholds_and_labels():
    merge = load_suite(SUITE)["merge"]
    result = evaluate("idm", [merge]).results[0]
    figure = cli_eval._plot_figure(result)
    path_ax, *panels = figure.axes[:5]
    assert path_ax.get_aspect() == 1.0  # a turning path: equal aspect, metres both ways
    assert path_ax.get_xlabel() == "x [m]" and path_ax.get_ylabel() == "y [m]"
    labels = [text.get_text() for text in path_ax.texts]
    assert "start" in labels and "logged expert end" in labels
    assert any(label.startswith("collision (t = ") for label in labels)
    legend = [t.get_text() for t in path_ax.get_legend().get_texts()]
    assert legend[:2] == ["ego (simulated)", "logged expert"] and "vehicle" in legend
    assert len(path_ax.collections) >= 4, "road, other road users' tracks and boxes, ego, expert"
    limit_lines = {
        line.get_label(): line.get_color()
        for ax in panels
        for line in ax.get_lines()
        if "limit" in str(line.get_label())
    }
    assert limit_lines["ADE limit ≤ 1"] == "tab:red"  # broken: drawn red
    assert limit_lines["limit ≥ 0.5"] == "tab:red"  # min_ttc
    assert limit_lines["limit ≤ 1"] == "tab:red"  # max_lateral_deviation, broken too
    extremes = [[t.get_text().split()[0] for t in ax.texts] for ax in panels]
    assert extremes == [["final"], ["max"], ["min"], ["min"]], "each panel labels its extreme"
    png = cli_eval._plot_png(result)
    assert png[:4] == b"\x89PNG" and len(png) < 300_000


def _lane_band_share(figure) -> float:
    """The path panel's road (its first collection) as a share of the panel's height."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(figure).draw()
    path_ax = figure.axes[0]
    vertices = np.concatenate([p.vertices for p in path_ax.collections[0].get_paths()])
    rows = path_ax.transData.transform(vertices)[:, 1]
    return float((rows.max() - rows.min()) / path_ax.get_window_extent().height)


def test_a_long_straight_path_is_stretched_across_not_a_thin_strip():
    """Before: equal aspect drew stop_and_go's 355 m of one lane as a strip 3 % of the panel."""
    result = evaluate("idm", [load_suite(SUITE)["stop_and_go"]]).results[0]
    figure = cli_eval._plot_figure(result)
    path_ax = figure.axes[0]
    stretch = path_ax.get_aspect()
    assert stretch in (2.0, 5.0, 10.0, 20.0)
    assert f"×{stretch:g}" in path_ax.get_ylabel() and "[m]" in path_ax.get_ylabel()
    assert "[m]" in path_ax.get_xlabel() and "not to scale" in path_ax.get_title()
    assert _lane_band_share(figure) > 0.1
    low, high = path_ax.get_xlim()
    assert low < 0 < 350 < high, "along the path from the start, in metres"


def test_extreme_labels_stay_inside_their_panels():
    """Before: merge's "max |·|" label (at the panel's lowest point) sat on the x axis."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    result = evaluate("idm", [load_suite(SUITE)["merge"]]).results[0]
    figure = cli_eval._plot_figure(result)
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    renderer = canvas.get_renderer()
    for ax in figure.axes[1:5]:
        frame = ax.get_window_extent(renderer)
        for text in ax.texts:
            box = text.get_window_extent(renderer)
            assert frame.y0 <= box.y0 and box.y1 <= frame.y1, (ax.get_title(), text.get_text())
            assert frame.x0 <= box.x0 and box.x1 <= frame.x1, (ax.get_title(), text.get_text())
    lateral = [t.get_text() for t in figure.axes[2].texts]
    assert lateral and lateral[0].startswith("max |·| ") and "-" not in lateral[0]


def test_the_end_marker_and_the_panels_share_one_clock():
    """Every time in the plot is since the scenario's start; the title gives the log's."""
    from dataclasses import replace

    late = replace(load_suite(SUITE)["car_following"], start=5.0)
    result = evaluate("idm", [late]).results[0]
    assert result.log_start == pytest.approx(5.0)
    figure = cli_eval._plot_figure(result)
    path_ax, distance_ax = figure.axes[0], figure.axes[1]
    (end,) = [t.get_text() for t in path_ax.texts if t.get_text().startswith("ego end")]
    panel_end = float(np.nanmax(distance_ax.get_lines()[0].get_xdata()))
    assert end == f"ego end (t = {panel_end:.1f} s)"
    assert distance_ax.get_xlabel() == "t since start [s]"
    assert "t = 0 is 5.0 s in the log" in figure._suptitle.get_text()


def test_clip_frames_carry_time_types_and_share_one_zoom():
    cut_in = load_suite(SUITE)["cut_in"]
    result = evaluate("constant-velocity", [cut_in]).results[0]
    frames, _ = cli_eval._clip_frames(result)
    assert len({frame.shape for frame in frames}) == 1
    height, width, _ = frames[0].shape
    assert (width, height) == cli_eval.CLIP_VIEW_PX and width >= 800 and height >= 400
    headers = np.stack([frame[:20] for frame in frames])
    assert (np.diff(headers.astype(int), axis=0) != 0).any(axis=(1, 2, 3)).all(), (
        "the time in the header changes every frame"
    )
    assert result.agent_type is not None and result.log_start == pytest.approx(cut_in.log.t0)
    assert cli_eval._clip_title(result) == "cut_in · sumo-fcd · ego 'ego'", "names the source"
    assert "(sumo-fcd log)" in cli_eval._plot_figure(result)._suptitle.get_text()


def test_a_clip_ends_on_the_collision_and_marks_it():
    """Before: the clip's stride could skip the last step, and nothing marked the overlap."""
    from emdp_drive.render import COLLISION_COLOUR

    scenario = load_suite(SUITE)["cut_in"]
    result = evaluate("constant-velocity", [scenario], terminate_on_collision=True).results[0]
    assert result.termination == "collision"
    frames, stride = cli_eval._clip_frames(result, max_frames=7)
    assert stride > 1

    def marked(frame) -> int:
        scene = frame[20:-20].astype(int)
        return int((np.abs(scene - COLLISION_COLOUR).sum(-1) <= 2).sum())

    assert marked(frames[-1]) > 100, "the ego and the vehicle it hits, outlined"
    assert marked(frames[0]) == 0


def _late_ego_log(tmp_path: Path) -> Path:
    """A log whose recorded ego enters 2.9 s in, as ``emdp-drive record sumo`` writes them (the
    ego is inserted after the warm-up), saved as ``log.npz``."""
    from dataclasses import replace

    from emdp_drive.synthetic import lane_change_log

    log = lane_change_log(duration=12.0, seed=0)
    return replace(log, ego=1).save(tmp_path / "log.npz")  # 'veh1': steps 29..120


def test_a_log_just_recorded_is_scored_over_its_egos_presence(tmp_path, capsys):
    """Before: ``eval --suite log.npz`` exited 2 ("field 'ego' = np.str_('ego') is absent at
    t = 0 s") for an ego that enters after the log's start; a suite file had to be written."""
    path = _late_ego_log(tmp_path)
    out = tmp_path / "report"
    code = main(["eval", "--policy", "expert", "--suite", str(path), "--report", str(out),
                 "--no-progress", "--no-clips"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    (scenario,) = json.loads((out / "report.json").read_text())["scenarios"]
    assert scenario["ego"] == "veh1" and scenario["steps"] == 121 - 29 - 1
    assert (out / "report.md").is_file()
    report = evaluate("expert", path)  # the Python entry point, the same window
    assert report.passed and report.results[0].metrics["duration"] == pytest.approx(9.1)


def test_ego_start_and_end_choose_what_a_log_scores(tmp_path, capsys):
    path = _late_ego_log(tmp_path)
    out = tmp_path / "report"
    code = main(["eval", "--policy", "expert", "--suite", str(path), "--report", str(out),
                 "--no-progress", "--no-clips", "--ego", "veh11", "--start", "1.0",
                 "--end", "3.5"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    (scenario,) = json.loads((out / "report.json").read_text())["scenarios"]
    # veh11 is there 0..4 s; the window cuts it to 1.0..3.5 s: 26 poses, 25 steps
    assert scenario["ego"] == "veh11" and scenario["steps"] == 25
    report = evaluate("expert", path, egos="veh11", start=1.0, end=3.5)
    assert report.results[0].metrics["duration"] == pytest.approx(2.5)
    code = main(["eval", "--policy", "expert", "--suite", str(path), "--report", str(out),
                 "--no-progress", "--ego", "veh11", "--start", "5"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "between 5 s and the end" in err and "'veh11' is there 0..4 s" in err
    assert "np.str_" not in err
    code = main(["eval", "--policy", "expert", "--suite", str(SUITE), "--report", str(out),
                 "--no-progress", "--start", "1"])  # fmt: skip
    assert code == 2 and "'start'/'end' apply to logs" in capsys.readouterr().err
    code = main(["eval", "--policy", "expert", "--suite", str(path), "--report", str(out),
                 "--no-progress", "--ego", "veh1", "--egos", "all"])  # fmt: skip
    assert code == 2 and "give one of them" in capsys.readouterr().err


def test_an_unknown_packaged_suite_name_lists_the_packaged_ones(tmp_path, capsys):
    code = main(["eval", "--policy", "expert", "--suite", "basci", "--report", str(tmp_path),
                 "--no-progress"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "packaged suite (basic)" in err and "emdp-drive record" not in err
    assert "did you mean 'basic'?" in err


def test_an_ignored_algo_and_ignored_options_are_warned_about_in_one_line(tmp_path, capsys):
    """Before: ``--algo ppo`` with a BC ``.pt`` and ``--workers`` without ``--simulator sumo``
    were dropped without a word."""
    from emdp_drive.baselines.bc import BCConfig, BehaviourCloning
    from emdp_drive.envs import EgoReplayEnv

    path = _late_ego_log(tmp_path)
    env = EgoReplayEnv(path)
    BehaviourCloning.for_env(env, BCConfig(seed=0)).save(tmp_path / "bc.pt", layout=env)
    code = main(["eval", "--policy", str(tmp_path / "bc.pt"), "--algo", "ppo", "--suite",
                 str(path), "--report", str(tmp_path / "out"), "--no-progress", "--no-clips",
                 "--workers", "4"])  # fmt: skip
    assert code in (0, 1)
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warnings) == 2, warnings
    assert any("algo 'ppo' ignored: a .pt is a BC policy" in line for line in warnings)
    assert any(
        line.endswith("--workers ignored: it applies to --simulator sumo only") for line in warnings
    )
    code = main(["eval", "--policy", "expert", "--suite", str(path), "--report",
                 str(tmp_path / "ok"), "--no-progress", "--no-clips"])  # fmt: skip
    assert code == 0 and "warning" not in capsys.readouterr().err


def _drawn(figure):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    return canvas.get_renderer()


def test_path_labels_overlap_neither_each_other_nor_the_legend():
    """Before: merge's "min gap 14.4 m (t = 18.9 s)" covered "logged expert end" (labels were
    spaced by a guess of their width along the path, whatever the marks' heights)."""
    result = evaluate("constant-velocity", [load_suite(SUITE)["merge"]]).results[0]
    figure = cli_eval._plot_figure(result)
    renderer = _drawn(figure)
    path_ax = figure.axes[0]
    boxes = [text.get_window_extent(renderer) for text in path_ax.texts]
    assert len(boxes) >= 4, [t.get_text() for t in path_ax.texts]
    boxes.append(path_ax.get_legend().get_window_extent(renderer))
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not a.overlaps(b), [t.get_text() for t in path_ax.texts]


def test_metric_panels_show_no_offset_text_for_numerical_noise(tmp_path):
    """Before: the expert replay's lateral offset (1e-9 to 1e-5 m) was drawn as a curve with a
    "1e-9" multiplier over the panel's title."""
    from dataclasses import replace

    from emdp_drive.evaluation.metrics import Thresholds

    bare = replace(load_suite(SUITE)["merge"], thresholds=Thresholds())  # as a bare log's
    result = evaluate("expert", [bare]).results[0]
    lateral = cli_eval._series(result)["lateral"]
    assert 0 < np.nanmax(np.abs(lateral)) < 1e-4, "the expert replays itself up to rounding"
    figure = cli_eval._plot_figure(result)
    _drawn(figure)
    for ax in figure.axes[1:5]:
        assert ax.yaxis.get_offset_text().get_text() == "", ax.get_title()
        low, high = ax.get_ylim()
        assert high - low >= 0.1 - 1e-12, ax.get_title()


def test_figures_drawn_by_forked_workers_are_the_serial_ones(tmp_path):
    """``write_report(workers=N)`` spreads the plots and clips over forked processes; every
    file must be byte for byte the one this process draws, and the report must link them."""
    report = evaluate("constant-velocity", load_suite(SUITE))
    facts = {"policy": "constant-velocity"}  # the same provenance: no time stamps
    serial = write_report(report, tmp_path / "one", workers=1, provenance=facts)
    spread = write_report(report, tmp_path / "two", workers=2, provenance=facts)
    figures = sorted(
        p.relative_to(tmp_path / "one")
        for p in (tmp_path / "one").rglob("*")
        if p.suffix in (".png", ".gif")
    )
    assert len([p for p in figures if p.suffix == ".gif"]) >= 2 and len(figures) >= 6
    for name in figures:
        assert (tmp_path / "two" / name).read_bytes() == (tmp_path / "one" / name).read_bytes()
    assert serial["markdown"].read_text() == spread["markdown"].read_text().replace(
        "/two/", "/one/"
    )
