"""examples/demo.py: its training curve picture and its section on the packaged suite."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _demo():
    spec = importlib.util.spec_from_file_location("emdp_demo", ROOT / "examples" / "demo.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


CURVE = [(0, 2.196), (8192, 2.19), (16384, 2.19), (24576, 2.185), (32768, 2.186)]


def test_the_curve_names_what_it_plots_and_marks_off_scale_lines():
    """Before: titled "lower is better", and constant velocity (far above) was a legend entry
    of a line outside the axes."""
    demo = _demo()
    references = {"BC": 2.3, "IDM": 2.195, "constant velocity": 12.3}
    figure, off_scale = demo.curve_figure(CURVE, references, 100)
    (ax,) = figure.axes
    assert off_scale == ["constant velocity"]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert not any("constant velocity" in label for label in legend)
    assert any(label.startswith("BC") for label in legend)
    low, high = ax.get_ylim()
    assert low < min(v for _, v in CURVE) and max(2.3, 2.196) < high < 12.3
    notes = [t.get_text() for t in ax.texts]
    assert notes == ["↑ constant velocity: 12.30 m (off scale)"]
    assert "ADE" in ax.get_title() and "lower is better" not in ax.get_title()
    assert "lower is better" in ax.get_ylabel() and "[m]" in ax.get_ylabel()
    for line in ax.get_lines()[1:]:  # every reference line drawn is inside the y-range
        assert low < float(np.mean(line.get_ydata())) < high


def test_the_suite_section_says_what_the_model_was_not_trained_on():
    """Before: the demo's model failed all 4 scenarios of the packaged suite with no word why."""
    demo = _demo()
    text, reports = demo.suite_section("idm", {"highway"}, 10.0)
    assert len(reports["PPO"].results) == 4 and reports["expert replay"].passed
    for name in ("car_following", "cut_in", "merge", "stop_and_go"):
        assert f"| {name} | no ({name}) |" in text
    assert "4 of the 4 scenarios" in text and "never saw" in text
    assert "falls behind" in text and "collides at t = " in text
    assert "expert replay passes 4/4" in text and "0/4 scenarios pass" in text
    seen, _ = demo.suite_section("idm", {"stop_and_go"}, 10.0)
    assert "| stop_and_go | yes (stop_and_go) |" in seen and "3 of the 4 scenarios" in seen


def test_the_demo_plans_one_bar_whose_total_is_the_sum_of_its_phases():
    """Before: a bar per phase and per model, each restarting, with no overall ETA."""
    from emdp_drive import warmup
    from emdp_drive._progress import PlannedBar
    from emdp_drive.baselines.recipe import DrivingRecipe, planned_timesteps

    demo = _demo()
    args = demo.parse_args([])
    phases = demo.plan(args)
    units = {phase.name: phase.units for phase in phases}
    # the PPO timesteps really trained: 5 chunks of 8,000 in rollouts of 16 x 256 = 4,096
    assert units["PPO (eMDP)"] == planned_timesteps(40_000, 8_000, 4_096) == 40_960
    assert units["PPO (eMDP)"] == DrivingRecipe(steps=40_000, **demo.PPO_RECIPE).timesteps_trained
    assert units["Pong PPO"] == 20_480  # 20,000 asked, rollouts of 4 x 256
    assert units["reference policies"] == 4 * args.episodes
    bar = PlannedBar(phases, enabled=False)
    assert bar.total == sum(phase.work for phase in phases)
    for phase in phases:  # what the demo's loop sends to each phase
        bar.start(phase.name)
        bar.update(phase.units)
        assert bar.n == sum(p.work for p in phases[: phases.index(phase) + 1])
    bar.close()
    assert bar.n == bar.total and bar.counted == units
    # a first run: the compilation is a phase of its own, weighed by its measured seconds
    first = demo.plan(args, ["driving"])
    assert first[0].name.startswith("compiling") and first[1:] == phases
    assert first[0].work == warmup.GROUPS["driving"].seconds
    no_game = demo.plan(demo.parse_args(["--game-steps", "0", "--ppo-steps", "1000"]))
    assert not any(phase.name.startswith("Pong") for phase in no_game)
    assert {p.name: p.units for p in no_game}["PPO (eMDP)"] == 4_096
