"""What each side constraint costs (decisions.side_costs): its fast fronts equal the structured
(Pyomo) model's on cs1-logistics-like tables, and its fronts are remembered in the store folder."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tests.support.synthetic import synthetic_design_table

import milpdesign.solvers
from milpdesign.decisions import side_costs as side_costs_module, solve_memo
from milpdesign.decisions.side_costs import side_costs
from milpdesign.model.catalog import load_catalog
from milpdesign.model.front import fronts_equal
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import Constraints, DesignProblem
from milpdesign.model.study import load_study
from milpdesign.solvers.epsilon_sweep import solve_structured
from milpdesign.solvers.row_design import exact_row_objectives, row_objectives, row_point

CATALOG = load_catalog()
LOGISTICS = load_study(Path(__file__).parents[2] / "data" / "studies" / "cs1-logistics.toml").constraints.side


def logistics(seed: int, mass_kg: float):
    """A small Case Study I-like table and cs1-logistics' constraints with the van's mass ``mass_kg``."""
    table = synthetic_design_table(CATALOG, seed=seed, max_per_type=1, planners=("AGD", "DARP"))
    return table, Constraints(side=replace(LOGISTICS, max_fleet_mass_kg=mass_kg))


@pytest.mark.parametrize("seed, mass_kg", [(4, 20.0), (4, 30.0)])
def test_every_side_cost_front_is_the_structured_models(seed, mass_kg):
    """The fast paths (row model, enumeration) against the structured model answering every query,
    set by set; under the coupled constraints the exact row prices exceed the closed-form ones on
    some admitted rows (so a path pricing rows in closed form would give other fronts)."""
    table, constraints = logistics(seed, mass_kg)
    costs = side_costs(table, CATALOG, constraints)
    assert [c.model for c in (costs.unconstrained, *costs.alone, costs.together)] == [
        "row model", "enumeration", "row model", "enumeration", "enumeration"]
    for c in (costs.unconstrained, *costs.alone, costs.together):
        problem = DesignProblem(table, CATALOG, replace(constraints, side=c.side))
        assert fronts_equal(c.front, solve_structured(problem, presolve=False), rel_tol=0.0) == [], c.label
        if c.side.coupled:
            closed, exact = row_objectives(problem), exact_row_objectives(problem)
            raised = exact.values["cost_usd"][exact.designed] > closed.values["cost_usd"][exact.designed]
            assert raised.any(), c.label
    assert fronts_equal(costs.together.front, costs.unconstrained.front) != []


def _row_of(table, point) -> int:
    """The design-table row a front point was built from (planner, counts, variants and time)."""
    same = (table["planner"] == point.planner).to_numpy() & (table["time_s"] == point.time_s).to_numpy()
    for t, d in point.types.items():
        same &= (table[f"n_{t}"] == d.count).to_numpy()
        if d.count:
            same &= (table[f"actuation_{t}"] == d.actuation).to_numpy()
    return int(np.flatnonzero(same)[0])


def test_the_coupled_fleet_mass_makes_a_more_expensive_battery_optimal():
    """On some front point the fleet-mass limit imposes another technology than the row's
    closed-form (cheapest mass-feasible) battery: where the fast path and the structured model
    could disagree, and do not."""
    table, constraints = logistics(9, 25.0)
    alone = Constraints(side=constraints.side.only("max_fleet_mass_kg"))
    problem = DesignProblem(table, CATALOG, alone)
    front = side_costs(table, CATALOG, alone).alone[0].front  # the enumeration's
    assert fronts_equal(front, solve_structured(problem, presolve=False), rel_tol=0.0) == []
    free = DesignProblem(table, CATALOG, Constraints())
    changed = [t for point in front.points for t, d in point.types.items()
               if d.count and d.battery != row_point(free, _row_of(table, point)).types[t].battery]
    assert changed


def test_side_cost_fronts_are_remembered(tmp_path, monkeypatch):
    table, constraints = logistics(4, 20.0)
    study_front, _ = solve_memo.solve(tmp_path, DesignProblem(table, CATALOG, constraints), "milp", OBJECTIVES)
    solved = []
    real = milpdesign.solvers.solve
    monkeypatch.setattr(milpdesign.solvers, "solve", lambda p, s, o=OBJECTIVES: solved.append(s) or real(p, s, o))
    first = side_costs(table, CATALOG, constraints, folder=tmp_path)
    assert sorted(solved) == ["enumerate", "enumerate", "enumerate", "milp", "milp"]
    assert fronts_equal(first.together.front, study_front, rel_tol=0.0) == []  # the study's front (structured)

    def refuse(*_):
        raise AssertionError("a remembered side cost was solved again")

    monkeypatch.setattr(milpdesign.solvers, "solve", refuse)
    monkeypatch.setattr(side_costs_module, "solve", refuse)
    again = side_costs(table, CATALOG, constraints, folder=tmp_path)
    for a, b in zip((first.unconstrained, *first.alone, first.together), (again.unconstrained, *again.alone,
                                                                          again.together)):
        assert (a.label, a.model, a.solve_s) == (b.label, b.model, b.solve_s)
        assert fronts_equal(a.front, b.front, rel_tol=0.0) == []
