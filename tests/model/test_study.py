"""Study files: the four case studies parse, fleets enumerate, bad input is a one-line error."""
from __future__ import annotations

import pytest
from hypothesis import given, settings, strategies as st

from milpdesign.model.catalog import PAPER_ROBOT_TYPES, load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.fleet import Fleet
from milpdesign.model.problem import Constraints
from milpdesign.model.study import count_fleets, enumerate_fleets, load_study, max_fleet_robots

CATALOG = load_catalog()

BASE = """
name = "t"
planners = ["AGD", "DARP"]
[[maps]]
name = "M"
width_m = 100
height_m = 200
n_targets = 3
target_seed = 1
[fleet]
max_per_type = { aerial_m = 2, aerial_l = 1, ground = 1 }
max_total = 3
[[tasks]]
name = "both"
requirements = [{ map = "M", coverage = 0.9, detect_k = 2, detect_delta = 0.9 }]
"""


def test_case_studies_parse():
    cs1 = load_study("cs1")
    assert cs1.maps["M1"].width_m == 400 and cs1.maps["M1"].height_m == 800
    assert len(cs1.fleets(CATALOG)) == 342  # 7^3 - 1
    assert cs1.tasks[0].requirements[0].coverage == 0.95
    cs2 = load_study("cs2")
    assert [c.constraints.fixed_planner for c in cs2.comparisons] == ["AGD", None]
    assert cs2.comparisons[1].constraints.fixed_actuation == {"aerial_l": "V1", "aerial_m": "V2", "ground": "V2"}
    cs3 = load_study("cs3")
    ground_only = enumerate_fleets(cs3.comparisons[0].constraints, CATALOG)
    assert len(ground_only) == 18 and all(f.groups[0][0] == "ground" for f in ground_only)
    assert len(cs3.fleets(CATALOG)) == 342 + 12  # ground 4..9 in two variants are new
    cs4 = load_study("cs4")
    assert len(cs4.maps["M2"].targets_xy) == 5
    assert [len(t.requirements) for t in cs4.tasks] == [1, 1, 2]


def test_targets_are_seeded_and_inside(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(BASE)
    a, b = load_study(path), load_study(path)
    assert a.maps["M"].targets_xy == b.maps["M"].targets_xy
    assert all(0 <= x <= 100 and 0 <= y <= 200 for x, y in a.maps["M"].targets_xy)


def test_fleet_enumeration_respects_limits(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(BASE)
    fleets = enumerate_fleets(load_study(path).constraints, CATALOG)
    assert all(1 <= f.size <= 3 for f in fleets)
    assert len(set(fleets)) == len(fleets)
    # aerial_m: 0 or 1..2 x 2 variants (5 options); aerial_l and ground: 0 or 1 x 2 (3 options): 45 - 1,
    # minus the fleets of 4 robots (2 aerial_m + 1 + 1: 2 * 2 * 2 variant choices = 8).
    assert len(fleets) == 45 - 1 - 8
    assert Fleet.of([("ground", "V2", 1), ("aerial_m", "V1", 2)]).robots() == [
        ("aerial_m", "V1"), ("aerial_m", "V1"), ("ground", "V2")]


@pytest.mark.parametrize("old, new, message", [
    ("coverage = 0.9", "coverage = 1.5",
     "key 'tasks[0].requirements[0]', field 'coverage': must be a number in (0, 1], got 1.5"),
    ("width_m = 100", "width_m = -100",
     "key 'maps[0]', field 'width_m': map 'M': must be a number in [1, 100000] m, got -100"),
    ('["AGD", "DARP"]', '["AGD", "RRT"]', "field 'planners[1]': unknown planner 'RRT'"),
    ("aerial_l = 1", "aerial_x = 1",
     "key 'fleet.max_per_type', field 'aerial_x': robot type 'aerial_x' is not in the catalog"),
    ('map = "M"', 'map = "Q"', "unknown map 'Q'"),
    ("detect_k = 2", "detect_k = 4", "detect_k = 4 but map M has 3 targets"),
    ("max_total = 3", "max_totl = 3", "key 'fleet', field 'max_totl': unknown key 'max_totl'"),
])
def test_bad_study_is_one_line_error(tmp_path, old, new, message):
    path = tmp_path / "bad.toml"
    assert old in BASE
    path.write_text(BASE.replace(old, new, 1))
    with pytest.raises(InputError) as info:
        load_study(path).check(CATALOG)  # robot types are checked against the catalog
    assert message in str(info.value) and str(path) in str(info.value)
    assert "\n" not in str(info.value)


def test_unknown_study_name():
    with pytest.raises(InputError, match="study file not found"):
        load_study("cs9")


@given(st.dictionaries(st.sampled_from(PAPER_ROBOT_TYPES), st.integers(0, 4)), st.one_of(st.none(), st.integers(1, 8)),
       st.one_of(st.none(), st.lists(st.sampled_from(PAPER_ROBOT_TYPES), min_size=1, max_size=3, unique=True)),
       st.dictionaries(st.sampled_from(PAPER_ROBOT_TYPES), st.sampled_from(("V1", "V2"))), st.booleans())
@settings(max_examples=150)
def test_count_fleets_matches_the_enumeration(max_per_type, max_total, types, fixed, homogeneous):
    """The closed-form count the size guard uses is the number of fleets enumerated, and the
    largest fleet is the largest enumerated."""
    if max_total is None and set(types or PAPER_ROBOT_TYPES) - set(max_per_type):
        return  # no count limit for some type: refused at load
    c = Constraints(max_per_type=max_per_type, max_total=max_total, allowed_types=tuple(types) if types else None,
                    fixed_actuation=fixed, homogeneous=homogeneous)
    fleets = enumerate_fleets(c, CATALOG)
    assert count_fleets(c, CATALOG) == len(fleets)
    assert max_fleet_robots(c, CATALOG) == max((f.size for f in fleets), default=0)
