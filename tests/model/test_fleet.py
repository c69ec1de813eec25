"""The Fleet value: one label format that parses back, one canonical order, one-line errors."""
from __future__ import annotations

import pytest

from milpdesign.model.catalog import load_catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.front import FrontPoint, TypeDesign
from milpdesign.model.study import load_study


def test_every_case_study_fleet_label_round_trips():
    catalog = load_catalog()
    fleets = [f for name in ("cs1", "cs2", "cs3", "cs4") for f in load_study(name).fleets(catalog)]
    assert len(fleets) > 1000
    for fleet in fleets:
        again = Fleet.parse(fleet.label)
        assert again == fleet and again.label == fleet.label and hash(again) == hash(fleet)
        assert len(fleet.robots()) == fleet.size == sum(fleet.count(t) for t in catalog.robot_types)


def test_canonical_order_and_conversions():
    fleet = Fleet.parse("2 ground V2 + 1 aerial_m V1")
    assert fleet.label == "1 aerial_m V1 + 2 ground V2"
    assert fleet == Fleet.of([("aerial_l", "V1", 0), ("ground", "V2", 2), ("aerial_m", "V1", 1)])
    row = {"n_aerial_m": 1, "actuation_aerial_m": "V1", "n_aerial_l": 0, "actuation_aerial_l": "",
           "n_ground": 2, "actuation_ground": "V2"}
    assert Fleet.from_row(row) == fleet
    point = FrontPoint(1.0, 2.0, 3.0, "AGD", {"aerial_m": TypeDesign(1, "V1", "LiPo", 10.0),
                                                "aerial_l": TypeDesign(0), "ground": TypeDesign(2, "V2", "LiPo", 5.0)})
    assert point.fleet == fleet and point.fleet_label == fleet.label
    with pytest.raises(ValueError, match=r"Fleet\.of"):
        Fleet((("ground", "V2", 2), ("aerial_m", "V1", 1)))  # not canonical: the constructor refuses


@pytest.mark.parametrize("label, message", [
    ("", "each part is 'COUNT TYPE VARIANT'"),
    ("2 ground", "each part is 'COUNT TYPE VARIANT'"),
    ("0 ground V1", "each part is 'COUNT TYPE VARIANT'"),
    ("x ground V1", "each part is 'COUNT TYPE VARIANT'"),
    ("1 ground V1 + 2 ground V2", "robot type listed twice"),
])
def test_bad_labels_give_one_line_errors(label, message):
    with pytest.raises(ValueError) as info:
        Fleet.parse(label)
    text = str(info.value)
    assert message in text and "\n" not in text and text.startswith(f"bad fleet {label!r}")


def test_other_types_follow_the_paper_types_by_name():
    """A catalog's own types (any name) sort after the paper's, by name: one canonical fleet
    whatever order the groups come in, and the paper's fleets keep their order (and run keys)."""
    fleet = Fleet.parse("1 rover V1 + 2 ground V2 + 1 boat V1 + 1 aerial_l V1")
    assert fleet.label == "1 aerial_l V1 + 2 ground V2 + 1 boat V1 + 1 rover V1"
    assert Fleet.parse(fleet.label) == fleet
    assert fleet.robots()[-1] == ("rover", "V1")
