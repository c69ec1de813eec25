"""Heterogeneity comparison: sub-fleet ratios, budget table, fronts with and without planners, report."""
from __future__ import annotations

import math

import pandas as pd
import pytest

from milpdesign.decisions.heterogeneity import (
    budget_table,
    compare,
    cost_budgets,
    fastest,
    slower_summary,
    subfleet_ratios,
)
from milpdesign.model.catalog import PAPER_ROBOT_TYPES, load_catalog
from milpdesign.model.front import FrontPoint, TypeDesign
from milpdesign.model.problem import Constraints, design_table_columns
from milpdesign.report.heterogeneity import render_heterogeneity_section

CATALOG = load_catalog()


def row(planner, time_s, feasible=True, energy_wh=50.0, **fleet):
    """fleet: aerial_m=(n, variant), ..."""
    out = {"planner": planner}
    for t in PAPER_ROBOT_TYPES:
        n, v = fleet.get(t, (0, ""))
        out[f"n_{t}"], out[f"actuation_{t}"] = n, v
    out["feasible"], out["time_s"] = feasible, time_s if feasible else math.inf
    for t in PAPER_ROBOT_TYPES:
        out[f"energy_wh_{t}"] = energy_wh if fleet.get(t, (0,))[0] else 0.0
    out["reason"] = "" if feasible else "coverage 0.95 not reached on M1 (final 0.900)"
    return out


def table(rows) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=design_table_columns())


@pytest.fixture
def small_table():
    return table([
        row("P", 100.0, aerial_m=(1, "V1")),
        row("P", 120.0, aerial_m=(2, "V1")),  # slower than its sub-fleet 1 aerial_m V1: ratio 1.2
        row("P", 200.0, ground=(1, "V1")),
        row("P", 90.0, aerial_m=(1, "V1"), ground=(1, "V1")),  # faster than both parts
        row("P", 50.0, aerial_m=(1, "V2")),  # a different variant is not a sub-fleet of the rows above
        row("P", 0.0, False, aerial_m=(2, "V1"), ground=(1, "V1")),  # infeasible, sub-fleets feasible
        row("Q", 100.0, aerial_m=(1, "V1")),
        row("Q", 100.5, aerial_m=(2, "V1")),  # within the 1 % tolerance
    ])


def test_subfleet_ratios_find_the_fastest_subfleet(small_table):
    ratios = subfleet_ratios(small_table).set_index(["planner", "fleet"])
    assert ratios.loc[("P", "2 aerial_m V1"), "ratio"] == pytest.approx(1.2)
    assert ratios.loc[("P", "2 aerial_m V1"), "subfleet"] == "1 aerial_m V1"
    assert ratios.loc[("P", "1 aerial_m V1 + 1 ground V1"), "ratio"] == pytest.approx(0.9)
    full = ratios.loc[("P", "2 aerial_m V1 + 1 ground V1")]
    assert math.isinf(full["ratio"]) and full["subfleet"] == "1 aerial_m V1 + 1 ground V1"
    assert ("P", "1 aerial_m V2") not in ratios.index  # single robot: no sub-fleet
    assert len(ratios) == 4


def test_slower_summary_counts_rows_beyond_the_tolerance(small_table):
    summary = {s["planner"]: s for s in slower_summary(subfleet_ratios(small_table))}
    assert (summary["P"]["slower"], summary["P"]["rows"]) == (2, 3)  # the 1.2 row and the infeasible one
    assert summary["P"]["infeasible_with_feasible_subfleet"] == 1
    assert summary["P"]["worst_ratio"] == pytest.approx(1.2)
    assert summary["Q"]["slower"] == 0 and summary["Q"]["worst_ratio"] == pytest.approx(1.005)


def point(cost_usd, time_s, planner="P", **counts) -> FrontPoint:
    types = {t: TypeDesign(counts.get(t, 0), "V1" if counts.get(t, 0) else "") for t in PAPER_ROBOT_TYPES}
    return FrontPoint(cost_usd, 10.0, time_s, planner, types)


def test_budget_table_picks_the_fastest_of_each_kind_within_the_budget():
    points = [point(1000, 500, aerial_m=1), point(3000, 200, aerial_m=3), point(2500, 150, aerial_m=1, ground=1),
              point(9000, 90, aerial_l=2), point(9500, 80, aerial_l=2, aerial_m=1)]
    rows = budget_table(points, [900, 2000, 3000, 10000])
    assert rows[0]["homogeneous"] is None and rows[0]["heterogeneous"] is None and rows[0]["winner"] == ""
    assert rows[1]["homogeneous"].cost_usd == 1000 and rows[1]["heterogeneous"] is None
    assert rows[1]["winner"] == "homogeneous"
    assert rows[2]["homogeneous"].time_s == 200 and rows[2]["heterogeneous"].time_s == 150
    assert rows[2]["winner"] == "heterogeneous"
    assert rows[3]["homogeneous"].time_s == 90 and rows[3]["heterogeneous"].time_s == 80


def test_compare_fronts_with_and_without_new_planners():
    rows = [row("AGD", 300.0, energy_wh=30.0, aerial_m=(1, "V1")),
            row("AGD", 200.0, energy_wh=30.0, aerial_m=(2, "V1")),
            row("AGD", 150.0, energy_wh=30.0, aerial_l=(1, "V1")),
            row("NEW", 120.0, energy_wh=30.0, aerial_l=(1, "V1"), aerial_m=(1, "V1")),
            row("NEW", 150.0, energy_wh=30.0, aerial_l=(1, "V1"))]
    result = compare(table(rows), CATALOG, Constraints(planners=("AGD", "NEW")), ["NEW"])
    assert result.paper_planners == ("AGD",) and result.new_planners == ("NEW",)
    assert fastest(result.fronts["all planners"]).planner == "NEW"
    assert fastest(result.fronts["paper planners"]).time_s == 150.0
    indicators = {r["front"]: r for r in result.indicators}
    assert indicators["all planners"]["IGD+"] == 0.0 and indicators["paper planners"]["IGD+"] > 0.0
    # the new point is the costliest: on the normalised boundary, so it adds no volume at ref (1, 1, 1)
    assert indicators["all planners"]["HV"] >= indicators["paper planners"]["HV"]
    text = render_heterogeneity_section(result)
    assert "Rows slower than a sub-fleet" in text and "mixes robot types" in text
    assert "| NEW | 0 / 1 |" in text and "| AGD | 0 / 1 |" in text


def test_cost_budgets_span_the_front():
    from milpdesign.model.front import Front
    front = Front(("cost_usd", "energy_wh", "time_s"), [point(1000, 500), point(16000, 80)])
    budgets = cost_budgets(front, n=5)
    assert budgets[0] == 1000 and budgets[-1] == 16000 and len(budgets) == 5
