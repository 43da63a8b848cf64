"""CommonRoad XML (2020a and 2018b): scenarios written here from the XML format documentation,
lanelets -> lanes (hand-computed), obstacles -> columns, replay, checkers, errors and a fuzz
test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _datasets import Scene, check_envs, expert_replay_errors, scene
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import EmdpError, LogFormatError
from emdp_drive.log_replay import load_log
from emdp_drive.sources.commonroad import read_commonroad
from emdp_drive.sources.detect import detect_format

TYPES = {"vehicle": "car", "pedestrian": "pedestrian", "cyclist": "bicycle"}


def _point(x: float, y: float) -> str:
    return f"<point><x>{float(x)!r}</x><y>{float(y)!r}</y></point>"


def _state(tag: str, x, y, heading, step, speed) -> str:
    return (
        f"<{tag}><position>{_point(x, y)}</position>"
        f"<orientation><exact>{float(heading)!r}</exact></orientation>"
        f"<time><exact>{int(step)}</exact></time>"
        f"<velocity><exact>{float(speed)!r}</exact></velocity>"
        f"<acceleration><exact>0.0</exact></acceleration></{tag}>"
    )


def commonroad_xml(truth: Scene, version: str = "2020a") -> str:
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<commonRoad timeStepSize="{truth.dt}" commonRoadVersion="{version}" '
        'author="tests" affiliation="emdp" source="written by the tests" '
        + ('benchmarkID="USA_Test-1_1_T-1"' if version == "2020a" else 'id="USA_Test-1_1_T-1"')
        + ' date="2026-12-14">',
        "<location><geoNameId>999</geoNameId><gpsLatitude>0</gpsLatitude>"
        "<gpsLongitude>0</gpsLongitude></location>",
        # one lanelet: left bound y = 3.5 (3 points), right bound y = 0 (2 points)
        '<lanelet id="100"><leftBound>'
        + _point(0, 3.5)
        + _point(50, 3.5)
        + _point(100, 3.5)
        + "<lineMarking>dashed</lineMarking></leftBound><rightBound>"
        + _point(0, 0)
        + _point(100, 0)
        + "<lineMarking>solid</lineMarking></rightBound>"
        '<successor ref="101"/><laneletType>highway</laneletType></lanelet>',
    ]
    for n in range(truth.valid.shape[1]):
        steps = np.flatnonzero(truth.valid[:, n])
        states = [
            _state("initialState" if k == 0 else "state", truth.x[t, n], truth.y[t, n],
                   truth.heading[t, n], t, truth.speed[t, n])
            for k, t in enumerate(steps)
        ]  # fmt: skip
        shape = (
            f"<shape><rectangle><length>{float(truth.length[n])!r}</length>"
            f"<width>{float(truth.width[n])!r}</width></rectangle></shape>"
        )
        kind = TYPES[truth.kinds[n]]
        body = (
            f"<type>{kind}</type>{shape}{states[0]}<trajectory>{''.join(states[1:])}</trajectory>"
        )
        if version == "2020a":
            parts.append(f'<dynamicObstacle id="{truth.ids[n]}">{body}</dynamicObstacle>')
        else:
            parts.append(f'<obstacle id="{truth.ids[n]}"><role>dynamic</role>{body}</obstacle>')
    parked = (
        '<staticObstacle id="900"><type>parkedVehicle</type><shape><rectangle><length>4.0'
        "</length><width>1.8</width></rectangle></shape>"
        + _state("initialState", 200.0, -50.0, 0.0, 0, 0.0)
        + "</staticObstacle>"
    )
    if version == "2020a":
        parts.append(parked)
    parts.append(
        '<planningProblem id="1"><initialState>'
        + _point(0, 0).join(["<position>", "</position>"])
        + "<orientation><exact>0</exact></orientation><time><exact>0</exact></time>"
        "<velocity><exact>10</exact></velocity><yawRate><exact>0</exact></yawRate>"
        "<slipAngle><exact>0</exact></slipAngle></initialState><goalState><time>"
        "<intervalStart>30</intervalStart><intervalEnd>40</intervalEnd></time></goalState>"
        "</planningProblem>"
    )
    parts.append("</commonRoad>")
    return "\n".join(parts) + "\n"


@pytest.fixture(scope="module")
def truth() -> Scene:
    return scene(num_steps=50)


@pytest.fixture
def scenario_file(tmp_path, truth) -> Path:
    path = tmp_path / "USA_Test-1_1_T-1.xml"
    path.write_text(commonroad_xml(truth))
    return path


def test_obstacles_become_columns(scenario_file, truth):
    log = read_commonroad(scenario_file)
    assert detect_format(scenario_file) == "commonroad"
    assert list(log.ids) == ["101", "7", "55", "9", "900"]
    assert list(log.agent_type) == ["vehicle", "vehicle", "pedestrian", "cyclist", "vehicle"]
    assert log.dt == pytest.approx(0.1) and log.num_steps == 50
    np.testing.assert_array_equal(log.valid[:, :4], truth.valid)
    assert log.valid[:, 4].all() and np.all(log.speed[:, 4] == 0)  # parked at every step
    v = truth.valid
    for name in ("x", "y", "speed"):
        np.testing.assert_allclose(getattr(log, name)[:, :4][v], getattr(truth, name)[v], rtol=1e-6)
    np.testing.assert_allclose(log.heading[:, 3][v[:, 3]], np.pi - 0.01, atol=1e-6)
    meta = log.metadata
    assert meta["scenario"] == "USA_Test-1_1_T-1" and meta["version"] == "2020a"
    assert meta["static_obstacles"] == ["900"]
    assert meta["planning_problems"] == [{"id": "1", "x": 0.0, "y": 0.0, "time": 0.0}]


def test_lanelet_centre_and_width(scenario_file):
    road = read_commonroad(scenario_file).road
    assert road is not None and list(road.lane_ids) == ["100"]
    np.testing.assert_allclose(road.centerline[0], [[0, 1.75], [50, 1.75], [100, 1.75]])
    assert road.width[0] == pytest.approx(3.5)


def test_2018b_obstacles(tmp_path, truth):
    path = tmp_path / "old.xml"
    path.write_text(commonroad_xml(truth, version="2018b"))
    log = read_commonroad(path)
    assert (
        list(log.ids) == ["101", "7", "55", "9"] and log.metadata["scenario"] == "USA_Test-1_1_T-1"
    )


def test_expert_replay_and_load_by_path(scenario_file):
    errors = expert_replay_errors(load_log(scenario_file), ego="101")
    assert len(errors) == 49 and errors.mean() < 0.01


def test_env_checkers(scenario_file):
    check_envs(read_commonroad(scenario_file))


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ('timeStepSize="0.1"', 'timeStepSize="fast"', "timeStepSize"),
        ("<x>10.0</x>", "<x>ten</x>", r"xml:\d+, field 'x': 'ten' is not a number"),
        ("<time><exact>3</exact></time>", "<time><exact>3.5</exact></time>", "not a step index"),
        ("<length>4.6</length>", "", "needs a <rectangle>"),
        ('<dynamicObstacle id="7">', '<dynamicObstacle id="101">', "appears twice"),
        ("<time><exact>4</exact></time>", "<time><exact>3</exact></time>", "two states"),
        ("</commonRoad>", "", "truncated"),
    ],
)
def test_malformed_scenarios_name_the_line(tmp_path, truth, old, new, needle):
    text = commonroad_xml(truth)
    assert old in text
    path = tmp_path / "bad.xml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(LogFormatError, match=needle) as info:
        read_commonroad(path)
    assert str(path) in str(info.value)


_TEXT = commonroad_xml(scene(num_steps=5))
_GARBAGE = st.sampled_from(["", "x", "nan", "-inf", "1e400", "-1", "0", "<", "&", "</x>", "3.5"])


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzz_commonroad_reader_loads_or_raises_emdp_errors(tmp_path, data):
    text = _TEXT
    for _ in range(data.draw(st.integers(1, 3))):
        kind = data.draw(st.sampled_from(["cut", "value", "bytes", "drop"]))
        if kind == "cut":
            text = text[: data.draw(st.integers(0, len(text)))]
        elif kind == "value":
            pieces = text.split(">")
            index = data.draw(st.integers(0, len(pieces) - 1))
            head, _, _ = pieces[index].partition("<")
            if head.strip():
                pieces[index] = pieces[index].replace(head, data.draw(_GARBAGE), 1)
            text = ">".join(pieces)
        elif kind == "drop":
            start = data.draw(st.integers(0, max(len(text) - 1, 0)))
            text = text[:start] + text[start + data.draw(st.integers(1, 80)) :]
        elif text:
            chars = list(text)
            chars[data.draw(st.integers(0, len(chars) - 1))] = chr(data.draw(st.integers(0, 255)))
            text = "".join(chars)
    path = tmp_path / "fuzz.xml"
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    try:
        log = read_commonroad(path)
    except EmdpError as exc:
        assert str(path) in str(exc)
        return
    log.validate()


def _set_valued_scenario(position: str, orientation: str, velocity: str) -> str:
    """One lanelet (the 100 m x 3.5 m strip of :func:`commonroad_xml`) and one obstacle whose
    initial state has ``position`` / ``orientation`` / ``velocity`` as written (2020a XSD:
    ``position`` may be a point or shapes, the others an exact value or an interval)."""
    lanelet = (
        '<lanelet id="100"><leftBound>' + _point(0, 3.5) + _point(100, 3.5)
        + "</leftBound><rightBound>" + _point(0, 0) + _point(100, 0) + "</rightBound></lanelet>"
    )  # fmt: skip
    shape = "<shape><rectangle><length>4.0</length><width>2.0</width></rectangle></shape>"
    initial = (
        f"<initialState><position>{position}</position><orientation>{orientation}</orientation>"
        f"<time><exact>0</exact></time><velocity>{velocity}</velocity></initialState>"
    )
    later = _state("state", 5.0, 1.0, 0.0, 1, 10.0)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<commonRoad timeStepSize="0.1" '
        'commonRoadVersion="2020a" benchmarkID="ZAM_Set-1_1_T-1">'
        f'{lanelet}<dynamicObstacle id="1"><type>car</type>{shape}{initial}'
        f"<trajectory>{later}</trajectory></dynamicObstacle></commonRoad>\n"
    )


_EXACT = "<exact>0.5</exact>"
_RECTANGLE = (
    "<rectangle><length>4</length><width>2</width><orientation>0.3</orientation>"
    "<center><x>10</x><y>2</y></center></rectangle>"
)
_CIRCLE = "<circle><radius>1.5</radius><center><x>-4</x><y>6</y></center></circle>"
# an L of area 3 (unit squares at (0,0), (1,0), (0,1)): centroid (5/6, 5/6); vertex mean 4/6
_POLYGON = (
    "<polygon>"
    + "".join(_point(x, y) for x, y in [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)])
    + "</polygon>"
)


@pytest.mark.parametrize(
    "position, centre",
    [
        (_RECTANGLE, (10.0, 2.0)),
        (_CIRCLE, (-4.0, 6.0)),
        ("<circle><radius>2</radius></circle>", (0.0, 0.0)),  # no <center>: the origin
        (_POLYGON, (5 / 6, 5 / 6)),
        (_RECTANGLE + _CIRCLE, (3.0, 4.0)),  # several shapes: the mean of their centres
        ('<lanelet ref="100"/>', (50.0, 1.75)),
        (_RECTANGLE + '<lanelet ref="100"/>', (30.0, 1.875)),
    ],
)
def test_set_valued_positions_are_read_at_their_centre(tmp_path, position, centre):
    path = tmp_path / "set.xml"
    path.write_text(_set_valued_scenario(position, _EXACT, "<exact>3</exact>"))
    log = read_commonroad(path)
    assert (log.x[0, 0], log.y[0, 0]) == pytest.approx(centre)
    assert (log.x[1, 0], log.y[1, 0]) == pytest.approx((5.0, 1.0))  # a point state as before
    assert log.metadata["set_valued_states"] == 1
    assert log.metadata["set_valued_fields"] == {"position": 1}


def test_interval_orientation_and_velocity_are_read_at_their_midpoint(tmp_path):
    path = tmp_path / "interval.xml"
    text = _set_valued_scenario(
        _point(1, 2),
        "<intervalStart>0.2</intervalStart><intervalEnd>0.6</intervalEnd>",
        "<intervalStart>2</intervalStart><intervalEnd>6</intervalEnd>",
    )
    path.write_text(text)
    log = read_commonroad(path)
    assert log.heading[0, 0] == pytest.approx(0.4) and log.speed[0, 0] == pytest.approx(4.0)
    assert (log.x[0, 0], log.y[0, 0]) == (1.0, 2.0)
    assert log.metadata["set_valued_states"] == 1
    assert log.metadata["set_valued_fields"] == {"orientation": 1, "velocity": 1}


def test_point_positions_count_no_set_valued_state(scenario_file):
    meta = read_commonroad(scenario_file).metadata
    assert meta["set_valued_states"] == 0 and meta["set_valued_fields"] == {}


@pytest.mark.parametrize(
    "position, needle",
    [
        ("<polygon>" + _point(0, 0) + _point(1, 0) + "</polygon>", "needs >= 3"),
        ('<lanelet ref="404"/>', "lanelet '404'"),
        ("", "has no <position>"),
    ],
)
def test_unusable_set_valued_positions_name_the_line(tmp_path, position, needle):
    path = tmp_path / "bad.xml"
    path.write_text(_set_valued_scenario(position, _EXACT, _EXACT))
    with pytest.raises(LogFormatError, match=needle) as info:
        read_commonroad(path)
    assert str(path) in str(info.value)
