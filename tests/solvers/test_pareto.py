"""Exact MILP fronts: equal to the enumeration point by point and design by design."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest

from tests.support.synthetic import synthetic_design_table
from tests.support.tables import aerial_m, make_table

from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import NoDesignError
from milpdesign.model.front import evaluate_design, fronts_equal
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import Constraints, DesignProblem
from milpdesign.solvers.enumeration import solve_enumerate
from milpdesign.solvers.epsilon_sweep import _update_upper_bounds, solve_milp
from milpdesign.solvers.milp_model import DesignMILP

CATALOG = load_catalog()
PAIRS = [("cost_usd", "time_s"), ("cost_usd", "energy_wh"), ("energy_wh", "time_s")]


def assert_equal_fronts(problem, objectives=OBJECTIVES, milp=None):
    front = solve_milp(problem, objectives, milp=milp)
    reference = solve_enumerate(problem, objectives)
    diffs = fronts_equal(front, reference)
    assert not diffs, "\n".join(diffs[:5])
    assert [p.planner for p in front.points] == [p.planner for p in reference.points]
    assert [p.types for p in front.points] == [p.types for p in reference.points]  # batteries, capacities too
    return front


def test_upper_bounds_of_a_2d_staircase():
    bounds = np.full((1, 2), math.inf)
    for z in [(2.0, 2.0), (1.0, 3.0), (3.0, 1.0)]:
        bounds = _update_upper_bounds(bounds, z)
    assert sorted(map(tuple, bounds.tolist())) == [(1.0, math.inf), (2.0, 3.0), (3.0, 2.0), (math.inf, 1.0)]


def test_upper_bounds_describe_the_search_region_in_3d():
    """z is weakly dominated by no found point <=> z lies in an open box {z < u}; no box redundant."""
    rng = np.random.default_rng(3)
    found, bounds = [], np.full((1, 3), math.inf)
    for z in map(tuple, rng.integers(0, 6, size=(60, 3)).astype(float)):
        if not any(all(n <= c for n, c in zip(f, z)) for f in found):
            found.append(z)
            bounds = _update_upper_bounds(bounds, z)
    assert len(found) > 5
    for z in itertools.product(np.arange(-0.5, 7, 0.5), repeat=3):
        free = not any(all(n <= c for n, c in zip(f, z)) for f in found)
        assert free == any(all(c < u for c, u in zip(z, b)) for b in bounds), z
    for a, b in itertools.permutations(bounds.tolist(), 2):
        assert not all(x <= y for x, y in zip(a, b))


@pytest.mark.parametrize("seed, n_rows, max_per_type, ties, infeasible", [
    (0, 60, 2, False, 0.1), (1, 150, 3, True, 0.1), (2, None, 2, False, 0.3), (3, 300, 3, True, 0.2)])
def test_three_objective_front_equals_enumeration(seed, n_rows, max_per_type, ties, infeasible):
    table = synthetic_design_table(CATALOG, seed=seed, n_rows=n_rows, max_per_type=max_per_type, ties=ties,
                                   infeasible_fraction=infeasible)
    problem = DesignProblem(table, CATALOG)
    front = assert_equal_fronts(problem)
    stats = front.stats
    assert front.solver == "milp" and stats["front_size"] == len(front.points) > 3
    # Every box is emptied or yields a point; a query leaving no row or one row costs no solve,
    # every other query one (plus certificate re-solves), and the relaxation was integral every time.
    seeded = len(front.points) - stats["stage2_queries"]  # points found by the weighted-sum seeds
    assert 1 <= seeded <= stats["seed_queries"] <= 4 and stats["dominated_dropped"] == 0
    assert stats["stage1_queries"] == stats["stage2_queries"] + stats["boxes_emptied"]
    assert stats["empty_queries"] == stats["boxes_emptied"] + stats["seed_queries"] - seeded
    assert stats["branch_and_bound"] == 0
    assert stats["milp_solves"] + stats["singleton_queries"] + stats["empty_queries"] == (
        stats["seed_queries"] + stats["stage1_queries"] + stats["stage2_queries"] + stats["retries"])
    assert stats["milp_solves"] > 0
    assert stats["solves_per_point"] == stats["milp_solves"] / len(front.points)
    for p in front.points:
        assert evaluate_design(CATALOG, p.planner, p.types, p.time_s) == p


def test_two_objective_fronts_equal_enumeration():
    problem = DesignProblem(synthetic_design_table(CATALOG, seed=5, n_rows=120, ties=True), CATALOG)
    milp = DesignMILP(problem)
    for pair in [*PAIRS, ("time_s", "cost_usd")]:
        assert_equal_fronts(problem, pair, milp=milp)


CONSTRAINT_SETS = {
    "fixed planner": Constraints(fixed_planner="AGD"),
    "fixed actuation": Constraints(fixed_actuation={"aerial_l": "V1", "aerial_m": "V2", "ground": "V2"}),
    "ground only": Constraints(allowed_types=("ground",), max_per_type={"ground": 9}),
    "homogeneous": Constraints(homogeneous=True),
    "limits": Constraints(max_total=4, max_per_type={"aerial_l": 1}, planners=("AGD", "MRTA")),
    "budgets": Constraints(max_cost_usd=15000.0, max_energy_wh=4000.0, max_time_s=1500.0),
}


@pytest.fixture(scope="module")
def table_for_constraints():
    return synthetic_design_table(CATALOG, seed=6, n_rows=200, infeasible_fraction=0.15)


@pytest.fixture(scope="module")
def unconstrained_front(table_for_constraints):
    return solve_milp(DesignProblem(table_for_constraints, CATALOG))


@pytest.mark.parametrize("name", list(CONSTRAINT_SETS))
def test_constraint_sets_equal_enumeration_and_are_dominated_by_codesign(name, table_for_constraints,
                                                                        unconstrained_front):
    problem = DesignProblem(table_for_constraints, CATALOG, CONSTRAINT_SETS[name])
    front = assert_equal_fronts(problem)
    best = unconstrained_front.values()
    for v in front.values():  # the co-design front dominates or equals every baseline point
        assert np.any(np.all(best <= v, axis=1))


def test_tie_rule_keeps_the_smallest_row_position():
    base = synthetic_design_table(CATALOG, seed=9, n_rows=80)
    for first, second in (("copy", "orig"), ("orig", "copy")):
        # Two copies of every row: identical objectives, distinguishable by the planner name.
        table = pd.concat([base.assign(planner=base.planner + "-" + first),
                           base.assign(planner=base.planner + "-" + second)], ignore_index=True)
        front = assert_equal_fronts(DesignProblem(table, CATALOG))
        assert all(p.planner.endswith("-" + first) for p in front.points)


def test_tie_rule_respects_fleet_limits():
    # Rows 0 and 1 tie exactly; row 0 is excluded by the planner limit, so row 1 carries the point.
    table = make_table(aerial_m(1, 100.0, planner="MRTA"), aerial_m(1, 100.0, planner="AGD"),
                       aerial_m(2, 200.0, time_s=50.0))
    front = assert_equal_fronts(DesignProblem(table, CATALOG, Constraints(planners=("AGD",))))
    assert [p.planner for p in front.points] == ["AGD", "AGD"]


def test_no_design_raises_with_the_reason():
    table = make_table(aerial_m(1, 1000.0), aerial_m(1, 100.0, time_s=500.0))
    with pytest.raises(NoDesignError, match="budget max_time_s = 100 excludes every design"):
        solve_milp(DesignProblem(table, CATALOG, Constraints(max_time_s=100.0)))
    with pytest.raises(NoDesignError, match=r"every battery too heavy: aerial_m V1 needs 1000\.0 Wh"):
        solve_milp(DesignProblem(table.iloc[:1], CATALOG))
    with pytest.raises(NoDesignError, match="the constraints exclude every simulated fleet"):
        solve_milp(DesignProblem(table, CATALOG, Constraints(allowed_types=("ground",))))


def test_bad_arguments():
    problem = DesignProblem(make_table(aerial_m(1, 100.0)), CATALOG)
    with pytest.raises(ValueError):
        solve_milp(problem, ("cost_usd",))
    other = DesignProblem(make_table(aerial_m(1, 100.0)), CATALOG)
    with pytest.raises(ValueError, match="different DesignProblem"):
        solve_milp(problem, milp=DesignMILP(other))


@pytest.mark.slow
@pytest.mark.parametrize("ties", [False, True])
def test_case_study_sized_table_equals_enumeration(ties):
    problem = DesignProblem(synthetic_design_table(CATALOG, seed=10, ties=ties), CATALOG, Constraints(max_total=9))
    milp = DesignMILP(problem)
    assert_equal_fronts(problem, milp=milp)
    for pair in PAIRS:
        assert_equal_fronts(problem, pair, milp=milp)


def test_a_focused_model_reloads_for_queries_outside_the_region():
    # The sweep narrows the HiGHS model to its search region; later queries on the same model
    # (another front, single queries) need dropped rows back and must answer as a fresh model.
    problem = DesignProblem(synthetic_design_table(CATALOG, seed=13, n_rows=1500), CATALOG)
    milp = DesignMILP(problem)
    front = assert_equal_fronts(problem, milp=milp)
    assert front.stats["model_loads"] >= 1 and milp.n_columns < len(problem.table)
    loads = milp.n_loads
    assert_equal_fronts(problem, ("time_s", "cost_usd"), milp=milp)
    assert milp.n_loads > loads
    fresh = DesignMILP(problem)
    for bound in (800.0, 1500.0):
        assert milp.minimize("cost_usd", {"time_s": bound}).objectives() == fresh.minimize(
            "cost_usd", {"time_s": bound}).objectives()
