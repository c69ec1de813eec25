"""Fleets outside a study's design space: ``trajectory`` and ``mission`` refuse them unless forced.

:func:`milpdesign.model.study.fleet_limit` is the closed form of membership in
``enumerate_fleets`` (checked exhaustively on small design spaces, every limit kind);
:meth:`Study.check_fleet` admits a fleet any design space (main or comparison) admits; the CLI's
refusals name the study file, the limit's key and field and the reason; with ``force`` the run
goes on, and a fleet the planner cannot place (5000 ground robots on a 640 m perimeter) is one
line instead of the planner's ValueError.
"""
from __future__ import annotations

import itertools
from dataclasses import replace

import pytest

from tests.support.cli_errors import assert_one_line_error, run_cli

from milpdesign.decisions.mission import plan_mission
from milpdesign.decisions.trajectory import run_trajectories
from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.fleet import Fleet
from milpdesign.model.problem import Constraints
from milpdesign.model.study import enumerate_fleets, fleet_limit, load_study

CATALOG = load_catalog()

SPACES = {
    "per type": Constraints(max_per_type={"aerial_m": 2, "aerial_l": 1, "ground": 1}, max_total=3),
    "total only": Constraints(max_total=3),
    "types": Constraints(allowed_types=("aerial_m", "ground"), max_total=2),
    "zero of a type": Constraints(max_per_type={"aerial_m": 0, "aerial_l": 2, "ground": 2}, max_total=3),
    "fixed actuation": Constraints(max_per_type={"aerial_m": 2, "aerial_l": 1, "ground": 2},
                                   fixed_actuation={"ground": "V2"}),
    "homogeneous": Constraints(max_total=3, homogeneous=True),
}


def candidates(most: int):
    """Every fleet of up to ``most`` robots per type, any variants of the catalog."""
    options = [[None, *((t, v, n) for n in range(1, most + 1) for v in CATALOG.variants(t))]
               for t in CATALOG.robot_types]
    for combo in itertools.product(*options):
        groups = [g for g in combo if g is not None]
        if groups:
            yield Fleet.of(groups)


@pytest.mark.parametrize("name", list(SPACES))
def test_fleet_limit_is_membership_in_the_enumerated_design_space(name):
    constraints = SPACES[name]
    admitted = set(enumerate_fleets(constraints, CATALOG))
    seen = 0
    for fleet in candidates(4):  # one above every limit above
        problem = fleet_limit(constraints, CATALOG, fleet)
        assert (problem is None) == (fleet in admitted), (fleet.label, problem)
        seen += fleet in admitted
    assert seen == len(admitted) > 0


def test_a_comparison_admits_what_the_main_space_does_not():
    study = load_study("quick")
    three_ground = replace(study.comparisons[0].constraints, max_total=3, max_per_type={"ground": 3})
    wide = replace(study, comparisons=(replace(study.comparisons[0], constraints=three_ground),))
    fleet = Fleet.parse("3 ground V1")
    with pytest.raises(InputError):
        study.check_fleet(CATALOG, fleet)
    wide.check_fleet(CATALOG, fleet)  # the comparison admits it


CLI_CASES = [
    (["trajectory", "quick", "--planner", "AGD", "--fleet", "3 aerial_l V1", "--csv", "{tmp}/t.csv"],
     ["quick.toml", "key 'fleet.max_per_type', field 'aerial_l'", "3 aerial_l robots, above its limit of 1",
      "(and no comparison admits it)", "--force"]),
    (["trajectory", "quick", "--planner", "AGD", "--fleet", "5000 ground V1", "--csv", "{tmp}/t.csv"],
     ["quick.toml", "field 'ground'", "5000 ground robots, above its limit of 1"]),
    (["trajectory", "quick", "--planner", "AGD", "--fleet", "1 aerial_m V1 + 1 aerial_l V1 + 1 ground V1",
      "--csv", "{tmp}/t.csv"], ["key 'fleet', field 'max_total'", "3 robots, above its limit of 2"]),
    (["mission", "great-lawn", "--planner", "DARP", "--fleet", "9 aerial_m V2", "--out", "{tmp}/m"],
     ["great-lawn.toml", "key 'fleet.max_per_type', field 'aerial_m'", "9 aerial_m robots, above its limit of 2"]),
    (["plot-trajectory", "quick", "--planner", "AGD", "--fleet", "3 aerial_l V1", "--out", "{tmp}/t.png"],
     ["quick.toml", "field 'aerial_l'", "3 aerial_l robots, above its limit of 1", "--force"]),
    (["plot-plan", "quick", "--fleet", "3 aerial_l V1", "--out", "{tmp}/p.png"],
     ["quick.toml", "field 'aerial_l'", "3 aerial_l robots, above its limit of 1", "--force"]),
]


@pytest.mark.parametrize("argv, words", CLI_CASES, ids=["3 aerial_l", "5000 ground", "max_total", "mission 9 aerial_m",
                                                         "plot-trajectory", "plot-plan"])
def test_cli_refuses_a_fleet_outside_the_design_space(tmp_path, capsys, argv, words):
    code, err = run_cli([a.format(tmp=tmp_path) for a in argv], capsys)
    assert_one_line_error(code, err, "fleet", "is outside the study's design space", *words)
    assert not any((tmp_path / name).exists() for name in ("t.csv", "m", "t.png", "p.png"))


def test_force_runs_a_fleet_outside_the_limits():
    run = run_trajectories(load_study("quick"), CATALOG, "AGD", Fleet.parse("3 aerial_l V1"), force=True)
    assert run.robot_types == ["aerial_l"] * 3 and all(len(t.t_s) > 1 for t in run.trajectories)


def test_a_fleet_the_planner_cannot_place_is_one_line():
    with pytest.raises(InputError) as info:
        run_trajectories(load_study("quick"), CATALOG, "AGD", Fleet.parse("5000 ground V1"), force=True)
    message = str(info.value)
    assert "\n" not in message and "field '--fleet'" in message
    assert "AGD cannot run '5000 ground V1' on map 'field'" in message and "anchor gaps" in message


def test_mission_refuses_before_planning_and_force_goes_on():
    study = load_study("great-lawn")
    with pytest.raises(InputError, match="9 aerial_m robots, above its limit of 2"):
        plan_mission(study, CATALOG, "DARP", Fleet.parse("9 aerial_m V2"))
    mission = plan_mission(study, CATALOG, "DARP", Fleet.parse("3 aerial_m V2"), force=True)
    assert [r.robot_type for r in mission.robots] == ["aerial_m"] * 3


@pytest.mark.parametrize("label", ["\u0663 aerial_l V1", "\uff13 aerial_l V1", "3\u0660 ground V1"])
def test_fleet_counts_are_ascii_digits(label):
    with pytest.raises(ValueError, match="each part is 'COUNT TYPE VARIANT'"):  # int() would read 3 and 30
        Fleet.parse(label)
