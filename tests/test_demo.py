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
