"""The regenerable city scenario: its files, its determinism, its recording with a warm-up."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive.errors import ConfigError
from emdp_drive.sources.sumo_city import _fringe_edges, make_city_scenario, record_city


def test_the_city_files_are_regenerated_bit_for_bit(tmp_path):
    first = make_city_scenario(tmp_path / "a", junctions=3, seed=4)
    second = make_city_scenario(tmp_path / "b", junctions=3, seed=4)
    make_city_scenario(tmp_path / "c", junctions=3, seed=5)
    for name in ("net.xml", "rou.xml", "scenario.sumocfg"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert (tmp_path / "a" / "rou.xml").read_bytes() != (tmp_path / "c" / "rou.xml").read_bytes()
    entries, exits = _fringe_edges(first.net_file)
    assert len(entries) == len(exits) == 4 * 3  # an entry and an exit per fringe street
    routes = (tmp_path / "a" / "rou.xml").read_text()
    assert routes.count("<flow ") == len(entries)
    assert second.config_file is not None and second.config_file.exists()
    assert not list((tmp_path / "a").glob(".net.*"))  # no temp file left behind


def test_record_city_starts_after_the_warm_up_with_a_full_network(tmp_path):
    log = record_city(
        duration=2.0, seed=0, warmup=40.0, junctions=3, vehs_per_hour=1200, folder=tmp_path
    )
    assert log.t0 == pytest.approx(40.0)
    assert log.num_steps == 21
    present = log.valid.sum(axis=1)
    assert present.min() > 20  # cars were already on the streets when the log began
    assert np.isfinite(log.x[log.valid]).all()
    assert log.road is not None


@pytest.mark.parametrize(
    ("option", "value"),
    [("junctions", 1), ("block", 5.0), ("lanes", 9), ("vehs_per_hour", 0.0), ("hours", 100.0)],
)
def test_bad_city_options_are_named(tmp_path, option, value):
    with pytest.raises(ConfigError, match=option):
        make_city_scenario(tmp_path, **{option: value})
