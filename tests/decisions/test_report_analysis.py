"""decisions.analysis on hand-made fronts and tables: every value a report states, checked by hand."""
from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from tests.support.fronts import pt

from milpdesign.decisions import analysis as an
from milpdesign.model.catalog import load_catalog
from milpdesign.model.front import Front
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import Constraints, design_table_columns
from milpdesign.model.study import Comparison, enumerate_fleets, load_study


def front(*points) -> Front:
    return Front(OBJECTIVES, list(points))


def table(rows) -> pd.DataFrame:
    """Design-table rows from (planner, {type: (n, variant)}, feasible, time_s)."""
    out = []
    for planner, fleet, feasible, time_s in rows:
        row = {"planner": planner, "feasible": feasible, "time_s": time_s, "reason": ""}
        for t in ("aerial_m", "aerial_l", "ground"):
            n, v = fleet.get(t, (0, ""))
            row.update({f"n_{t}": n, f"actuation_{t}": v, f"energy_wh_{t}": 1.0 if n else 0.0})
        out.append(row)
    return pd.DataFrame(out, columns=design_table_columns())


@pytest.fixture(scope="module")
def catalog():
    return load_catalog()


def test_picks_knee_is_farthest_below_the_normalised_chord():
    # (cost, time): normalised gains below the chord are 0, 0.556, 0.5, 0.0556, 0 -> the knee is (2, 4).
    f = front(pt(1, 5, 10), pt(2, 5, 4), pt(3, 5, 3.5), pt(8, 5, 1.2), pt(10, 5, 1))
    p = an.picks(f)
    assert (p.cheapest.cost_usd, p.fastest.time_s, p.knee.cost_usd) == (1, 1, 2)
    assert p.near_fastest.cost_usd == 8  # the cheapest within 1.25 x the fastest time (1.2 <= 1.25)
    assert list(p.as_dict()) == ["cheapest", "fastest", "knee", "near-fastest"]


def test_picks_on_a_single_point_front_coincide():
    only = pt(5, 5, 5)
    p = an.picks(front(only))
    assert p.cheapest is p.fastest is p.knee is p.near_fastest is only
    with pytest.raises(ValueError):
        an.picks(front())


def test_design_space_mask_keeps_only_rows_within_the_main_limits(catalog):
    study = load_study("tests/data/mini.toml")  # at most 1 per type, 2 in total
    t = table([("AGD", {"ground": (1, "V1")}, True, 10.0),
               ("DARP", {"aerial_m": (1, "V1"), "ground": (1, "V2")}, False, float("inf")),
               ("AGD", {"aerial_m": (1, "V1"), "aerial_l": (1, "V1"), "ground": (1, "V1")}, True, 5.0),
               ("MRTA", {"ground": (2, "V1")}, True, 7.0)])
    assert an.design_space_mask(t, study, catalog).tolist() == [True, True, False, False]
    s = an.tradeoff_summary(front(pt(1650, 3, 10, ground=(1, "V1"))), t, study, catalog)
    assert (s.table_rows, s.space_rows, s.feasible_rows, s.points) == (4, 2, 1, 1)


def test_case_study_three_main_space_is_1026_rows_of_its_1062(catalog):
    """The root cause of 'Of 1062 planner x fleet combinations': the table holds the comparison's fleets too."""
    study = load_study("cs3")
    fleets = study.fleets(catalog)
    t = table([(p, {ty: (n, v) for ty, v, n in f.groups}, True, 1.0) for p in study.planners for f in fleets])
    assert len(t) == 1062
    assert int(an.design_space_mask(t, study, catalog).sum()) == 1026


def test_type_contrast_only_for_comparisons_that_exclude_a_type(catalog):
    """Case Study II's comparisons keep every type: no contrast (the old text printed nan-nan for them)."""
    cs2 = load_study("cs2")
    assert all(an.type_contrast(c, catalog) is None for c in cs2.comparisons)
    ground = an.type_contrast(Comparison("ground only", Constraints(allowed_types=("ground",))), catalog)
    assert ground.kept == ("ground",) and ground.excluded == ("aerial_m", "aerial_l")
    assert (ground.wh_per_ha_kept.high < ground.wh_per_ha_excluded.low) and ground.cheaper_energy == "kept"
    assert ground.cheaper_sweep == "excluded"  # ground pays 4.5-5.5 USD per m²/s against 2.2-2.9
    aerial = an.type_contrast(Comparison("aerial", Constraints(allowed_types=("aerial_m", "aerial_l"))), catalog)
    assert aerial.cheaper_energy == "excluded" and aerial.cheaper_sweep == "kept"


def test_comparison_summary_counts_shared_dominated_and_outside(catalog):
    cs3 = load_study("cs3")
    comp = cs3.comparisons[0]  # ground only, up to 9
    co = front(pt(600, 5, 100, aerial_m=(1, "V1")), pt(1700, 2, 50, ground=(1, "V1")))
    theirs = front(pt(1700, 2, 50, ground=(1, "V1")), pt(1800, 2.5, 60, "DARP", ground=(1, "V2")),
                   pt(9000, 1, 20, ground=(5, "V1")))
    s = an.comparison_summary(cs3, catalog, comp, theirs, co)
    assert (s.points, s.shared, s.dominated) == (3, 1, 1)  # (1800, 2.5, 60) is dominated by (1700, 2, 50)
    assert not s.restriction and s.fleets_outside == 2 * 9 - 2 * 3 and s.planners_outside == ()
    cs2 = load_study("cs2")
    fixed = an.comparison_summary(cs2, catalog, cs2.comparisons[0], theirs, co)
    assert fixed.restriction and fixed.fleets_outside == 0


def test_dominated_count_and_plane_counts():
    assert an.dominated_count([[2, 2], [1, 1], [0, 3]], [[1, 1]]) == 1  # equal is not dominated
    co = front(pt(1, 9, 9), pt(9, 1, 9))
    other = front(pt(2, 9, 9), pt(9, 9, 0.5))
    counts = {pc.plane: pc for pc in an.plane_counts(co, {"x": other}, (("cost_usd", "time_s"),))}
    pc = counts[("cost_usd", "time_s")]
    # 2-D (cost, time): co = {(1, 9), (9, 9)} -> front {(1, 9)}; other = {(2, 9), (9, 0.5)} both nondominated.
    assert (pc.points, pc.dominated, pc.co_points, pc.co_dominated) == (2, 1, 1, 0)


def test_only_under_last_lists_every_design_the_count_states():
    a = pt(1, 1, 9, ground=(1, "V1"))
    b = pt(2, 1, 5, "DARP", ground=(1, "V1"))  # same fleet, other planner: a different design
    fronts = {"t1": front(a), "t2": front(pt(3, 1, 3, aerial_m=(1, "V1"))),
              "t3": front(pt(1.5, 2, 9.5, ground=(1, "V1")), b, *(pt(10 + i, 1, 1, aerial_m=(i + 1, "V2"))
                                                                  for i in range(8)))}
    only = an.only_under_last(fronts)
    assert [p.cost_usd for p in only] == [2] + [10 + i for i in range(8)]  # 9, by cost; (1.5, ground V1 AGD) seen


def test_combines_other_tasks(catalog):
    assert an.combines_other_tasks(load_study("cs4").tasks)
    assert an.combines_other_tasks(load_study("tests/data/mini.toml").tasks)
    assert not an.combines_other_tasks(load_study("cs1").tasks)


def test_planner_switches_on_tables_and_fronts():
    t1 = table([("AGD", {"ground": (1, "V1")}, True, 10.0), ("DARP", {"ground": (1, "V1")}, True, 8.0),
                ("AGD", {"aerial_m": (1, "V1")}, True, 5.0), ("AGD", {"aerial_l": (1, "V1")}, False, float("inf"))])
    t2 = table([("AGD", {"ground": (1, "V1")}, True, 7.0), ("DARP", {"ground": (1, "V1")}, True, 8.0),
                ("AGD", {"aerial_m": (1, "V1")}, True, 5.0), ("AGD", {"aerial_l": (1, "V1")}, True, 1.0)])
    assert an.fastest_planner_switches(t1, t2) == (2, 1)  # ground V1: DARP -> AGD; aerial_l meets only one task
    f1 = front(pt(1, 1, 9, "DARP", ground=(1, "V1")), pt(1.5, 0.5, 9.5, "MRTA", ground=(1, "V1")),
               pt(2, 1, 5, "AGD", aerial_m=(1, "V1")), pt(2.5, 0.5, 5.5, "DARP", aerial_m=(1, "V1")))
    f2 = front(pt(1, 1, 8, "AGD", ground=(1, "V1")), pt(2, 1, 4, "AGD", aerial_m=(1, "V1")))
    moves = an.front_planner_switches(f1, f2)
    # aerial_m V1 keeps AGD on both fronts (and also has DARP on the first): not a switch.
    assert [(m.fleet.label, m.first, m.second) for m in moves] == [("1 ground V1", ("DARP", "MRTA"), ("AGD",))]


def test_example_design_mixes_most_types_with_fewest_robots():
    big = pt(9000, 1, 1, aerial_m=(3, "V1"), aerial_l=(1, "V2"), ground=(1, "V1"))
    small = pt(9500, 1, 2, "DARP", aerial_m=(1, "V2"), aerial_l=(1, "V1"), ground=(1, "V1"))
    f = front(pt(600, 1, 9, aerial_m=(1, "V1")), big, small)
    assert an.example_design(f) is small
    assert small.fleet.label == "1 aerial_m V2 + 1 aerial_l V1 + 1 ground V1"


def test_example_fleet_comes_from_the_catalog(tmp_path, catalog):
    """A catalog without ground V2 (the old hard-coded example fleet crashed on it with KeyError)."""
    study = load_study("cs1")
    fleet = an.example_fleet(study, catalog)
    assert fleet in enumerate_fleets(study.constraints, catalog) and len(fleet.groups) == 3
    assert fleet.size == 3
    src = Path(catalog.source)
    for name in ("battery.csv", "sensing.csv"):
        (tmp_path / name).write_text((src / name).read_text())
    lines = (src / "actuation.csv").read_text().splitlines()
    kept = [line for line in lines if not line.startswith("ground,V2")]
    (tmp_path / "actuation.csv").write_text("\n".join(kept) + "\n")
    reduced = load_catalog(tmp_path)
    fleet = an.example_fleet(study, reduced)
    assert all(v in reduced.variants(t) for t, v, _ in fleet.groups)
