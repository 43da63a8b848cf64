"""docs/images: the screenshots docs/evaluation.md shows exist, stay small, and the script that
makes them runs."""

from __future__ import annotations

import importlib.util
import re
import shutil
from pathlib import Path

import numpy as np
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


SOURCE_IMAGES = (
    "sumo-fcd", "csv", "waymo-json", "waymo-tfrecord", "argoverse2", "interaction", "levelx",
    "ngsim", "commonroad",
)  # fmt: skip


def test_the_sources_doc_shows_a_picture_per_format():
    text = (ROOT / "docs" / "sources.md").read_text(encoding="utf-8")
    shown = re.findall(r"!\[[^\]]*\]\(images/sources/([\w.-]+)\.png\)", text)
    assert sorted(shown) == sorted(SOURCE_IMAGES)
    for name in SOURCE_IMAGES:
        path = ROOT / "docs" / "images" / "sources" / f"{name}.png"
        assert 0 < path.stat().st_size < 120_000, name
        with Image.open(path) as image:
            assert image.format == "PNG" and image.size == (480, 240)


def test_the_source_pictures_regenerate(tmp_path):
    spec = importlib.util.spec_from_file_location(
        "make_source_images", ROOT / "scripts" / "make_source_images.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--out", str(tmp_path), "--only", "waymo-tfrecord", "interaction"]) == 0
    for name in ("waymo-tfrecord", "interaction"):
        with Image.open(tmp_path / f"{name}.png") as image:
            pixels = np.asarray(image.convert("RGB"))
        assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 4  # road, ego, text: not blank
