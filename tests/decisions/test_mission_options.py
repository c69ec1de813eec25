"""Mission export settings: the altitude within MISSION_ALTITUDE (MAVLink carries it as a 32-bit
float: 1e308 m was written as inf), and a warning with the deviation reached when the waypoint
budget forces the thinning above the tolerance asked for."""
from __future__ import annotations

import math
import re

import pytest

from tests.support.cli_errors import assert_one_line_error, run_cli

from milpdesign.decisions.mission import plan_mission
from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import load_study

FLEET = "1 aerial_m V2"


@pytest.mark.parametrize("altitude", [1e308, 10_000.5, math.nan, math.inf, 0.0, -5.0, True, "40"])
def test_altitudes_outside_the_range_are_refused(altitude):
    with pytest.raises(InputError) as info:
        plan_mission(load_study("great-lawn"), load_catalog(), "DARP", Fleet.parse(FLEET), altitude_m=altitude)
    message = str(info.value)
    assert "field '--altitude-m'" in message and "the altitude above home must be" in message
    if isinstance(altitude, float) and not math.isnan(altitude):
        assert "(0, 10000] m" in message


def test_cli_refuses_an_altitude_of_1e308(tmp_path, capsys):
    code, err = run_cli(["mission", "great-lawn", "--planner", "DARP", "--fleet", FLEET, "--altitude-m", "1e308",
                         "--out", tmp_path / "m"], capsys)
    assert_one_line_error(code, err, "great-lawn.toml", "field '--altitude-m'", "(0, 10000] m", "got 1e+308")
    assert not (tmp_path / "m").exists()


def test_a_binding_waypoint_budget_warns_with_the_deviation(tmp_path, capsys):
    code, err = run_cli(["mission", "great-lawn", "--planner", "DARP", "--fleet", FLEET, "--max-waypoints", "5",
                         "--out", tmp_path / "m"], capsys)
    assert code == 0
    warning = re.search(r"robot 0 \(aerial_m:V2\): 5 waypoints keep its mission within ([0-9.]+) m of the executed "
                        r"path, not 0.5 m; raise --max-waypoints \(5\)", err)
    assert warning and float(warning.group(1)) > 100  # five waypoints cut the lawnmower's corners
    mission = plan_mission(load_study("great-lawn"), load_catalog(), "DARP", Fleet.parse(FLEET), max_waypoints=5)
    assert f"{mission.robots[0].max_deviation_m:.2f}" == warning.group(1)


def test_a_budget_that_fits_says_nothing(tmp_path, capsys):
    code, err = run_cli(["mission", "great-lawn", "--planner", "DARP", "--fleet", FLEET, "--out", tmp_path / "m"],
                        capsys)
    assert code == 0 and "keep its mission within" not in err
