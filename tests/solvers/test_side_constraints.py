"""Side constraints: the [constraints] vocabulary and its validation, the structured (Pyomo) model
against the fast row model and against a brute force written here, infeasibility reasons, model files."""
from __future__ import annotations

import itertools
import math
from dataclasses import replace

import highspy
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tests.support.synthetic import synthetic_design_table

from milpdesign.cli.main import main
from milpdesign.model.catalog import BatteryTech, load_catalog
from milpdesign.model.errors import InputError, NoDesignError
from milpdesign.model.front import TypeDesign, evaluate_design, fronts_equal
from milpdesign.model.objectives import nondominated_mask
from milpdesign.model.problem import Constraints, DesignProblem
from milpdesign.model.resources import MASS_TOLERANCE, battery_mass_budget_kg
from milpdesign.model.side_constraints import SideConstraints, least_cost_batteries, row_robots, side_constraints_from
from milpdesign.model.study import load_study
from milpdesign.solvers import cross_check_solver, row_design, solve
from milpdesign.solvers.epsilon_sweep import solve_structured
from milpdesign.solvers.milp_model import DesignMILP
from milpdesign.solvers.pyomo_model import write_model
from milpdesign.solvers.row_design import least_cost_usd, row_objectives

CATALOG = load_catalog()
LITHIUM_100 = {"LiPo": 100, "LCO": 100, "LMO": 100, "LFP": 100}
ISSUE_TOML = """
[constraints]
same_battery_technology = true
max_battery_wh = { LiPo = 100, LCO = 100, LMO = 100, LFP = 100 }
max_battery_kg = 5.0
max_fleet_mass_kg = 40
max_total_battery_wh = 2000
max_robot_types = 2
min_robots = { ground = 1 }
stock = { "aerial_m V2" = 2 }
linear = [{ counts = { aerial_m = 1, ground = -2 }, max = 0 }]
"""
STUDY_HEAD = """
name = "t"
planners = ["AGD", "DARP"]
[[maps]]
name = "M1"
width_m = 100
height_m = 100
[fleet]
max_per_type = { aerial_m = 2, aerial_l = 1, ground = 2 }
[[tasks]]
name = "c"
requirements = [{ map = "M1", coverage = 0.9 }]
"""


def table(seed=1, max_per_type=2, ties=False):
    return synthetic_design_table(CATALOG, seed=seed, max_per_type=max_per_type, planners=("AGD", "DARP"), ties=ties)


def problem(side: SideConstraints, t=None, catalog=CATALOG, **limits) -> DesignProblem:
    return DesignProblem(table() if t is None else t, catalog, Constraints(side=side, **limits))


# -- the vocabulary --------------------------------------------------------------------------------
def test_the_issue_table_parses_with_every_name(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(STUDY_HEAD + ISSUE_TOML)
    study = load_study(path)
    study.check(CATALOG)
    side = study.constraints.side
    assert side.names() == ["same_battery_technology", "max_battery_wh", "max_battery_kg", "max_fleet_mass_kg",
                            "max_total_battery_wh", "max_robot_types", "min_robots", "stock", "linear"]
    assert side.coupled == ["same_battery_technology", "max_fleet_mass_kg"]
    assert side.max_battery_wh == LITHIUM_100 and side.stock == {"aerial_m V2": 2}
    assert 'stock = { "aerial_m V2" = 2 }' in side.describe()
    assert side_constraints_from({"same_battery_technology": True, "min_robots": {"ground": 1}}) == SideConstraints(
        same_battery_technology=True, min_robots={"ground": 1})


@pytest.mark.parametrize("body, where", [
    ("max_fleet_mass_kg = -1", "key 'constraints', field 'max_fleet_mass_kg': must be a number in (0,"),
    ("max_robot_types = 0", "field 'max_robot_types': must be an integer in [1, 1000]"),
    ("same_battery_technology = \"yes\"", "field 'same_battery_technology': must be true or false"),
    ("max_battery_wh = 100", "field 'max_battery_wh': must be a table"),
    ("stock = { aerial_m = 2 }", "key 'constraints.stock', field 'aerial_m': a stock limit names a type and"),
    ("min_robots = { ground = 1.5 }", "field 'ground': must be an integer"),
    ("linear = [{ counts = { ground = 1 } }]", "field 'max': give max and/or min"),
    ("linear = [{ counts = { ground = 1 }, min = 3, max = 1 }]", "field 'min': min = 3 exceeds max = 1"),
    ("max_fleet_kg = 3", "field 'max_fleet_kg': unknown key"),
])
def test_bad_values_are_one_line_naming_key_and_field(tmp_path, body, where):
    path = tmp_path / "s.toml"
    path.write_text(STUDY_HEAD + "[constraints]\n" + body + "\n")
    with pytest.raises(InputError) as error:
        load_study(path)
    assert where in str(error.value) and "\n" not in str(error.value)


@pytest.mark.parametrize("body, where", [
    ("max_battery_wh = { Lipo = 100 }", "key 'constraints.max_battery_wh', field 'Lipo': 'Lipo' is not a battery"),
    ("min_robots = { rover = 1 }", "field 'rover': 'rover' is not a robot type, kind or 'type variant'"),
    ("stock = { \"aerial_m V9\" = 1 }", "field 'aerial_m V9': aerial_m has no actuation variant 'V9'"),
])
def test_names_the_catalog_lacks_are_refused_by_the_check(tmp_path, body, where):
    path = tmp_path / "s.toml"
    path.write_text(STUDY_HEAD + "[constraints]\n" + body + "\n")
    with pytest.raises(InputError) as error:
        load_study(path).check(CATALOG)
    assert where in str(error.value)


# -- row-separable constraints: folded into the fast model --------------------------------------
ROW_SEPARABLE = [
    SideConstraints(max_battery_wh=LITHIUM_100),
    SideConstraints(max_battery_kg=1.0),
    SideConstraints(max_total_battery_wh=600.0),
    SideConstraints(max_robot_types=1),
    SideConstraints(min_robots={"ground": 1}),
    SideConstraints(min_robots={"aerial": 2}),
    SideConstraints(stock={"aerial_m V2": 1}),
    SideConstraints(linear=(side_constraints_from({"linear": [{"counts": {"aerial_m": 1, "ground": -1},
                                                               "max": 0}]}).linear)),
]


@pytest.mark.parametrize("side", ROW_SEPARABLE, ids=lambda s: s.names()[0])
def test_row_separable_constraints_fold_into_the_rows(side):
    p = problem(side)
    assert not side.coupled
    fast, reference = solve(p, "milp"), brute_force_front(p)
    assert fast.stats.get("model") is None  # the fast row model took it
    assert np.array_equal(fast.values(), reference)
    assert fronts_equal(fast, solve_structured(p, presolve=False)) == []
    assert fronts_equal(fast, solve(p, "enumerate")) == []
    unconstrained = solve(problem(SideConstraints()), "milp")
    assert fronts_equal(fast, unconstrained) != []  # each of these binds on this table
    if not side.limits_batteries:  # the antichain solver takes count limits and total energy
        assert cross_check_solver(p, "milp") == "antichain"
        assert fronts_equal(fast, solve(p, "antichain")) == []


def test_the_antichain_solver_refuses_what_it_does_not_model():
    p = problem(SideConstraints(max_battery_wh=LITHIUM_100))
    assert cross_check_solver(p, "milp") == "enumerate"
    with pytest.raises(ValueError, match="antichain solver assumes each type's battery is chosen alone"):
        solve(p, "antichain")


def test_the_fast_model_refuses_coupled_constraints():
    with pytest.raises(ValueError, match="not exact under same_battery_technology"):
        DesignMILP(problem(SideConstraints(same_battery_technology=True)))


# -- the structured model against the fast one and against brute force ----------------------------
@pytest.mark.parametrize("seed, ties", [(1, False), (2, True), (3, False)])
@pytest.mark.parametrize("objectives", [("cost_usd", "energy_wh", "time_s"), ("time_s", "cost_usd")])
def test_without_side_constraints_the_structured_front_is_the_fast_front(seed, ties, objectives):
    p = problem(SideConstraints(), table(seed, ties=ties))
    fast = solve(p, "milp", objectives)
    for presolve in (False, True):
        structured = solve_structured(p, objectives, presolve=presolve)
        assert fronts_equal(structured, fast, rel_tol=0.0) == []
    assert structured.solver == "pyomo"


def brute_force_front(p: DesignProblem, objectives=("cost_usd", "energy_wh", "time_s")) -> np.ndarray:
    """Every (row, technology per present type) with C = E, every constraint checked here from the
    catalog, then the nondominated objective vectors (sorted)."""
    side, catalog, cons = p.constraints.side, p.catalog, p.constraints
    vectors = []
    for _, record in p.table.iterrows():
        if not record["feasible"] or not math.isfinite(record["time_s"]):
            continue
        robots = [(t, int(record[f"n_{t}"]), str(record[f"actuation_{t}"]), float(record[f"energy_wh_{t}"]))
                  for t in p.robot_types if int(record[f"n_{t}"]) > 0]
        counts = {t: n for t, n, _, _ in robots}
        if side.max_robot_types is not None and len(robots) > side.max_robot_types:
            continue
        kinds = {t: catalog.actuation_module(t, v).kind for t, _, v, _ in robots}
        if any(sum(n for t, n in counts.items() if term in (t, kinds[t])) < m for term, m in side.min_robots.items()):
            continue
        if any(sum(n for t, n, v, _ in robots if f"{t} {v}" == term) > m for term, m in side.stock.items()):
            continue
        if any(sum(c * sum(n for t, n, v, _ in robots if term in (t, kinds[t], f"{t} {v}"))
                   for term, c in lin.counts) > lin.max for lin in side.linear):
            continue
        for techs in itertools.product(catalog.batteries, repeat=len(robots)):
            if side.same_battery_technology and len({b.technology for b in techs}) > 1:
                continue
            mass_kg, ok = 0.0, True
            for (t, n, v, e), b in zip(robots, techs):
                a, s = catalog.actuation_module(t, v), catalog.sensing_module(t)
                ok &= e / b.rho_wh_per_kg <= battery_mass_budget_kg(catalog, t, v) + MASS_TOLERANCE * a.m_max_kg
                ok &= e <= side.max_battery_wh.get(b.technology, math.inf)
                ok &= side.max_battery_kg is None or e / b.rho_wh_per_kg <= side.max_battery_kg
                mass_kg += n * (a.mass_kg + s.mass_kg + e / b.rho_wh_per_kg)
            ok &= side.max_fleet_mass_kg is None or mass_kg <= side.max_fleet_mass_kg * (1 + 1e-9)
            if not ok:
                continue
            designs = {t: TypeDesign(n, v, b.technology, e) for (t, n, v, e), b in zip(robots, techs)}
            point = evaluate_design(catalog, str(record["planner"]), designs, float(record["time_s"]))
            if side.max_total_battery_wh is not None and point.energy_wh > side.max_total_battery_wh:
                continue
            if cons.max_cost_usd is not None and point.cost_usd > cons.max_cost_usd:
                continue
            vectors.append(point.objectives(objectives))
    values = np.unique(np.array(vectors).reshape(-1, len(objectives)), axis=0)
    return values[nondominated_mask(values)] if len(values) else values


COUPLED_SIDES = {
    "same_battery_technology": lambda draw: SideConstraints(same_battery_technology=True),
    "max_fleet_mass_kg": lambda draw: SideConstraints(max_fleet_mass_kg=draw(st.floats(15.0, 60.0))),
    "both, with air-cargo limits": lambda draw: SideConstraints(
        same_battery_technology=True, max_battery_wh=LITHIUM_100, max_fleet_mass_kg=draw(st.floats(20.0, 80.0))),
}


@st.composite
def small_instances(draw, which):
    """A small catalog (3 battery technologies with drawn densities and prices), a design table on
    it and the coupled constraint with a drawn value."""
    techs = tuple(BatteryTech(name, draw(st.floats(30.0, 260.0)), draw(st.floats(0.5, 11.0)))
                  for name in ("LiPo", "NiMH", "NiH2"))
    catalog = replace(CATALOG, batteries=techs)
    t = synthetic_design_table(catalog, seed=draw(st.integers(0, 10_000)), max_per_type=1,
                               planners=("AGD", "DARP"), ties=draw(st.booleans()))
    return DesignProblem(t, catalog, Constraints(side=COUPLED_SIDES[which](draw)))


@pytest.mark.parametrize("which", list(COUPLED_SIDES))
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_under_coupled_constraints_the_front_is_the_brute_force_front(which, data):
    p = data.draw(small_instances(which))
    reference = brute_force_front(p)
    if not len(reference):
        with pytest.raises(NoDesignError):
            solve(p, "milp")
        return
    structured = solve_structured(p, presolve=False)  # the Pyomo model answers every query with rows
    assert np.array_equal(structured.values(), reference)
    assert fronts_equal(solve(p, "milp"), structured, rel_tol=0.0) == []  # the sweep's default path
    assert fronts_equal(solve(p, "enumerate"), structured, rel_tol=0.0) == []


def _least_cost_by_brute_force(p: DesignProblem, rows) -> np.ndarray:
    records = p.table.to_dict("records")
    best = [least_cost_batteries(p.catalog, p.constraints.side, row_robots(records[r], p.robot_types)) for r in rows]
    return np.array([np.nan if b is None else b.cost_usd for b in best])


@pytest.mark.parametrize("which", list(COUPLED_SIDES))
@settings(max_examples=8, deadline=None)
@given(data=st.data())
def test_vectorised_row_prices_are_the_brute_force_bit_for_bit(which, data):
    """row_design.least_cost_usd (every (row, technology) at once) against least_cost_batteries
    (one row, one assignment at a time) on drawn catalogs: the same cost in every bit, NaN exactly
    where no assignment fits."""
    p = data.draw(small_instances(which))
    rows = np.flatnonzero(row_objectives(p).designed)
    assert np.array_equal(least_cost_usd(p, rows), _least_cost_by_brute_force(p, rows), equal_nan=True)


@pytest.mark.parametrize("side", [SideConstraints(same_battery_technology=True),
                                  SideConstraints(max_fleet_mass_kg=20.0),
                                  SideConstraints(same_battery_technology=True, max_battery_wh=LITHIUM_100,
                                                  max_fleet_mass_kg=40.0)], ids=lambda s: "+".join(s.names()))
def test_vectorised_row_prices_on_the_bundled_catalog(side, monkeypatch):
    p = problem(side, table(2, ties=True))
    rows = np.flatnonzero(row_objectives(p).designed)
    reference = _least_cost_by_brute_force(p, rows)
    assert np.array_equal(least_cost_usd(p, rows), reference, equal_nan=True)
    monkeypatch.setattr(row_design, "ASSIGNMENTS_PER_CHUNK", 1)  # one row per chunk: the same prices
    assert np.array_equal(least_cost_usd(p, rows), reference, equal_nan=True)
    if side.max_fleet_mass_kg == 20.0:
        assert np.isnan(reference).any() and not np.isnan(reference).all()


def test_a_binding_coupled_constraint_changes_the_front():
    free = solve(problem(SideConstraints()), "milp")
    heavy = solve(problem(SideConstraints(max_fleet_mass_kg=25.0)), "milp")
    assert heavy.stats["model"] == "structured (Pyomo)" and fronts_equal(free, heavy) != []
    for point in heavy.points:
        mass = sum(d.count * (CATALOG.actuation_module(t, d.actuation).mass_kg + CATALOG.sensing_module(t).mass_kg
                              + d.capacity_wh / next(b.rho_wh_per_kg for b in CATALOG.batteries
                                                     if b.technology == d.battery))
                   for t, d in point.types.items() if d.count)
        assert mass <= 25.0 * (1 + 1e-9)


# -- infeasibility: which constraint, by how much -------------------------------------------------
@pytest.mark.parametrize("side, reason", [
    (SideConstraints(max_fleet_mass_kg=1.0), r"constraint max_fleet_mass_kg = 1 excludes every design: the lightest "
                                             r"admissible fleet weighs [\d.]+ kg with batteries \([\d.]+ kg over\)"),
    (SideConstraints(min_robots={"ground": 5}), r"constraint min_robots.ground \(5 <= 1 ground\) excludes every "
                                                r"design: the admissible fleets reach at most 2 \(3 short\)"),
    (SideConstraints(max_total_battery_wh=1.0), r"max_total_battery_wh = 1 excludes every design: the least "
                                                r"battery energy any admissible fleet needs is [\d.]+ Wh"),
    (SideConstraints(max_battery_wh={b.technology: 1.0 for b in CATALOG.batteries}),
     r"constraint max_battery_wh = \{ LiPo = 1, .*\} excludes every design: the closest fleet: .* needs [\d.]+ Wh "
     r"per battery, \w+ allows 1 Wh \([\d.]+ Wh over\)"),
    (SideConstraints(min_robots={"ground": 1}, stock={"ground V1": 0, "ground V2": 0}),
     r"the side constraints min_robots, stock together exclude every design \(each alone admits some\)"),
])
def test_an_infeasible_constraint_set_names_the_constraint_and_the_shortfall(side, reason):
    with pytest.raises(NoDesignError, match=reason):
        solve(problem(side), "milp")


# -- the model for other tools ----------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".lp", ".mps"])
def test_the_written_model_solves_to_the_least_sum_of_objectives(tmp_path, suffix):
    side = SideConstraints(same_battery_technology=True, max_fleet_mass_kg=30.0)
    p = problem(side, table(1, max_per_type=1))
    path = write_model(p, tmp_path / f"model{suffix}")
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("mip_rel_gap", 0.0)
    assert h.readModel(str(path)) == highspy.HighsStatus.kOk
    h.run()
    assert h.getModelStatus() == highspy.HighsModelStatus.kOptimal
    least = brute_force_front(p).sum(axis=1).min()  # the minimum of a sum is on the front
    assert h.getInfo().objective_function_value == pytest.approx(least, rel=1e-7)


def test_cli_refuses_unknown_solvers_and_model_formats(tmp_path, capsys):
    for argv, message in [(["--solver", "pyomo:"], "expected milp, pyomo, pyomo:<solver>"),
                          (["--write-model", str(tmp_path / "m.txt")], "the model is written as .lp or .mps")]:
        with pytest.raises(SystemExit) as exit_:
            main(["solve", "cs1", *argv])
        assert exit_.value.code == 2 and message in capsys.readouterr().err


def test_a_pyomo_solver_that_is_not_installed_is_named():
    from simulation.optional import MissingBackendError

    with pytest.raises(MissingBackendError, match="solver 'no-such-solver' is not installed for Pyomo"):
        solve(problem(SideConstraints()), "pyomo:no-such-solver")


def test_the_logistics_report_section_on_a_reduced_copy(tmp_path):
    """cs1-logistics' constraints on a small table: the constrained front equals brute force and
    differs from the unconstrained one; the section states the constraints and what each costs."""
    from pathlib import Path

    from milpdesign.decisions.side_costs import side_costs
    from milpdesign.report.side_constraints_section import FIGURE, render_side_constraints_section

    study = load_study(Path(__file__).parents[2] / "data" / "studies" / "cs1-logistics.toml")
    study.check(CATALOG)
    side = study.constraints.side
    assert side.coupled == ["same_battery_technology", "max_fleet_mass_kg"] and side.max_battery_wh == LITHIUM_100
    t = table(4, max_per_type=1)
    costs = side_costs(t, CATALOG, Constraints(side=replace(side, max_fleet_mass_kg=20.0)))
    together = costs.together
    assert together.model == "enumeration"
    assert np.array_equal(together.front.values(), brute_force_front(DesignProblem(t, CATALOG, Constraints(
        side=replace(side, max_fleet_mass_kg=20.0)))))
    assert fronts_equal(together.front, costs.unconstrained.front) != []
    assert [c.label.split(" = ")[0] for c in costs.alone] == ["same_battery_technology", "max_battery_wh",
                                                               "max_fleet_mass_kg"]
    text = "\n".join(render_side_constraints_section(costs, tmp_path))
    assert "`max_fleet_mass_kg = 20` (coupled: the structured model (Pyomo) carries it)" in text
    assert "`max_battery_wh = { LiPo = 100, LCO = 100, LMO = 100, LFP = 100 }` (row-separable" in text
    assert "knee vs none" in text and (tmp_path / FIGURE).exists()
