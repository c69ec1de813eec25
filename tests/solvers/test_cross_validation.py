"""Cross-validation: antichain front == brute force == enumeration == MILP, point by point and design.

The brute force here is independent of both solvers: every admissible row, design_robot per type
(C = E, least-cost battery), evaluate_design, the budgets, then an O(n^2) Pareto filter with the
tie rule (equal objective vectors keep the smallest row position). milpdesign.solvers.enumeration and
milpdesign.solvers.epsilon_sweep (solve_enumerate, solve_milp) are compared against it and each other.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tests.support.synthetic import synthetic_design_table

from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import NoDesignError
from milpdesign.model.front import Front, TypeDesign, evaluate_design, fronts_equal
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import Constraints, DesignProblem, row_admissible
from milpdesign.model.resources import InfeasibleRobot, design_robot
from milpdesign.solvers.antichain import solve_antichain
from milpdesign.solvers.enumeration import solve_enumerate
from milpdesign.solvers.epsilon_sweep import solve_milp

CATALOG = load_catalog()
TYPES = ("aerial_m", "aerial_l", "ground")
OBJECTIVE_SETS = [OBJECTIVES, ("cost_usd", "time_s"), ("cost_usd", "energy_wh"), ("energy_wh", "time_s")]


def brute_front(problem: DesignProblem, objectives=OBJECTIVES) -> Front:
    c = problem.constraints
    points = []
    for iloc in range(len(problem.table)):
        r = problem.table.iloc[iloc]
        if not row_admissible(r, c, problem.robot_types):
            continue
        types = {}
        try:
            for t in problem.robot_types:
                n = int(r[f"n_{t}"])
                if n == 0:
                    types[t] = TypeDesign(0)
                    continue
                e = float(r[f"energy_wh_{t}"])
                robot = design_robot(problem.catalog, t, r[f"actuation_{t}"], e)
                types[t] = TypeDesign(n, r[f"actuation_{t}"], robot.battery, e)
        except InfeasibleRobot:
            continue
        p = evaluate_design(problem.catalog, r["planner"], types, float(r["time_s"]))
        if any(b is not None and v > b for v, b in ((p.cost_usd, c.max_cost_usd), (p.energy_wh, c.max_energy_wh),
                                                   (p.time_s, c.max_time_s))):
            continue
        points.append(p)
    values = np.array([p.objectives(objectives) for p in points]).reshape(len(points), len(objectives))
    keep = []
    for i, v in enumerate(values):
        le = np.all(values <= v, axis=1)
        beaten = le & (np.any(values < v, axis=1) | (np.arange(len(values)) < i))
        beaten[i] = False
        if not beaten.any():
            keep.append(points[i])
    return Front(tuple(objectives), keep, solver="brute force") if keep else None


def solve_or_none(solver, problem, objectives):
    """The front, or None when the solver reports that no design exists."""
    try:
        return solver(problem, objectives)
    except NoDesignError:
        return None


def assert_same(a: Front | None, b: Front | None):
    if a is None or b is None:
        assert a is None and b is None, f"one solver found no design: {a and a.solver}, {b and b.solver}"
        return
    diffs = fronts_equal(a, b, rel_tol=1e-6)
    assert not diffs, "\n".join(diffs[:10])
    for pa, pb in zip(a.points, b.points):
        for t in TYPES:
            da, db = pa.types.get(t, TypeDesign(0)), pb.types.get(t, TypeDesign(0))
            assert da.count == db.count and (da.count == 0 or abs(da.capacity_wh - db.capacity_wh) <= 1e-6 * max(
                1.0, da.capacity_wh)), (t, da, db)
        assert pa.planner == pb.planner


@st.composite
def instances(draw, max_rows=150):
    """A small synthetic problem (max_per_type 1 or 2, at most ``max_rows`` rows) and objectives."""
    max_per_type = draw(st.sampled_from([1, 2]))
    seed = draw(st.integers(0, 10_000))
    ties = draw(st.booleans())
    n_rows = draw(st.integers(20, max_rows)) if max_per_type == 2 or max_rows < 78 else None
    table = synthetic_design_table(CATALOG, seed=seed, max_per_type=max_per_type, n_rows=n_rows, ties=ties,
                                   infeasible_fraction=draw(st.sampled_from([0.0, 0.1, 0.4])))
    kw = {}
    if draw(st.booleans()):
        kw["max_per_type"] = {t: draw(st.integers(0, 2)) for t in draw(st.sets(st.sampled_from(TYPES), max_size=1))}
    if draw(st.booleans()):
        kw["max_total"] = draw(st.integers(2, 6))
    if draw(st.integers(0, 3)) == 0:
        kw["allowed_types"] = tuple(sorted(draw(st.sets(st.sampled_from(TYPES), min_size=1))))
    if draw(st.integers(0, 3)) == 0:
        kw["fixed_actuation"] = {draw(st.sampled_from(TYPES)): draw(st.sampled_from(["V1", "V2"]))}
    planner_rule = draw(st.integers(0, 5))
    if planner_rule == 0:
        kw["fixed_planner"] = draw(st.sampled_from(["AGD", "DARP", "MRTA"]))
    elif planner_rule == 1:
        kw["planners"] = tuple(sorted(draw(st.sets(st.sampled_from(["AGD", "DARP", "MRTA"]), min_size=1))))
    kw["homogeneous"] = draw(st.integers(0, 6)) == 0
    for name, lo, hi in (("max_cost_usd", 5000.0, 40000.0), ("max_energy_wh", 1000.0, 10000.0),
                         ("max_time_s", 500.0, 5000.0)):
        if draw(st.integers(0, 4)) == 0:
            kw[name] = draw(st.floats(lo, hi))
    objectives = draw(st.sampled_from(OBJECTIVE_SETS))
    return DesignProblem(table, CATALOG, Constraints(**kw)), objectives


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_antichain_equals_brute_force_on_random_instances(case):
    problem, objectives = case
    assert_same(solve_or_none(solve_antichain, problem, objectives), brute_front(problem, objectives))


PEERS = (("solve_enumerate", solve_enumerate), ("solve_milp", solve_milp))


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances(max_rows=60))
def test_antichain_equals_enumeration_and_milp_on_random_instances(case):
    problem, objectives = case
    front = solve_or_none(solve_antichain, problem, objectives)
    for _, solver in PEERS:
        assert_same(front, solve_or_none(solver, problem, objectives))


@pytest.mark.slow
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_antichain_equals_milp_on_many_random_instances(case):
    problem, objectives = case
    assert_same(solve_or_none(solve_antichain, problem, objectives), solve_or_none(solve_milp, problem, objectives))


@pytest.mark.parametrize("objectives", OBJECTIVE_SETS[:2])
def test_case_study_sized_table_against_brute_force(objectives):
    table = synthetic_design_table(CATALOG, seed=11, max_per_type=3)  # 1026 rows like Case Study I
    problem = DesignProblem(table, CATALOG, Constraints(max_total=9))
    front = solve_antichain(problem, objectives)
    assert len(front.points) > 5
    assert_same(front, brute_front(problem, objectives))


@pytest.mark.slow
@pytest.mark.parametrize("objectives", OBJECTIVE_SETS)
@pytest.mark.parametrize("ties", [False, True])
def test_case_study_sized_table_all_solvers(objectives, ties):
    table = synthetic_design_table(CATALOG, seed=12, max_per_type=3, ties=ties)
    problem = DesignProblem(table, CATALOG, Constraints(max_total=9))
    front = solve_antichain(problem, objectives)
    assert_same(front, brute_front(problem, objectives))
    for _, solver in PEERS:
        assert_same(front, solver(problem, objectives))
