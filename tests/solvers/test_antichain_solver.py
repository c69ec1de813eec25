"""solve_antichain on hand-made and synthetic tables: analytic fronts, designs, constraints, stats."""
from __future__ import annotations

import math

import pandas as pd
import pytest

from tests.support.synthetic import synthetic_design_table

from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import NoDesignError
from milpdesign.model.front import evaluate_design
from milpdesign.model.problem import Constraints, DesignProblem, design_table_columns, row_admissible
from milpdesign.model.resources import battery_mass_budget_kg, design_robot
from milpdesign.solvers.antichain import build_graph, solve_antichain

CATALOG = load_catalog()
TYPES = ("aerial_m", "aerial_l", "ground")


def row(planner, time_s, feasible=True, **types):
    """A design-table row; types as aerial_m=(n, variant, energy_wh)."""
    out = {"planner": planner, "feasible": feasible, "time_s": time_s if feasible else math.inf,
           "reason": "" if feasible else "not covered"}
    for t in TYPES:
        n, v, e = types.get(t, (0, "", 0.0))
        out.update({f"n_{t}": n, f"actuation_{t}": v, f"energy_wh_{t}": e})
    return out


def table(*rows):
    return pd.DataFrame(list(rows), columns=design_table_columns())


def robot_cost(t, v, e):
    return design_robot(CATALOG, t, v, e).cost_usd


def test_hand_made_front_values_and_designs():
    t = table(
        row("AGD", 1000.0, aerial_m=(1, "V1", 100.0)),                      # cheap, slow
        row("DARP", 400.0, aerial_m=(2, "V2", 120.0)),                      # faster, dearer
        row("MRTA", 1200.0, aerial_m=(1, "V1", 150.0)),                     # dominated by row 0
        row("AGD", 300.0, aerial_l=(1, "V1", 300.0), ground=(1, "V2", 500.0)),
        row("AGD", 100.0, feasible=False, aerial_m=(3, "V2", 10.0)),        # simulation-infeasible
    )
    front = solve_antichain(DesignProblem(t, CATALOG))
    assert front.solver == "antichain"
    expected = sorted([
        (robot_cost("aerial_m", "V1", 100.0), 100.0, 1000.0),
        (2 * robot_cost("aerial_m", "V2", 120.0), 240.0, 400.0),
        (robot_cost("aerial_l", "V1", 300.0) + robot_cost("ground", "V2", 500.0), 800.0, 300.0),
    ])
    assert front.values().ravel().tolist() == pytest.approx([x for v in expected for x in v], rel=1e-12)
    p = front.points[0]
    assert (p.planner, p.types["aerial_m"].count, p.types["aerial_m"].actuation) == ("AGD", 1, "V1")
    assert p.types["aerial_m"].battery == design_robot(CATALOG, "aerial_m", "V1", 100.0).battery
    assert p.types["aerial_m"].capacity_wh == 100.0 and p.types["ground"].count == 0


def test_mass_infeasible_row_is_dropped_and_all_infeasible_is_empty():
    too_much = 1.05 * battery_mass_budget_kg(CATALOG, "aerial_m", "V1") * max(
        b.rho_wh_per_kg for b in CATALOG.batteries)
    t = table(row("AGD", 10.0, aerial_m=(1, "V1", too_much)), row("AGD", 500.0, aerial_m=(1, "V1", 50.0)))
    front = solve_antichain(DesignProblem(t, CATALOG))
    assert len(front.points) == 1 and front.points[0].time_s == 500.0
    assert front.stats["kleene_iterations_max"] == 3
    with pytest.raises(NoDesignError):
        solve_antichain(DesignProblem(t.iloc[:1].reset_index(drop=True), CATALOG))


def test_tie_rule_keeps_the_smallest_row_position():
    same = dict(aerial_m=(1, "V1", 80.0))
    t = table(row("MRTA", 600.0, aerial_m=(1, "V1", 90.0)), row("DARP", 500.0, **same), row("AGD", 500.0, **same))
    front = solve_antichain(DesignProblem(t, CATALOG))
    assert [p.planner for p in front.points] == ["DARP"]
    # with time dropped, rows 1 and 2 still tie and row 0 is dominated in (cost, energy)
    assert [p.planner for p in solve_antichain(DesignProblem(t, CATALOG), ("cost_usd", "energy_wh")).points] == ["DARP"]


def test_designs_reproduce_points_and_constraints_hold_on_synthetic():
    t = synthetic_design_table(CATALOG, seed=3, max_per_type=2, ties=True)
    c = Constraints(max_per_type={"aerial_l": 1}, max_total=4, planners=("AGD", "MRTA"),
                    fixed_actuation={"ground": "V2"}, max_cost_usd=20000.0, max_time_s=3000.0)
    problem = DesignProblem(t, CATALOG, c)
    front = solve_antichain(problem)
    assert front.points
    by_design = {}
    for _, r in t.iterrows():
        by_design.setdefault((r["planner"], r["time_s"]), []).append(r)
    for p in front.points:
        again = evaluate_design(CATALOG, p.planner, p.types, p.time_s)
        assert again.objectives() == p.objectives()
        assert p.cost_usd <= 20000.0 and p.time_s <= 3000.0 and p.planner in ("AGD", "MRTA")
        assert p.types["aerial_l"].count <= 1 and sum(d.count for d in p.types.values()) <= 4
        assert p.types["ground"].count == 0 or p.types["ground"].actuation == "V2"
        source = [r for r in by_design[(p.planner, p.time_s)]
                  if all(int(r[f"n_{x}"]) == p.types[x].count for x in TYPES)]
        assert any(row_admissible(r, c) and all(p.types[x].count == 0 or r[f"energy_wh_{x}"] == p.types[x].capacity_wh
                                                for x in TYPES) for r in source)


def test_homogeneous_and_fixed_planner():
    t = synthetic_design_table(CATALOG, seed=5, max_per_type=2)
    front = solve_antichain(DesignProblem(t, CATALOG, Constraints(homogeneous=True, fixed_planner="DARP")))
    assert front.points
    for p in front.points:
        assert p.planner == "DARP" and sum(1 for d in p.types.values() if d.count) == 1


def test_stats_and_objective_checks():
    t = synthetic_design_table(CATALOG, seed=0, max_per_type=1)
    front = solve_antichain(DesignProblem(t, CATALOG), ("cost_usd", "time_s"))
    s = front.stats
    assert front.objectives == ("cost_usd", "time_s") and front.values().shape[1] == 2
    assert s["rows"] == len(t) and s["width_front"] == len(front.points) <= s["width_pee"] <= s["admissible_rows"]
    assert s["kleene_iterations_max"] == 3 and s["kleene_loops"] > 0 and s["wall_s"] > 0
    assert s["width_max_by_dp"]["battery[aerial_m]"] >= 1
    with pytest.raises(ValueError, match="objectives"):
        solve_antichain(DesignProblem(t, CATALOG), ("time_s",))
    with pytest.raises(ValueError, match="objectives"):
        solve_antichain(DesignProblem(t, CATALOG), ("cost_usd", "cost_usd"))
    with pytest.raises(ValueError, match="objectives"):
        solve_antichain(DesignProblem(t, CATALOG), ("cost_usd", "mass_kg"))


def test_bad_rows_raise_clear_errors():
    t = table(row("AGD", 100.0, aerial_m=(1, "V9", 10.0)))
    with pytest.raises(ValueError, match="unknown actuation_aerial_m"):
        build_graph(DesignProblem(t, CATALOG))
    t = table(row("AGD", 100.0, aerial_m=(1, "V1", -1.0)))
    with pytest.raises(ValueError, match="energies"):
        build_graph(DesignProblem(t, CATALOG))
