"""Regenerate the screenshots in ``docs/images/`` (referenced from ``docs/evaluation.md``).

- ``topdown_frame.png``: a top-down frame (:func:`emdp_drive.render.render_topdown`) of the
  packaged default log, the ego driven off the expert's line so the ghost, the distance and
  the legend all show;
- ``scenario_plot.png``: the report plot of ``cut_in`` under constant velocity (a collision);
- ``report.png``: the HTML report of constant velocity on the basic suite, screenshotted by a
  headless Chromium (Debian: ``apt-get install chromium``); skipped, with a message and exit
  status 1, when no ``chromium`` is on the PATH.

Usage: ``python scripts/make_docs_images.py [--out docs/images]``. Every PNG is checked to be
under 300 KB. Prints the render time per frame [ms].
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from emdp_drive.cli.eval import _plot_png, collect_provenance, write_report
from emdp_drive.envs import EgoReplayEnv
from emdp_drive.evaluation import evaluate, load_suite
from PIL import Image

from emdp_drive.render import TopDownView, render_topdown

ROOT = Path(__file__).resolve().parents[1]
MAX_BYTES = 300_000


def _save_png(image: Image.Image, path: Path) -> None:
    image.save(path, format="PNG", optimize=True)
    size = path.stat().st_size
    if size > MAX_BYTES:
        raise SystemExit(f"{path}: {size} bytes, over the {MAX_BYTES} byte budget")
    print(f"wrote {path} ({image.width}x{image.height}, {size // 1024} KB)")


def topdown_frame(out: Path) -> None:
    """A frame of the default log: car.10 in the middle lane, driven for 2.5 s by a constant
    action (accelerating, straight on) instead of its logged one."""
    env = EgoReplayEnv(ego="car.10", render_mode="rgb_array", seed=0)
    env.reset(options={"episode": 0, "start": 250})
    info: dict = {}
    for _ in range(25):
        *_, info = env.step(np.array([0.6, 0.0], np.float32))
    sim, task = env.task.sim, env.task
    log = task.logs[int(task.demos.episode_info["log_index"][sim.episode[0]])]
    args = (
        sim.responsive[0],
        (float(sim.episode_info["ego_length"][0]), float(sim.episode_info["ego_width"][0])),
        {key: value[0] for key, value in sim.unresponsive.items()},
    )
    options = {"expert": sim.expert[0], "road": log.road, "view": TopDownView()}
    frame = render_topdown(
        *args, **options, agent_type=log.agent_type, log_time=float(info["log_time"])
    )
    started = time.perf_counter()
    repeats = 50
    for _ in range(repeats):
        render_topdown(*args, **options, agent_type=log.agent_type, log_time=1.0)
    per_frame = (time.perf_counter() - started) / repeats * 1000
    print(f"render_topdown {frame.shape[1]}x{frame.shape[0]}: {per_frame:.1f} ms per frame")
    # twice the size, nearest neighbour: the pixels as they are, readable in the docs
    image = Image.fromarray(frame).resize((2 * frame.shape[1], 2 * frame.shape[0]), Image.NEAREST)
    _save_png(image, out / "topdown_frame.png")


def scenario_plot(out: Path) -> None:
    result = evaluate("constant-velocity", [load_suite("basic")["cut_in"]]).results[0]
    path = out / "scenario_plot.png"
    path.write_bytes(_plot_png(result))
    with Image.open(path) as image:
        _save_png(image.copy(), path)


def report_screenshot(out: Path) -> bool:
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        print("report.png: skipped, no chromium on the PATH (apt-get install chromium)")
        return False
    report = evaluate("constant-velocity", "basic")
    with tempfile.TemporaryDirectory() as folder:
        facts = collect_provenance(report, suite="basic")
        write_report(report, folder, provenance=facts)
        shot = Path(folder) / "shot.png"
        subprocess.run(
            [
                browser,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--hide-scrollbars",
                "--window-size=1280,1100",
                f"--screenshot={shot}",
                (Path(folder) / "report.html").as_uri(),
            ],
            check=True,
            capture_output=True,
            timeout=120,
        )
        with Image.open(shot) as image:
            _save_png(image.convert("RGB"), out / "report.png")
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    topdown_frame(args.out)
    scenario_plot(args.out)
    return 0 if report_screenshot(args.out) else 1


if __name__ == "__main__":
    sys.exit(main())
