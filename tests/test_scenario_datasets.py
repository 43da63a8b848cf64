"""Many scenarios as one dataset: egos chosen per log, folders / globs / lists of files of any
format, splits by file, and every entry point (task, vector envs, sharded training, evaluate,
the CLI) over a folder whose files have different vehicle ids."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from _folders import womd_folder

from emdp_drive.cli.commands import main
from emdp_drive.egos import ego_columns, moving_mask
from emdp_drive.envs.task import DrivingTask
from emdp_drive.errors import ConfigError, EmdpError
from emdp_drive.evaluation import evaluate
from emdp_drive.log_replay import DrivingLog
from emdp_drive.sources.collection import load_logs, log_files, split_files


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("womd")
    womd_folder(root, count=4)
    return root


@pytest.fixture(scope="module")
def logs(folder) -> list[DrivingLog]:
    return load_logs(folder)


def ids_of(log: DrivingLog, columns: list[int]) -> list[str]:
    return [str(log.ids[c]) for c in columns]


# -- ego selection --------------------------------------------------------------------------------


def test_selectors_pick_per_log_by_the_datasets_own_rules(logs):
    log = logs[1]  # ids 1101 (SDC), 1007 (to predict), 1055 pedestrian, 1009 cyclist, 1500 parked
    assert ids_of(log, ego_columns(log, "interest")) == ["1101", "1007", "1500"]
    assert ids_of(log, ego_columns(log, "moving")) == ["1101", "1007"]
    assert ego_columns(log, "all") == [0, 1, 2, 3, 4]
    assert ego_columns(log, None) == [0]  # the reader's default ego: the SDC


def test_moving_counts_reach_not_path_length():
    steps = 50
    x = np.zeros((steps, 2))
    x[:, 0] = 0.04 * (-1.0) ** np.arange(steps)  # jitter: 2 m of path, 4 cm of reach
    x[:, 1] = np.linspace(0.0, 6.0, steps)
    log = DrivingLog.create(
        x=x, y=np.zeros((steps, 2)), heading=np.zeros((steps, 2)), speed=np.zeros((steps, 2)),
        length=np.full(2, 4.5), width=np.full(2, 1.8), valid=np.ones((steps, 2), bool), dt=0.1,
    )  # fmt: skip
    assert moving_mask(log).tolist() == [False, True]


def test_broken_agents_are_left_out_unless_asked(logs):
    log = logs[0]
    marked = replace(log, metadata={**log.metadata, "broken_agents": ["7"]})
    assert ids_of(marked, ego_columns(marked, "moving")) == ["101"]
    assert ids_of(marked, ego_columns(marked, "moving", include_broken=True)) == ["101", "7"]
    assert ids_of(marked, ego_columns(marked, ["7"])) == ["7"]  # explicit ids as given


def test_per_log_mapping_list_and_predicate(logs, folder):
    mapping = {"scene-2.json": ["2007"], 0: "moving", str(folder / "scene-3.json"): None}
    chosen = [ids_of(log, ego_columns(log, mapping, index=i)) for i, log in enumerate(logs)]
    assert chosen == [["101", "7"], [], ["2007"], ["3101"]]
    per_log = [["7"], None, "all", ["3009", "3101"]]
    chosen = [
        ids_of(log, ego_columns(log, per_log, index=i, count=4)) for i, log in enumerate(logs)
    ]
    assert chosen == [["7"], ["1101"], ["2101", "2007", "2055", "2009", "2500"], ["3009", "3101"]]

    def fast_cars(log: DrivingLog) -> np.ndarray:
        return (log.agent_type == "vehicle") & (log.speed.max(axis=0) > 13.0)

    assert [ids_of(log, ego_columns(log, fast_cars)) for log in logs[:2]] == [["7"], ["1007"]]


def test_bad_specs_name_the_log_and_the_fix(logs):
    with pytest.raises(ConfigError, match=r"scene-1\.json.*unknown vehicle id '7'"):
        DrivingTask(logs, ego="7")  # log 0 has it, log 1 does not
    with pytest.raises(ConfigError, match="field 'ego': key 'nope.json' names none of the 4"):
        DrivingTask(logs, ego={"nope.json": "all"})
    with pytest.raises(ConfigError, match="2 per-log entries for 4 logs"):
        DrivingTask(logs, ego=[["7"], None])
    with pytest.raises(ConfigError, match="mask of shape"):
        DrivingTask(logs, ego=lambda log: np.ones(2, bool))


# -- files, folders, globs, splits ----------------------------------------------------------------


def test_folder_glob_and_list_give_the_same_logs(folder, logs):
    by_glob = load_logs(str(folder / "scene-*.json"))
    files = log_files(folder)
    by_list = load_logs([files[0], str(folder / "scene-[123].json")])
    for other in (by_glob, by_list):
        assert [log.metadata["path"] for log in other] == [str(p) for p in files]
        assert all(np.array_equal(a.x, b.x) for a, b in zip(other, logs, strict=True))
    with pytest.raises(ConfigError, match="matches no file"):
        load_logs(str(folder / "*.parquet"))
    with pytest.raises(EmdpError, match="no such file"):
        DrivingTask(folder / "missing.json")
    with pytest.raises(ConfigError, match="missing-folder: no such file or folder"):
        log_files([files[0], folder / "missing-folder"])  # named here, not after a split


def test_split_by_file_is_seeded_disjoint_and_complete():
    files = [f"f{k}" for k in range(24)]
    parts = split_files(files, (16, 4, 4), seed=3)
    assert [len(p) for p in parts] == [16, 4, 4]
    assert sorted(f for part in parts for f in part) == sorted(files)
    assert parts == split_files(files, (16, 4, 4), seed=3)
    assert parts != split_files(files, (16, 4, 4), seed=4)
    assert [len(p) for p in split_files(files, (0.7, 0.15, 0.15), seed=0)] == [17, 4, 3]
    with pytest.raises(ConfigError, match="neither count"):
        split_files(files, (10, 4), seed=0)


# -- entry points over a folder -------------------------------------------------------------------


def test_task_and_vector_envs_over_a_folder_with_per_log_egos(folder):
    from emdp_drive.envs import EgoReplayVecEnv

    task = DrivingTask(folder, ego="moving", num_slots=8, seed=0)
    info = task.demos.episode_info
    assert len(task.logs) == 4 and len(info["log_index"]) == 8  # 2 moving cars per file
    egos = {
        (int(i), str(task.logs[int(i)].ids[int(c)]))
        for i, c in zip(info["log_index"], info["ego_column"], strict=True)
    }
    assert egos == {(k, str(1000 * k + n)) for k in range(4) for n in (101, 7)}
    venv = EgoReplayVecEnv(str(folder / "*.json"), num_envs=4, seed=0, ego="moving")
    obs = venv.reset()
    assert obs.shape == (4, venv.observation_space.shape[0]) and np.all(np.isfinite(obs))


def test_sharded_training_over_a_converted_folder_selects_egos_per_log(folder, tmp_path):
    from emdp_drive.dataset import LogDataset
    from emdp_drive.envs.sharded import ShardedVecEnv
    from emdp_drive.sources.detect import convert_folder

    list(convert_folder(folder, tmp_path / "npz"))
    dataset = LogDataset(tmp_path / "npz")
    venv = ShardedVecEnv(dataset, 4, shard_logs=2, rotate_every=50, seed=0, ego="moving")
    try:
        venv.reset()
        seen = []
        for _ in range(120):  # past two rotations
            venv.step(np.zeros((4, 2), np.float32))
            seen.append((tuple(venv.shard_indices), len(venv.task.demos.lengths)))
    finally:
        venv.close()
    assert {count for _, count in seen} == {4}  # 2 logs x 2 moving cars, whatever the shard
    assert len({shard for shard, _ in seen}) >= 2
    assert all(dataset.load(i).metadata["path"].endswith(".npz") for i in range(len(dataset)))


def test_evaluate_a_folder_scores_every_chosen_ego_over_its_presence(folder, logs):
    report = evaluate("expert", folder, egos="moving")
    names = [r.name for r in report.results]
    assert names == [f"scene-{k}:{1000 * k + n}" for k in range(4) for n in (101, 7)]
    assert all(r.steps == logs[0].num_steps - 1 for r in report.results)  # the whole log
    totals = report.to_dict()["summary"]
    assert totals["episodes"] == 8
    assert totals["ade"] == pytest.approx(np.mean([r.metrics["ade"] for r in report.results]))
    assert totals["ade"] < 0.05 and totals["collision_rate"] == 0.0
    interest = evaluate("constant-velocity", folder, egos="interest")
    assert len(interest.results) == 12  # SDC, the car ahead and the parked car of each file


def test_a_log_whose_ego_appears_late_is_scored_over_its_presence(logs):
    log = logs[0]
    valid = log.valid.copy()
    valid[:12, 0] = False  # the ego arrives 1.2 s in
    late = DrivingLog.create(
        x=log.x, y=log.y, heading=log.heading, speed=log.speed, length=log.length,
        width=log.width, valid=valid, ids=log.ids, dt=log.dt, ego=0, road=log.road,
    )  # fmt: skip
    result = evaluate("expert", late).results[0]
    assert result.steps == log.num_steps - 12 - 1
    assert result.metrics["ade"] < 0.05


def test_cli_eval_takes_a_folder_egos_and_idm(folder, tmp_path, capsys):
    out = tmp_path / "report"
    code = main(["eval", "--policy", "idm", "--suite", str(folder), "--egos", "moving",
                 "--report", str(out), "--no-clips", "--no-progress"])  # fmt: skip
    assert code in (0, 1)
    data = json.loads((out / "report.json").read_text())
    assert data["summary"]["episodes"] == 8 and len(data["scenarios"]) == 8
    assert data["policy"] == "idm"
    assert set(data["summary"]) == {"ade", "fde", "collision_rate", "off_road_rate", "episodes"}
    assert "over 8 egos: ADE" in capsys.readouterr().out


@pytest.mark.slow
def test_cli_train_ppo_and_bc_then_eval_the_models(folder, tmp_path):
    model = tmp_path / "ppo.zip"
    assert main(["train", "--logs", str(folder), "--out", str(model), "--steps", "512",
                 "--no-progress", "--quiet"]) == 0  # fmt: skip
    from emdp_drive.layout import load_policy

    saved = load_policy(model)
    spec = saved.task_layout.policy
    # real data: the residual sits on the IDM variant the validation files preferred
    assert spec["kind"] == "residual" and spec["reference"] == "idm"
    assert spec["reference_options"]["desired_speed"] in ("hold", "leader", "limit")
    assert saved.model.reference.desired_speed == spec["reference_options"]["desired_speed"]
    assert saved.task_layout.kernel.max_steer == pytest.approx(0.6)  # urban turns
    bc = tmp_path / "bc.pt"
    assert main(["train", "--logs", str(folder), "--out", str(bc), "--method", "bc",
                 "--no-progress", "--quiet"]) == 0  # fmt: skip
    for policy in (model, bc):
        out = tmp_path / f"report-{policy.stem}"
        code = main(["eval", "--policy", str(policy), "--suite", str(folder), "--egos",
                     "moving", "--report", str(out), "--no-clips", "--no-progress"])  # fmt: skip
        assert code in (0, 1)
        summary = json.loads((out / "report.json").read_text())["summary"]
        assert summary["episodes"] == 8 and np.isfinite(summary["ade"])
    assert main(["train", "--logs", str(folder), "--out", str(tmp_path / "m.pt")]) == 2


def test_a_reference_factory_evaluates_like_the_named_policy(folder):
    from emdp_drive.baselines.recipe import FromFactory, IDMReference

    bound = evaluate(FromFactory(IDMReference("hold")), folder, egos="moving")
    named = evaluate("idm", folder, egos="moving")
    assert [r.metrics["ade"] for r in bound.results] == [r.metrics["ade"] for r in named.results]
    with pytest.raises(ConfigError, match="for_task"):
        FromFactory(IDMReference()).predict(np.zeros((1, 4)))
