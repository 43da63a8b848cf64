"""SUMO source: real recordings of the shipped scenarios, conversion against SUMO's own numbers,
replay fidelity, streaming, and one test per malformed-file error."""

from __future__ import annotations

import dataclasses
import gzip
import re
import tracemalloc
from pathlib import Path

import _real_logs
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import ConfigError, LogFormatError
from emdp_drive.log_replay import DrivingLog
from emdp_drive.sources import _stream
from emdp_drive.sources.sumo import (
    SUMO_VCLASS_SIZES,
    list_scenarios,
    read_fcd,
    read_sumo_net,
    read_vtypes,
    record_sumo,
    resolve_scenario,
)

SCENARIOS = Path(__file__).resolve().parents[1] / "emdp_drive" / "scenarios"


@pytest.fixture(scope="module")
def highway() -> tuple[DrivingLog, Path]:
    return _real_logs.sumo_recording("highway")


@pytest.fixture(scope="module")
def onramp() -> tuple[DrivingLog, Path]:
    return _real_logs.sumo_recording("onramp")


def _front_bumper_grid(log: DrivingLog, fcd: Path) -> dict[str, np.ndarray]:
    """SUMO's raw values on the log's ``[T, N]`` grid (NaN where SUMO listed nothing)."""
    raw = _real_logs.raw_fcd(fcd)
    column = {vehicle: index for index, vehicle in enumerate(log.ids)}
    cols = np.array([column[v] for v in raw["id"]])
    grid = {}
    for key in ("x", "y", "angle", "speed"):
        values = np.full(log.valid.shape, np.nan)
        values[raw["step"], cols] = raw[key]
        grid[key] = values
    listed = np.zeros(log.valid.shape, bool)
    listed[raw["step"], cols] = True
    grid["listed"] = listed
    return grid


# -- scenarios and recording ----------------------------------------------------------------------


def test_shipped_scenarios_are_small_and_complete():
    assert {"highway", "onramp", "grid"} <= set(list_scenarios())
    total = 0
    for name in ("highway", "onramp", "grid"):
        files = resolve_scenario(name)
        assert files.net_file.exists() and files.config_file is not None
        assert all(path.exists() for path in files.route_files)
        assert 'id="ego"' in files.route_files[0].read_text()
        total += sum(p.stat().st_size for p in (SCENARIOS / name).iterdir())
    assert total < 1_000_000


def test_highway_recording_shape_ego_and_lane_changes(highway):
    log, _ = highway
    assert log.dt == pytest.approx(0.1)
    assert log.num_steps == round(_real_logs.SUMO_SECONDS["highway"] / 0.1) + 1
    assert log.t0 == 0.0
    assert log.ids[log.ego] == "ego"
    assert log.metadata["lane_changes"]["ego"] >= 1  # the ego overtakes the trucks
    assert log.metadata["seed"] == 0 and log.metadata["scenario"] == "highway"
    assert "lanechange.duration 3" in log.metadata["lane_change_model"]
    assert log.num_vehicles >= 20  # dense traffic
    assert log.road is not None and log.road.num_lanes == 3


def test_onramp_ego_merges_from_the_ramp(onramp):
    log, _ = onramp
    ego = log.ego
    assert log.metadata["lane_changes"]["ego"] >= 1
    first = np.flatnonzero(log.valid[:, ego])[0]
    last = np.flatnonzero(log.valid[:, ego])[-1]
    # departs on the ramp (below the motorway, y < -10 m) and ends in a motorway lane (y > -8 m)
    assert log.y[first, ego] < -10.0
    assert log.y[last, ego] > -8.0


def test_validity_masks_follow_sumo_insertion_and_arrival(onramp):
    log, fcd = onramp
    grid = _front_bumper_grid(log, fcd)
    np.testing.assert_array_equal(log.valid, grid["listed"])
    entered_late = ~log.valid[0] & log.valid.any(axis=0)
    left_early = log.valid.any(axis=0) & ~log.valid[-1]
    assert entered_late.sum() >= 5
    assert left_early.sum() >= 1  # vehicles reach the end of the 1.2 km road within 40 s


def test_recording_is_deterministic_in_the_seed():
    a = record_sumo("onramp", 8.0, 3, with_road=False)
    b = record_sumo("onramp", 8.0, 3, with_road=False)
    c = record_sumo("onramp", 8.0, 4, with_road=False)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.valid, b.valid)
    assert a.valid.shape != c.valid.shape or not np.array_equal(a.x, c.x)


def test_sublane_model_records_and_gzip_fcd_out(tmp_path):
    fcd = tmp_path / "sub.fcd.xml.gz"
    log = record_sumo(
        "highway", 5.0, 0, lanechange_duration=None, lateral_resolution=0.8, fcd_out=fcd
    )
    assert fcd.read_bytes()[:2] == b"\x1f\x8b"  # SUMO gzipped it
    assert "sublane" in log.metadata["lane_change_model"]
    assert log.num_steps == 51


def test_record_rejects_bad_arguments():
    with pytest.raises(ConfigError, match="unknown SUMO scenario"):
        record_sumo("no-such-scenario", 1.0, 0)
    with pytest.raises(ConfigError, match="duration"):
        record_sumo("highway", -1.0, 0)
    with pytest.raises(ConfigError, match="lane-change model"):
        record_sumo("highway", 1.0, 0, lanechange_duration=3.0, lateral_resolution=0.8)
    with pytest.raises(ConfigError, match="seed"):
        record_sumo("highway", 1.0, -2)


def test_sumo_failure_is_reported_with_sumos_message(tmp_path):
    (tmp_path / "net.xml").write_text("<net></net>")
    (tmp_path / "rou.xml").write_text('<routes><vehicle id="a" depart="0" route="nope"/></routes>')
    with pytest.raises(ConfigError, match="SUMO failed"):
        record_sumo(tmp_path, 1.0, 0)


# -- conversion against SUMO's own values ---------------------------------------------------------


def test_front_bumper_is_half_a_length_ahead_of_the_centre(highway):
    log, fcd = highway
    grid = _front_bumper_grid(log, fcd)
    valid = log.valid
    heading = log.heading.astype(np.float64)
    front_x = log.x + 0.5 * log.length * np.cos(heading)
    front_y = log.y + 0.5 * log.length * np.sin(heading)
    np.testing.assert_allclose(front_x[valid], grid["x"][valid], atol=2e-5)
    np.testing.assert_allclose(front_y[valid], grid["y"][valid], atol=2e-5)
    compass = np.radians(90.0 - grid["angle"][valid])
    wrapped = np.abs((heading[valid] - compass + np.pi) % (2 * np.pi) - np.pi)
    assert wrapped.max() < 1e-6
    np.testing.assert_allclose(log.speed[valid], grid["speed"][valid], rtol=1e-6, atol=1e-5)


def test_heading_is_the_direction_of_travel(highway):
    """SUMO's angle at step t+1 is the direction the front bumper moved during (t, t+1]."""
    log, fcd = highway
    grid = _front_bumper_grid(log, fcd)
    travel = np.arctan2(np.diff(grid["y"], axis=0), np.diff(grid["x"], axis=0))
    moving = log.valid[1:] & log.valid[:-1] & (grid["speed"][1:] > 1.0)
    error = np.abs((travel - log.heading[1:] + np.pi) % (2 * np.pi) - np.pi)[moving]
    assert moving.sum() > 1000
    assert np.quantile(error, 0.99) < 0.01  # [rad]
    assert error.max() < 0.05


def test_box_sizes_come_from_the_vehicle_types(highway):
    log, _ = highway
    by_type = {"ego": 4.6, "car": 4.8, "truck": 12.0}
    for index, vehicle in enumerate(log.ids):
        kind = "ego" if vehicle == "ego" else vehicle.split(".")[0]
        assert log.length[log.valid[:, index], index] == pytest.approx(by_type[kind])
    assert log.metadata["size_fallback_types"] == []


def test_vtype_defaults_and_fallbacks(tmp_path):
    routes = tmp_path / "types.rou.xml"
    routes.write_text(
        '<routes><vType id="lorry" vClass="truck"/><vType id="custom" length="3.5" '
        'width="1.5"/><vTypeDistribution id="mix"><vType id="bike" vClass="bicycle"/>'
        "</vTypeDistribution></routes>"
    )
    assert read_vtypes([routes]) == {
        "lorry": SUMO_VCLASS_SIZES["truck"],
        "custom": (3.5, 1.5),
        "bike": SUMO_VCLASS_SIZES["bicycle"],
    }
    fcd = tmp_path / "fcd.xml"
    vehicles = [("a", "lorry"), ("b", "custom"), ("c", "DEFAULT_VEHTYPE"), ("d", "mystery")]
    lines = ["<fcd-export>"]
    for t in (0.0, 0.5):
        lines.append(f'<timestep time="{t}">')
        lines += [
            f'<vehicle id="{v}" x="{10 * i}" y="0" angle="90" type="{k}" speed="1"/>'
            for i, (v, k) in enumerate(vehicles)
        ]
        lines.append("</timestep>")
    fcd.write_text("\n".join([*lines, "</fcd-export>"]))
    log = read_fcd(fcd, route_files=[routes])
    assert log.dt == pytest.approx(0.5)
    np.testing.assert_allclose(log.length[0], [7.1, 3.5, 5.0, 5.0], rtol=1e-6)
    np.testing.assert_allclose(log.width[0], [2.4, 1.5, 1.8, 1.8], rtol=1e-6)
    assert log.metadata["size_fallback_types"] == ["mystery"]
    # heading east (angle 90): the centre is half a length behind (west of) the bumper
    np.testing.assert_allclose(log.x[0], np.array([0, 10, 20, 30]) - log.length[0] / 2, atol=1e-5)
    override = read_fcd(fcd, route_files=[routes], vtypes={"mystery": (9.0, 3.0)})
    assert override.length[0, 3] == pytest.approx(9.0)


def test_network_lanes_become_road_geometry():
    road = read_sumo_net(SCENARIOS / "highway" / "net.xml")
    assert sorted(road.lane_ids) == ["highway_0", "highway_1", "highway_2"]
    np.testing.assert_allclose(road.width, 3.2)
    order = np.argsort(road.lane_ids)
    ys = road.centerline[order][:, 0, 1]
    np.testing.assert_allclose(ys, [-8.0, -4.8, -1.6], atol=1e-6)
    ramp = read_sumo_net(SCENARIOS / "onramp" / "net.xml")
    assert any(lane.startswith(":") for lane in ramp.lane_ids)  # junction-internal lanes kept
    no_internal = read_sumo_net(SCENARIOS / "onramp" / "net.xml", internal=False)
    assert not any(lane.startswith(":") for lane in no_internal.lane_ids)


def test_vehicles_drive_on_the_network_lanes(highway, onramp):
    for log, _ in (highway, onramp):
        outside = log.road.distance_outside(np.stack([log.x, log.y], -1)[log.valid])
        assert outside.max() < 0.05  # box centres stay within the lanes [m]


# -- replay fidelity ------------------------------------------------------------------------------


def test_inverse_then_forward_reproduces_the_lane_changing_ego(highway):
    """Per step, the kernel lands within |v[t+1] - v[t]| dt (+ 5 mm) of the logged position:
    SUMO's Euler update moves by the *new* speed, the kernel by the current one."""
    log, _ = highway
    replay = _real_logs.one_step_replay(log, log.ego, match="position")
    assert replay["reachable"].all()
    bound = replay["speed_change"] * log.dt + 0.005
    assert np.all(replay["position_error"] <= bound)
    assert replay["position_error"].max() < 0.04  # [m]
    assert replay["position_error"].mean() < 0.01
    assert replay["heading_error"].max() < 0.01  # [rad]


def test_inverse_then_forward_on_every_highway_vehicle(highway):
    log, _ = highway
    worst = 0.0
    for column in range(log.num_vehicles):
        if log.valid[:, column].sum() < 3:
            continue
        replay = _real_logs.one_step_replay(log, column)
        worst = max(
            worst, float((replay["position_error"] - replay["speed_change"] * log.dt).max())
        )
    assert worst < 0.005


def test_onramp_ego_replay_within_a_few_centimetres(onramp):
    log, _ = onramp
    replay = _real_logs.one_step_replay(log, log.ego)
    assert np.quantile(replay["position_error"], 0.99) < 0.04
    assert replay["position_error"].max() < 0.1  # the merge junction's heading jump


@pytest.mark.parametrize("scenario", ["highway", "onramp"])
def test_replayed_vehicles_never_overlap(scenario):
    log = _real_logs.sumo_log(scenario)
    assert len(_real_logs.overlapping_pairs(log)) == 0


def test_project_and_reference_overlap_tests_agree_on_a_junction_queue():
    """The grid log has rigid-box artefacts (a car stopped inside a tight turn pokes into the
    queue behind it): both separating-axis implementations must flag the same pairs."""
    log = record_sumo("grid", 45.0, 0)  # with seed 0 a left-turner waits in the junction at 37 s
    project = {tuple(p) for p in _real_logs.overlapping_pairs(log)}
    reference = {tuple(p) for p in _real_logs.overlapping_pairs(log, reference=True)}
    assert project == reference
    assert len(project) > 0


def test_overlap_check_detects_an_injected_collision(highway):
    log, _ = highway
    x = log.x.copy()
    step = int(np.flatnonzero(log.valid[:, log.ego])[10])
    other = int(np.flatnonzero(log.valid[step] & (np.arange(log.num_vehicles) != log.ego))[0])
    x[step, other], y = log.x[step, log.ego] + 1.0, log.y.copy()
    y[step, other] = log.y[step, log.ego]
    moved = dataclasses.replace(log, x=x, y=y)
    expected = (step, min(other, log.ego), max(other, log.ego))
    for reference in (False, True):
        pairs = _real_logs.overlapping_pairs(moved, reference=reference)
        assert expected in {tuple(p) for p in pairs}


@pytest.mark.parametrize("scenario", ["highway", "onramp", "grid"])
def test_expert_replay_of_the_ego_is_collision_free(scenario):
    log = _real_logs.sumo_log(scenario)
    ego = log.ego
    simulated = _real_logs.closed_loop_replay(log, ego)
    valid = log.valid[:, ego]
    drift = np.hypot(
        simulated[valid, 0] - log.x[valid, ego], simulated[valid, 1] - log.y[valid, ego]
    )
    assert drift.max() < 0.01
    x, y, heading = log.x.copy(), log.y.copy(), log.heading.copy()
    x[:, ego], y[:, ego], heading[:, ego] = simulated[:, 0], simulated[:, 1], simulated[:, 2]
    replayed = dataclasses.replace(log, x=x, y=y, heading=heading)
    pairs = _real_logs.overlapping_pairs(replayed)
    assert not np.any((pairs[:, 1] == ego) | (pairs[:, 2] == ego))


# -- streaming ------------------------------------------------------------------------------------


def test_tiny_chunks_and_gzip_give_the_same_log(highway, tmp_path, monkeypatch):
    log, fcd = highway
    routes = resolve_scenario("highway").route_files
    gz = tmp_path / "fcd.xml.gz"
    gz.write_bytes(gzip.compress(fcd.read_bytes()))
    from_gzip = read_fcd(gz, route_files=routes)
    monkeypatch.setattr(_stream, "CHUNK_BYTES", 97)
    chunked = read_fcd(fcd, route_files=routes)
    for other in (from_gzip, chunked):
        assert list(other.ids) == list(log.ids)
        for name in ("x", "y", "heading", "speed", "length", "valid"):
            np.testing.assert_array_equal(getattr(other, name), getattr(log, name))


def test_memory_stays_proportional_to_the_arrays(tmp_path):
    """A ~5 MB FCD parses with a Python heap peak well below a DOM of it (ElementTree: ~8x
    the file) and within a small multiple of the log's own arrays."""
    path = tmp_path / "big.xml"
    steps, vehicles = 300, 120
    with path.open("w") as handle:
        handle.write("<fcd-export>\n")
        for t in range(steps):
            handle.write(f'  <timestep time="{t * 0.1:.2f}">\n')
            for v in range(vehicles):
                handle.write(
                    f'    <vehicle id="veh{v}" x="{v * 7.0 + t:.4f}" y="{v % 3 * 3.2:.4f}" '
                    f'angle="90.0000" type="DEFAULT_VEHTYPE" speed="10.0000" pos="1.0" '
                    f'lane="e_{v % 3}" slope="0.0000"/>\n'
                )
            handle.write("  </timestep>\n")
        handle.write("</fcd-export>\n")
    size = path.stat().st_size
    tracemalloc.start()
    try:
        log = read_fcd(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert log.valid.shape == (steps, vehicles) and log.valid.all()
    log_bytes = sum(
        getattr(log, name).nbytes
        for name in ("x", "y", "heading", "speed", "length", "width", "valid")
    )
    assert peak < 2 * size
    assert peak < 16 * log_bytes  # parse buffers + DrivingLog.create's working copies


# -- malformed files: one test per error ----------------------------------------------------------

GOOD_FCD = """<?xml version="1.0" encoding="UTF-8"?>
<fcd-export>
    <timestep time="0.00">
        <vehicle id="a" x="10.0" y="0.0" angle="90.0" type="DEFAULT_VEHTYPE" speed="10.0"/>
        <vehicle id="b" x="30.0" y="3.2" angle="90.0" type="DEFAULT_VEHTYPE" speed="11.0"/>
    </timestep>
    <timestep time="0.10">
        <vehicle id="a" x="11.0" y="0.0" angle="90.0" type="DEFAULT_VEHTYPE" speed="10.0"/>
        <vehicle id="b" x="31.1" y="3.2" angle="90.0" type="DEFAULT_VEHTYPE" speed="11.0"/>
    </timestep>
    <timestep time="0.20">
        <vehicle id="a" x="12.0" y="0.0" angle="90.0" type="DEFAULT_VEHTYPE" speed="10.0"/>
    </timestep>
</fcd-export>
"""


def _broken(tmp_path: Path, text: str, name: str = "broken.xml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _expect(path: Path, line: int | None, *needles: str) -> str:
    with pytest.raises(LogFormatError) as info:
        read_fcd(path)
    message = str(info.value)
    assert str(path) in message
    if line is not None:
        assert f"{path}:{line}" in message, message
    for needle in needles:
        assert re.search(needle, message), (needle, message)
    return message


def test_good_fixture_reads(tmp_path):
    log = read_fcd(_broken(tmp_path, GOOD_FCD))
    assert log.valid.tolist() == [[True, True], [True, True], [True, False]]
    assert log.dt == pytest.approx(0.1)


def test_error_irregular_timesteps(tmp_path):
    text = GOOD_FCD.replace('time="0.20"', 'time="0.35"')
    _expect(_broken(tmp_path, text), 11, "regular step", "skip-empty")


def test_error_time_not_increasing(tmp_path):
    text = GOOD_FCD.replace('time="0.10"', 'time="0.00"')
    _expect(_broken(tmp_path, text), 7, "does not increase")


def test_error_duplicate_vehicle_in_a_timestep(tmp_path):
    text = GOOD_FCD.replace('id="b" x="31.1"', 'id="a" x="31.1"')
    _expect(_broken(tmp_path, text), 9, "appears twice", "remove the duplicate")


def test_error_truncated_file(tmp_path):
    text = GOOD_FCD[: GOOD_FCD.index("</timestep>", GOOD_FCD.index('time="0.10"'))]
    _expect(_broken(tmp_path, text), None, "truncated", "Re-run")


def test_error_truncated_gzip(tmp_path):
    path = tmp_path / "cut.xml.gz"
    data = gzip.compress(GOOD_FCD.encode() * 3)
    path.write_bytes(data[: len(data) // 2])
    _expect(path, None, "gzip stream is truncated")


def test_error_wrong_root_element(tmp_path):
    text = '<?xml version="1.0"?>\n<routes>\n<vehicle id="a" depart="0"/>\n</routes>\n'
    _expect(_broken(tmp_path, text), 2, "<routes>", "not <fcd-export>", "--fcd-output")


def test_error_missing_attribute(tmp_path):
    text = GOOD_FCD.replace('id="b" x="30.0" ', 'id="b" ')
    _expect(_broken(tmp_path, text), 5, "field 'x'", "has no 'x'", "fcd-output.attributes")


def test_error_missing_id(tmp_path):
    text = GOOD_FCD.replace('<vehicle id="b" x="30.0"', '<vehicle x="30.0"')
    _expect(_broken(tmp_path, text), 5, "no 'id'")


def test_error_not_a_number(tmp_path):
    text = GOOD_FCD.replace('speed="11.0"', 'speed="fast"', 1)
    _expect(_broken(tmp_path, text), 5, "field 'speed'", "not a number")


def test_error_non_finite_value(tmp_path):
    text = GOOD_FCD.replace('y="3.2"', 'y="nan"', 1)
    _expect(_broken(tmp_path, text), 5, "non-finite")


def test_error_vehicle_outside_timestep(tmp_path):
    text = GOOD_FCD.replace(
        "<fcd-export>\n",
        '<fcd-export>\n<vehicle id="z" x="0" y="0" angle="0" speed="0"/>\n',
    )
    _expect(_broken(tmp_path, text), 3, "outside a <timestep>")


def test_error_not_xml_at_all(tmp_path):
    _expect(_broken(tmp_path, "t,id,x\n0,a,1\n", "table.xml"), 1, "malformed|truncated")


def test_error_missing_file(tmp_path):
    with pytest.raises(LogFormatError, match="no such file"):
        read_fcd(tmp_path / "absent.xml")


def test_error_empty_export(tmp_path):
    _expect(_broken(tmp_path, "<fcd-export>\n</fcd-export>\n"), None, "no <timestep>")


def test_error_single_timestep_needs_step_length(tmp_path):
    text = '<fcd-export><timestep time="0"><vehicle id="a" x="0" y="0" angle="0" speed="1"/>'
    text += "</timestep></fcd-export>"
    path = _broken(tmp_path, text)
    _expect(path, None, "step_length")
    assert read_fcd(path, step_length=0.1).num_steps == 1


def test_error_in_net_file_names_the_line(tmp_path):
    net = tmp_path / "bad.net.xml"
    net.write_text('<net>\n<edge id="e">\n<lane id="e_0" shape="0,0 x,1"/>\n</edge>\n</net>\n')
    with pytest.raises(LogFormatError, match=rf"{re.escape(str(net))}:3.*shape"):
        read_sumo_net(net)


# -- fuzz -----------------------------------------------------------------------------------------

_GOOD_LINES = GOOD_FCD.splitlines(keepends=True)
_GARBAGE = st.sampled_from(
    [
        "",
        "abc",
        "nan",
        "inf",
        "-inf",
        "1e400",
        "-1e308",
        "1e12",
        "0x10",
        "1,5",
        "  7 ",
        "&amp;",
        "é",
    ]
)


@st.composite
def mutated_fcd(draw) -> str:
    lines = list(_GOOD_LINES)
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["cut", "duplicate", "delete", "attribute", "swap"]))
        if not lines:
            break
        index = draw(st.integers(0, len(lines) - 1))
        if kind == "cut":
            text = "".join(lines)
            lines = [text[: draw(st.integers(0, len(text)))]]
        elif kind == "duplicate":
            lines.insert(index, lines[index])
        elif kind == "delete":
            del lines[index]
        elif kind == "swap" and len(lines) > 1:
            other = draw(st.integers(0, len(lines) - 1))
            lines[index], lines[other] = lines[other], lines[index]
        else:
            values = re.findall(r'(\w+)="([^"]*)"', lines[index])
            if values:
                key, _ = values[draw(st.integers(0, len(values) - 1))]
                garbage = draw(_GARBAGE)
                lines[index] = re.sub(
                    rf'{key}="[^"]*"', f'{key}="{garbage}"', lines[index], count=1
                )
    return "".join(lines)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(text=mutated_fcd())
def test_fuzz_fcd_reader_loads_or_raises_log_format_error(tmp_path, text):
    path = tmp_path / "fuzz.xml"
    path.write_text(text, encoding="utf-8")
    try:
        log = read_fcd(path)
    except LogFormatError as exc:
        assert str(path) in str(exc)
        return
    for name in ("x", "y", "heading", "speed", "length", "width"):
        assert np.all(np.isfinite(getattr(log, name)[log.valid]))
    log.validate()


def test_unknown_xml_encoding_is_a_log_format_error(tmp_path):
    path = tmp_path / "fcd.xml"
    path.write_text(
        '<?xml version="1.0" encoding="abc"?>\n<fcd-export>\n  <timestep time="0.00">\n'
        '    <vehicle id="a" x="10.0" y="0.0" angle="90.0" type="DEFAULT_VEHTYPE" speed="10.0"/>\n'
        "  </timestep>\n</fcd-export>\n"
    )
    with pytest.raises(LogFormatError, match=r"fcd\.xml:\d+.*cannot decode the file"):
        read_fcd(path)


def test_traffic_demand_counts_each_kind_of_departure(tmp_path):
    """The memory check's vehicle count (sumo_run.traffic_demand): every flow form SUMO knows,
    vehicles and trips by depart time, and the network's capacity from its lane lengths."""
    from emdp_drive.sources.sumo_run import SumoScenario, traffic_demand

    routes = tmp_path / "rou.xml"
    routes.write_text(
        "<routes>\n"
        '  <vType id="moto" length="2" minGap="1"/>\n'
        '  <flow id="a" begin="0" end="100" vehsPerHour="360"/>\n'  # 0.1/s
        '  <flow id="b" begin="50" end="150" period="10"/>\n'
        '  <flow id="c" begin="0" end="1000" probability="0.5" number="7"/>\n'
        '  <flow id="d" begin="0" end="200" number="40"/>\n'  # only a number
        '  <flow id="e" begin="0:1:40" end="200" period="exp(0.2)"/>\n'  # from 100 s
        '  <flow id="f" begin="500" end="600" vehsPerHour="3600"/>\n'  # outside the window
        '  <vehicle id="v0" depart="10"/>\n'
        '  <trip id="t0" depart="999"/>\n'
        '  <vehicle id="v1" depart="triggered"/>\n'
        "</routes>\n"
    )
    net = tmp_path / "net.xml"
    net.write_text('<net><edge id="e"><lane id="e_0" length="300"/></edge></net>\n')
    demand = traffic_demand(SumoScenario("t", net_file=net, route_files=(routes,)))
    # window [0, 100]: a 11, b 6, c min(51, 7), d 21, e 1, f 0; v0 and v1
    assert demand.vehicles(0.0, 100.0) == 11 + 6 + 7 + 21 + 1 + 0 + 2
    assert demand.capacity == 300 // 3 + 1  # the moto's 2 m + 1 m gap
    steps, vehicles = 1001, demand.vehicles(0.0, 100.0)
    assert demand.recording_bytes(0.0, 100.0, 0.1) == steps * vehicles * (160 + 128)
