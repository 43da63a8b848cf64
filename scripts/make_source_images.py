"""The top-down pictures of docs/sources.md: one log of every format, as its reader gives it.

Each format's file is written by that format's test writer (``tests/``: the fixtures our tests
write from the format's published schema; SUMO records its shipped highway scenario), read back
by ``load_log`` (detection by content), and drawn by ``EgoReplayEnv.render`` at a middle step:
the road the reader built, every road user in its own colour by agent type, the ego.

Usage: ``python scripts/make_source_images.py [--out docs/images/sources] [--only waymo-json]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
MAX_BYTES = 120_000


def write_files(folder: Path) -> dict[str, tuple[Path, dict]]:
    """format name -> (file, reader options) for every format, written into ``folder``."""
    import pyarrow.parquet as pq
    import test_sources_argoverse as av2
    import test_sources_commonroad as commonroad
    import test_sources_interaction as interaction
    import test_sources_lanelet2 as lanelet2
    import test_sources_levelx as levelx
    import test_sources_ngsim as ngsim
    import test_sources_waymo_tfrecord as tfrecord
    from _datasets import scene
    from test_sources_waymo import waymo_dict

    from emdp_drive.sources.tabular import write_table
    from emdp_drive.synthetic import lane_change_log

    truth = scene(num_steps=40)
    files: dict[str, tuple[Path, dict]] = {}
    path = folder / "scenario.json"
    path.write_text(json.dumps(waymo_dict(truth)))
    files["waymo-json"] = (path, {})
    path = folder / "training.tfrecord-00000-of-01000"
    lane = [np.array([[-20.0, 2.0], [40.0, 2.0], [100.0, 2.0]])]
    path.write_bytes(tfrecord._record(tfrecord._scenario("s", tfrecord._tracks(40), 0, lane)))
    files["waymo-tfrecord"] = (path, {})
    (folder / "av2").mkdir()
    pq.write_table(av2.scenario_table(truth), folder / "av2" / "scenario_a.parquet")
    (folder / "av2" / "log_map_archive_a.json").write_text(json.dumps(av2.map_archive()))
    files["argoverse2"] = (folder / "av2" / "scenario_a.parquet", {})
    (folder / "interaction").mkdir()
    tracks = interaction.write_recording(folder / "interaction", truth)
    osm = lanelet2._two_lanes(
        folder / "interaction" / "map.osm_xy", lambda x, y: f'x="{x}" y="{y}"'
    )
    files["interaction"] = (tracks, {"map": osm})
    (folder / "levelx").mkdir()
    files["levelx"] = (levelx.write_recording(folder / "levelx", scene(num_steps=100, dt=0.04)), {})
    (folder / "ngsim").mkdir()
    rows = ngsim.ngsim_rows(scene(num_steps=40, heading0=1.5))
    files["ngsim"] = (ngsim.write(folder / "ngsim", rows), {})
    path = folder / "cr.xml"
    path.write_text(commonroad.commonroad_xml(truth))
    files["commonroad"] = (path, {})
    files["csv"] = (write_table(lane_change_log(seed=0, duration=10.0), folder / "log.csv"), {})
    return files


def sumo_file(folder: Path) -> Path:
    from emdp_drive.sources.sumo import record_sumo

    log = record_sumo("highway", duration=20.0, seed=0)
    return log.save(folder / "highway.npz")


def picture(path: Path, options: dict, out: Path) -> None:
    from emdp_drive import load_log
    from emdp_drive.envs import EgoReplayEnv
    from emdp_drive.sources.detect import read_any

    log = read_any(path, **options) if options else load_log(path)
    from emdp_drive.render import TopDownView

    view = TopDownView(width_px=480, height_px=240, min_span_m=90.0, max_span_m=160.0)
    env = EgoReplayEnv(log, render_mode="rgb_array", seed=0, terminations=(), view=view)
    middle = max(int(env.task.demos.lengths[0]) // 2, 0)
    env.reset(options={"episode": 0, "start": middle})
    frame = env.render()
    assert frame is not None
    image = Image.fromarray(frame)
    image.save(out, format="PNG", optimize=True)
    size = out.stat().st_size
    if size > MAX_BYTES:
        raise SystemExit(f"{out}: {size} bytes, over the {MAX_BYTES} byte budget")
    print(f"wrote {out} ({image.width}x{image.height}, {size // 1024} KB)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images" / "sources")
    parser.add_argument("--only", nargs="*", help="only these formats")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = write_files(folder)
        if not args.only or "sumo-fcd" in args.only:
            files["sumo-fcd"] = (sumo_file(folder), {})
        for name, (path, options) in files.items():
            if args.only and name not in args.only:
                continue
            picture(path, options, args.out / f"{name}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
