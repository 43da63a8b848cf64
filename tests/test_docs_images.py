"""docs/images: the screenshots docs/evaluation.md shows exist, stay small, and the script that
makes them runs."""

from __future__ import annotations

import importlib.util
import re
import shutil
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
IMAGES = ("topdown_frame.png", "scenario_plot.png", "report.png")
MAX_BYTES = 300_000


def _script():
    spec = importlib.util.spec_from_file_location(
        "make_docs_images", ROOT / "scripts" / "make_docs_images.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_evaluation_doc_shows_the_committed_screenshots():
    text = (ROOT / "docs" / "evaluation.md").read_text(encoding="utf-8")
    shown = set(re.findall(r"!\[[^\]]*\]\(images/([\w.-]+)\)", text))
    assert shown == set(IMAGES)
    for name in IMAGES:
        path = ROOT / "docs" / "images" / name
        assert 0 < path.stat().st_size < MAX_BYTES, name
        with Image.open(path) as image:
            assert image.format == "PNG" and min(image.size) >= 300


def test_the_script_regenerates_the_frame_and_the_plot(tmp_path):
    script = _script()
    script.topdown_frame(tmp_path)
    script.scenario_plot(tmp_path)
    for name in ("topdown_frame.png", "scenario_plot.png"):
        assert 0 < (tmp_path / name).stat().st_size < MAX_BYTES
    if shutil.which("chromium"):  # the report screenshot needs a browser; CI installs none
        assert script.report_screenshot(tmp_path)
        assert 0 < (tmp_path / "report.png").stat().st_size < MAX_BYTES
