"""Loading by path: formats told by content (suffix as a hint), companion files refused with the
file to pass instead, load_log / EgoReplayEnv / the CLI on every format, folders converted."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _datasets import scene
from _logs import straight_log
from test_sources_waymo import waymo_dict

from emdp_drive import EgoReplayEnv
from emdp_drive.cli import commands as cli
from emdp_drive.errors import ConfigError, LogFormatError
from emdp_drive.log_replay import load_log
from emdp_drive.sources.detect import (
    convert_folder,
    detect_format,
    read_any,
    read_logs,
    scenario_files,
)
from emdp_drive.sources.tabular import write_table


def _waymo(folder: Path, name: str = "scenario.json") -> Path:
    path = folder / name
    path.write_text(json.dumps(waymo_dict(scene(num_steps=20))))
    return path


def test_formats_are_told_by_content_not_suffix(tmp_path):
    log = straight_log(num_steps=10)
    npz = log.save(tmp_path / "log.npz")
    odd = tmp_path / "no_suffix"
    odd.write_bytes(npz.read_bytes())
    assert detect_format(npz) == detect_format(odd) == "npz"
    table = write_table(log, tmp_path / "log.parquet")
    renamed = tmp_path / "log.bin"
    renamed.write_bytes(table.read_bytes())
    assert detect_format(renamed) == "parquet"
    csv = write_table(log, tmp_path / "t.csv")
    assert detect_format(csv) == "csv"
    scenario = _waymo(tmp_path, "scenario.txt")
    assert detect_format(scenario) == "waymo-json"
    assert load_log(scenario).metadata["source"] == "waymo-json"
    fcd = tmp_path / "fcd.dat"
    fcd.write_text('<?xml version="1.0"?>\n<!-- c -->\n<fcd-export>\n</fcd-export>\n')
    assert detect_format(fcd) == "sumo-fcd"


def test_unknown_and_companion_files_name_the_fix(tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("hello")
    with pytest.raises(LogFormatError, match=r"notes\.txt: unknown log format"):
        detect_format(notes)
    with pytest.raises(LogFormatError, match="notes.txt: unknown log format"):
        load_log(notes)
    archive = tmp_path / "log_map_archive_x.json"
    archive.write_text('{"lane_segments": {}, "drivable_areas": {}}')
    with pytest.raises(LogFormatError, match="Argoverse 2 map"):
        load_log(archive)
    with pytest.raises(LogFormatError, match="no such file"):
        detect_format(tmp_path / "missing.json")
    with pytest.raises(LogFormatError, match="folder"):
        read_any(tmp_path)
    # the suffix is the hint when the content matches nothing: the CSV reader says what is wrong
    broken = tmp_path / "broken.csv"
    broken.write_text("t,id,x\n0,a,1\n")
    with pytest.raises(LogFormatError, match="lacks column"):
        load_log(broken)


def test_env_takes_a_scenario_path(tmp_path):
    env = EgoReplayEnv(str(_waymo(tmp_path)), seed=0)
    obs, info = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape and info["ego_id"] == "101"


def test_read_logs_and_convert_a_folder(tmp_path, capsys):
    data = tmp_path / "data"
    data.mkdir()
    _waymo(data, "a.json")
    _waymo(data, "b.json")
    straight_log(num_steps=10).save(data / "c.npz")
    (data / "README.txt").write_text("not a log")
    (data / ".hidden.json").write_text("{}")
    assert [p.name for p in scenario_files(data)] == ["README.txt", "a.json", "b.json", "c.npz"]
    with pytest.raises(LogFormatError, match="README"):
        read_logs(data)
    (data / "README.txt").unlink()
    assert len(read_logs(data)) == 3
    out = tmp_path / "out"
    (data / "README.txt").write_text("not a log")
    items = list(convert_folder(data, out))
    assert [i.out.name if i.out else None for i in items] == [None, "a.npz", "b.npz", "c.npz"]
    assert "unknown log format" in items[0].skipped
    back = load_log(out / "a.npz")
    assert list(back.agent_type) == ["vehicle", "vehicle", "pedestrian", "cyclist"]
    assert back.road is not None
    assert cli.main(["convert", str(data), "--out", str(tmp_path / "cli")]) == 0
    printed = capsys.readouterr().out
    assert "skipped" in printed and printed.count("wrote") == 3
    with pytest.raises(ConfigError, match="must be a folder"):
        list(convert_folder(data, out / "a.npz"))


def test_cli_info_and_convert_on_a_dataset_file(tmp_path, capsys):
    scenario = _waymo(tmp_path)
    assert cli.main(["info", str(scenario), "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["num_vehicles"] == 4
    assert facts["agent_types"] == {"cyclist": 1, "pedestrian": 1, "vehicle": 2}
    assert cli.main(["info", str(scenario)]) == 0
    assert "agent types:    cyclist x1, pedestrian x1, vehicle x2" in capsys.readouterr().out
    out = tmp_path / "w.csv"
    assert cli.main(["convert", str(scenario), "--out", str(out)]) == 0
    assert np.isclose(load_log(out).dt, 0.1)


def _every_format(folder: Path) -> dict[str, Path]:
    """One file of every dataset format, written by the format tests' writers."""
    import pyarrow.parquet as pq
    import test_sources_argoverse as av2
    import test_sources_commonroad as commonroad
    import test_sources_interaction as interaction
    import test_sources_levelx as levelx
    import test_sources_ngsim as ngsim

    files = {"waymo-json": _waymo(folder)}
    truth = scene(num_steps=30)
    pq.write_table(av2.scenario_table(truth), folder / "scenario_a.parquet")
    files["argoverse2"] = folder / "scenario_a.parquet"
    (folder / "log_map_archive_a.json").write_text(json.dumps(av2.map_archive()))
    files["interaction"] = interaction.write_recording(folder, truth)
    files["levelx"] = levelx.write_recording(folder, scene(num_steps=30, dt=0.04))
    files["ngsim"] = ngsim.write(folder, ngsim.ngsim_rows(scene(num_steps=30, heading0=1.5)))
    files["commonroad"] = folder / "cr.xml"
    files["commonroad"].write_text(commonroad.commonroad_xml(truth))
    return files


def test_every_format_by_path_in_load_log_env_and_cli(tmp_path, capsys):
    files = _every_format(tmp_path)
    for kind, path in files.items():
        assert detect_format(path) == kind, path
        log = load_log(path)
        assert log.metadata["source"] in (kind, "highd"), kind
        env = EgoReplayEnv(str(path), seed=0)
        obs, _ = env.reset(seed=0)
        assert obs.shape == env.observation_space.shape
        assert cli.main(["info", str(path), "--json"]) == 0, kind
        facts = json.loads(capsys.readouterr().out)
        assert facts["num_vehicles"] == log.num_vehicles
    # the folder: companions (map, meta, pedestrian tracks) are read with their scenario
    names = sorted(p.name for p in scenario_files(tmp_path))
    assert names == sorted(p.name for p in files.values())
    out = tmp_path / "out"
    items = list(convert_folder(tmp_path, out))
    assert all(item.skipped is None for item in items) and len(items) == len(files)
    for item in items:
        assert item.out is not None and load_log(item.out).num_vehicles == item.log.num_vehicles
    again = list(convert_folder(tmp_path, out))  # the output folder inside is not re-read
    assert len(again) == len(files)


def test_argoverse_layout_of_one_folder_per_scenario(tmp_path):
    import pyarrow.parquet as pq
    import test_sources_argoverse as av2

    root = tmp_path / "val"
    for name in ("s1", "s2"):
        (root / name).mkdir(parents=True)
        pq.write_table(
            av2.scenario_table(scene(num_steps=12)), root / name / f"scenario_{name}.parquet"
        )
        (root / name / f"log_map_archive_{name}.json").write_text(json.dumps(av2.map_archive()))
    assert [p.name for p in scenario_files(root)] == ["scenario_s1.parquet", "scenario_s2.parquet"]
    assert scenario_files(root, recursive=False) == []
    written = [item.out for item in convert_folder(root, tmp_path / "npz")]
    assert written == [
        tmp_path / "npz" / "s1" / "scenario_s1.npz",
        tmp_path / "npz" / "s2" / "scenario_s2.npz",
    ]
    assert load_log(written[0]).road is not None
