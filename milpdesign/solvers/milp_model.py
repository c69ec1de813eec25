"""The co-design MILP: one design-table row, per robot type a battery and a continuous capacity.

Math (rows r of the design table, robot types t; a *group* g = (t, n, v) is "n robots of type t
with actuation variant v"; an *option* k = (g, b) adds the battery technology b):

    z_r in {0,1}      row r (planner + fleet) is chosen          sum_r z_r = 1
    y_k in {0,1}      type t is built as option k                sum_{k in g} y_k = sum_{r in g} z_r
    c_k >= 0          per-robot capacity of option k (Wh)        c_k <= Cmax_k y_k
                      Cmax_k = rho_b (m_max - m_act - m_sens)    (the mass limit, exact)
    energy need       sum_{k in g} c_k >= sum_{r in g} E_{r,t} z_r
    cost_usd   = sum_k n_k (u_k y_k + c_k / alpha_b)             u_k = actuation + sensing cost
    energy_wh  = sum_k n_k c_k
    time_s     = sum_r T_r z_r

The count x capacity product n_t C_t is linearised exactly by the one-hot (count, variant,
technology) binaries with disaggregated capacities: n is data inside each option, so every
product is linear, and the disaggregation is the convex hull of each type's choice (no capacity
grid). The row choice links to the per-type one-hot by one equality per group, so the model has
R + K binaries, K capacities and three objective variables, about 2K + 60 rows and
R * (types + 2) nonzeros. (Per-row valid inequalities T_r z_r <= f_time etc. let propagation drop
rows over a bound, but made each solve ~3x slower at 10k rows; they are not used.)

Fleet limits (problem.Constraints) and budgets are model constraints built from the same tidy
tables: a constraint set such as a Case Study II/III baseline is a different model, not a
different code path. Objectives are the variables ``f[cost_usd|energy_wh|time_s]`` with mutable
upper bounds ``f_ub`` (epsilon-constraint bounds) and mutable objective weights ``weight``, so a
Pareto sweep re-solves the persistent HiGHS model (pyomo.contrib.solver 'highs') with changed
Params; nothing is rebuilt. Rows flagged infeasible stay in the model with ``z_r`` forced to 0
(their time is inf; its coefficient is 0 and irrelevant).

Extraction is exact and independent of solver floats: the chosen row r (the z_r at 1) fixes the
planner, counts, variants and per-type energy E_t; each type gets C_t = E_t and the least-cost
battery of resources.design_robot (tie rule cost -> mass -> catalog order), and the objectives
are recomputed by front.evaluate_design. The solver's own battery choice is not used: for a
fixed row the least-cost battery is optimal for every objective (it only changes cost).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pyomo.environ as pyo
from pyomo.contrib.solver.common.factory import SolverFactory
from pyomo.contrib.solver.common.results import TerminationCondition

from ..front import FrontPoint
from ..objectives import BUDGETS, OBJECTIVES, check_objective_names, closed_bound
from ..problem import DesignProblem
from ..resources import MASS_TOLERANCE, InfeasibleRobot, battery_mass_budget_kg
from .row_design import row_point

# HiGHS settings. mip_rel_gap = 0 (the default 1e-4 would lose front points) and an absolute
# gap far below the objective resolutions we accept (epsilon_sweep.objective_resolution). The primal
# feasibility tolerance is tightened from 1e-7 (free); tightening mip_feasibility_tolerance too
# made solves 10x slower, and bounds are verified exactly on extraction instead (best_row).
# Presolve is off: on this structure it spent > 1 s per solve (1026 rows) and removed nothing
# that mattered; without it a solve takes ~0.05 s.
MIP_ABS_GAP = 1e-7
HIGHS_OPTIONS = {"presolve": "off", "primal_feasibility_tolerance": 1e-9, "random_seed": 0}
# Relative width of the band around a bound inside which the solver's tolerances cannot be
# trusted to put a row on the right side (10x the integrality tolerance).
BOUND_BAND = 1e-5


@dataclass(frozen=True)
class ModelTables:
    """The tidy tables the model is built from.

    rows:    one row per design-table row (index = row position): planner, admissible_data
             (feasible and finite time), time_s (0 where infeasible), and per type n_<t>,
             energy_wh_<t>, group_<t> (group id, -1 when the type is absent).
    groups:  one row per (robot_type, count, variant) present in the table.
    options: one row per (group, battery): robot_type, count, variant, battery, unit_cost_usd
             (actuation + sensing per robot), usd_per_wh (1/alpha), max_capacity_wh (mass limit;
             negative when the modules alone exceed m_max).
    """

    rows: pd.DataFrame
    groups: pd.DataFrame
    options: pd.DataFrame


def model_tables(problem: DesignProblem) -> ModelTables:
    """Tidy the design table and catalog into the row, group and option tables. O(R * types)."""
    table, catalog = problem.table, problem.catalog
    rows = pd.DataFrame({"planner": table["planner"].astype(str).to_numpy()})
    time_s = pd.to_numeric(table["time_s"], errors="coerce").to_numpy(dtype=float)
    feasible = table["feasible"].to_numpy(dtype=bool) & np.isfinite(time_s)
    rows["admissible_data"] = feasible
    rows["time_s"] = np.where(feasible, time_s, 0.0)
    group_keys: list[tuple[str, int, str]] = []
    group_id: dict[tuple[str, int, str], int] = {}
    for t in problem.robot_types:
        counts = pd.to_numeric(table[f"n_{t}"], errors="coerce").to_numpy(dtype=float)
        if np.any(~np.isfinite(counts)) or np.any(counts < 0) or np.any(counts != np.round(counts)):
            raise ValueError(f"design table column n_{t} must hold non-negative integers")
        counts = counts.astype(int)
        energy = pd.to_numeric(table[f"energy_wh_{t}"], errors="coerce").to_numpy(dtype=float)
        bad = feasible & (counts > 0) & ~(np.isfinite(energy) & (energy >= 0))
        if bad.any():
            raise ValueError(f"design table row {int(np.flatnonzero(bad)[0])}: energy_wh_{t} must be a "
                             f"finite non-negative number on a feasible row")
        variants = table[f"actuation_{t}"].astype(str).to_numpy()
        known = set(catalog.variants(t))
        groups = np.full(len(table), -1, dtype=int)
        for i in np.flatnonzero(counts > 0):
            key = (t, int(counts[i]), variants[i])
            if key not in group_id:
                if variants[i] not in known:
                    raise ValueError(f"design table row {i}: actuation_{t} = {variants[i]!r} is not a "
                                     f"catalog variant of {t} ({', '.join(sorted(known))})")
                group_id[key] = len(group_keys)
                group_keys.append(key)
            groups[i] = group_id[key]
        rows[f"n_{t}"] = counts
        rows[f"energy_wh_{t}"] = np.where(feasible & (counts > 0), energy, 0.0)
        rows[f"group_{t}"] = groups
    groups = pd.DataFrame(group_keys, columns=["robot_type", "count", "variant"])
    options = []
    for g, (t, n, v) in enumerate(group_keys):
        a = catalog.actuation_module(t, v)
        unit_cost_usd = a.cost_usd + catalog.sensing_module(t).cost_usd
        budget_kg = battery_mass_budget_kg(catalog, t, v) + MASS_TOLERANCE * a.m_max_kg
        for b in catalog.batteries:
            options.append({"group": g, "robot_type": t, "count": n, "variant": v, "battery": b.technology,
                            "unit_cost_usd": unit_cost_usd, "usd_per_wh": 1.0 / b.alpha_wh_per_usd,
                            "max_capacity_wh": b.rho_wh_per_kg * budget_kg})
    options = pd.DataFrame(options, columns=["group", "robot_type", "count", "variant", "battery",
                                             "unit_cost_usd", "usd_per_wh", "max_capacity_wh"])
    return ModelTables(rows=rows, groups=groups, options=options)


def build_model(tables: ModelTables, problem: DesignProblem) -> pyo.ConcreteModel:
    """The Pyomo model of the design problem (module docstring), fleet limits and budgets included."""
    rows, groups, options = tables.rows, tables.groups, tables.options
    cons = problem.constraints
    m = pyo.ConcreteModel(name="fleet_codesign")
    m.R = pyo.RangeSet(0, len(rows) - 1)
    m.K = pyo.RangeSet(0, len(options) - 1) if len(options) else pyo.Set(initialize=[])
    m.z = pyo.Var(m.R, domain=pyo.Binary)
    m.y = pyo.Var(m.K, domain=pyo.Binary)
    m.c = pyo.Var(m.K, domain=pyo.NonNegativeReals)
    m.f_ub = pyo.Param(OBJECTIVES, initialize=math.inf, mutable=True, within=pyo.Any)
    m.weight = pyo.Param(OBJECTIVES, initialize=0.0, mutable=True)
    m.f = pyo.Var(OBJECTIVES, bounds=lambda m, j: (None, m.f_ub[j]))

    z, y, c = m.z, m.y, m.c
    rows_of_group = {g: [] for g in range(len(groups))}
    need_of_group = {g: [] for g in range(len(groups))}  # (row, E) pairs
    for t in problem.robot_types:
        for r, g, e in zip(rows.index, rows[f"group_{t}"], rows[f"energy_wh_{t}"]):
            if g >= 0:
                rows_of_group[g].append(r)
                need_of_group[g].append((r, e))
    options_of_group = options.groupby("group").groups
    n_k, u_k = options["count"].to_numpy(), options["unit_cost_usd"].to_numpy()
    p_k, cmax_k = options["usd_per_wh"].to_numpy(), options["max_capacity_wh"].to_numpy()

    # The choice: one row, and per group exactly as many type options as rows of that group chosen.
    m.one_row = pyo.Constraint(expr=pyo.quicksum(z[r] for r in m.R) == 1)
    infeasible = rows.index[~rows["admissible_data"]].tolist()
    if infeasible:
        m.infeasible_rows = pyo.Constraint(expr=pyo.quicksum(z[r] for r in infeasible) == 0)
    m.link = pyo.Constraint(range(len(groups)), rule=lambda m, g: pyo.quicksum(
        y[k] for k in options_of_group[g]) == pyo.quicksum(z[r] for r in rows_of_group[g]))
    # Battery: capacity only on the chosen option, under the mass limit; enough for the chosen row.
    m.mass_limit = pyo.Constraint(m.K, rule=lambda m, k: c[k] <= max(cmax_k[k], 0.0) * y[k])
    unusable = [k for k in m.K if cmax_k[k] < 0]  # modules alone exceed m_max
    if unusable:
        m.modules_too_heavy = pyo.Constraint(expr=pyo.quicksum(y[k] for k in unusable) == 0)
    m.energy_need = pyo.Constraint(range(len(groups)), rule=lambda m, g: pyo.quicksum(
        c[k] for k in options_of_group[g]) >= pyo.quicksum(e * z[r] for r, e in need_of_group[g]))
    # Objectives.
    m.cost_def = pyo.Constraint(expr=m.f["cost_usd"] == pyo.quicksum(
        n_k[k] * u_k[k] * y[k] + n_k[k] * p_k[k] * c[k] for k in m.K))
    m.energy_def = pyo.Constraint(expr=m.f["energy_wh"] == pyo.quicksum(n_k[k] * c[k] for k in m.K))
    time_s = rows["time_s"].to_numpy()
    m.time_def = pyo.Constraint(expr=m.f["time_s"] == pyo.quicksum(
        time_s[r] * z[r] for r in m.R if time_s[r] != 0.0))
    m.objective = pyo.Objective(expr=pyo.quicksum(m.weight[j] * m.f[j] for j in OBJECTIVES),
                                sense=pyo.minimize)

    # Fleet limits (the linear form of problem.row_admissible) and budgets.
    def options_where(mask) -> list[int]:
        return options.index[mask].tolist()

    def forbid(name: str, ks: list[int]) -> None:
        if ks:
            m.add_component(name, pyo.Constraint(expr=pyo.quicksum(y[k] for k in ks) == 0))

    allowed_planners = None
    if cons.fixed_planner is not None:
        allowed_planners = {cons.fixed_planner}
    if cons.planners is not None:
        allowed_planners = set(cons.planners) & (allowed_planners or set(cons.planners))
    if allowed_planners is not None:
        excluded = rows.index[~rows["planner"].isin(allowed_planners)].tolist()
        if excluded:
            m.planner_limit = pyo.Constraint(expr=pyo.quicksum(z[r] for r in excluded) == 0)
    for t, n_max in cons.max_per_type.items():
        forbid(f"max_per_type_{t}", options_where((options["robot_type"] == t) & (options["count"] > n_max)))
    if cons.allowed_types is not None:
        forbid("allowed_types", options_where(~options["robot_type"].isin(cons.allowed_types)))
    for t, variant in cons.fixed_actuation.items():
        forbid(f"fixed_actuation_{t}", options_where((options["robot_type"] == t) & (options["variant"] != variant)))
    if cons.max_total is not None:
        m.max_total = pyo.Constraint(expr=pyo.quicksum(n_k[k] * y[k] for k in m.K) <= cons.max_total)
    if cons.homogeneous:
        m.homogeneous = pyo.Constraint(expr=pyo.quicksum(y[k] for k in m.K) <= 1)
    for j, name in BUDGETS.items():
        budget = getattr(cons, name)
        if budget is not None:
            m.add_component(f"budget_{j}", pyo.Constraint(expr=m.f[j] <= budget))
    return m


def row_objectives(problem: DesignProblem) -> dict[str, np.ndarray]:
    """Per row: cost_usd (least-cost batteries), energy_wh, time_s; NaN where no design exists.

    Vectorised closed form of row_design.row_point (float results may differ in the last bits
    from it: use for screening, not as the reference). Fleet limits and budgets are not applied.
    O(R * types * batteries).
    """
    table, catalog = problem.table, problem.catalog
    time_s = np.asarray(table["time_s"], dtype=float)
    ok = np.asarray(table["feasible"], dtype=bool) & np.isfinite(time_s)
    cost, energy = np.zeros(len(table)), np.zeros(len(table))
    for t in problem.robot_types:
        n = np.asarray(table[f"n_{t}"], dtype=float)
        e = np.where(n > 0, np.asarray(table[f"energy_wh_{t}"], dtype=float), 0.0)
        variants = np.asarray(table[f"actuation_{t}"]).astype(str)
        unit = np.full(len(table), np.nan)
        for v in catalog.variants(t):
            rows = (n > 0) & (variants == v)
            if not rows.any():
                continue
            a = catalog.actuation_module(t, v)
            limit_kg = battery_mass_budget_kg(catalog, t, v) + MASS_TOLERANCE * a.m_max_kg
            battery = np.full(rows.sum(), np.inf)
            for b in catalog.batteries:
                fits = e[rows] / b.rho_wh_per_kg <= limit_kg
                battery = np.where(fits, np.minimum(battery, e[rows] / b.alpha_wh_per_usd), battery)
            unit[rows] = a.cost_usd + catalog.sensing_module(t).cost_usd + battery
        present = n > 0
        ok &= ~present | np.isfinite(unit)
        cost += np.where(present, n * np.nan_to_num(unit, posinf=0.0), 0.0)
        energy += n * e
    nan = np.where(ok, 0.0, np.nan)
    return {"cost_usd": cost + nan, "energy_wh": energy + nan, "time_s": np.where(ok, time_s, np.nan)}


class DesignMILP:
    """The MILP of one DesignProblem, built once and re-solved with changed Params.

    Example::

        milp = DesignMILP(problem)
        p = milp.minimize("cost_usd", bounds={"time_s": 300.0})   # cheapest design with time <= 300 s
        p.fleet_label, p.cost_usd                                  # None when no design qualifies

    Complexity: building is O(R * types); a solve is one HiGHS branch and bound on R + 2K binaries
    (K = 8 batteries x (type, count, variant) groups, 144 for Case Study I).
    """

    def __init__(self, problem: DesignProblem, threads: int = 1):
        tick = time.perf_counter()
        self.problem = problem
        self.tables = model_tables(problem)
        self.screen = row_objectives(problem)
        self.model = build_model(self.tables, problem)
        self.build_time_s = time.perf_counter() - tick
        self.n_solves = 0
        self.n_retries = 0
        self.solve_time_s = 0.0
        self._threads = threads
        self._solver = None
        # Rows by their per-type group pattern: a solution's y identifies the pattern, so only the
        # z of those rows are read back (not all R).
        patterns = self.tables.rows[[f"group_{t}" for t in problem.robot_types]].to_numpy()
        self._rows_of_pattern: dict[tuple, np.ndarray] = {}
        for key, idx in pd.Series(range(len(patterns))).groupby([patterns[:, i] for i in range(patterns.shape[1])]):
            self._rows_of_pattern[tuple(int(x) for x in np.atleast_1d(key))] = idx.to_numpy()
        self._group_of_option = self.tables.options["group"].to_numpy()
        self._type_of_group = self.tables.groups["robot_type"].tolist()

    # -- solving ---------------------------------------------------------------------------------
    def _solver_instance(self):
        if self._solver is None:
            solver = SolverFactory("highs")
            updates = solver.config.auto_updates
            # The structure never changes between solves: only Params (bounds, weights) and the
            # occasional fixed binary (pushed explicitly with update_variables).
            updates.check_for_new_or_removed_constraints = False
            updates.check_for_new_or_removed_vars = False
            updates.check_for_new_or_removed_params = False
            updates.check_for_new_objective = False
            updates.update_constraints = False
            updates.update_vars = False
            updates.update_named_expressions = False
            updates.update_objective = False
            solver.set_instance(self.model)  # so binaries can be fixed before the first solve
            self._solver = solver
        return self._solver

    def solve_row(self, weights: dict[str, float], upper: dict[str, float] | None = None,
                  exclude: list[int] = ()) -> int | None:
        """Minimise sum weights[j] f_j subject to f_j <= upper[j]; the chosen row position or None.

        ``upper`` bounds are inclusive up to HiGHS tolerances (use best_row for exact bounds);
        missing objectives are unbounded; ``exclude`` rows are barred for this solve. Raises
        RuntimeError when HiGHS ends without a proof either way.
        """
        upper = upper or {}
        check_objective_names(list(weights) + list(upper))
        m = self.model
        for j in OBJECTIVES:
            m.weight[j] = float(weights.get(j, 0.0))
            m.f_ub[j] = float(upper.get(j, math.inf))
        solver = self._solver_instance()
        barred = self._bar([m.z[int(r)] for r in exclude])
        tick = time.perf_counter()
        try:
            results = solver.solve(m, load_solutions=False, raise_exception_on_nonoptimal_result=False,
                                   rel_gap=0.0, abs_gap=MIP_ABS_GAP, threads=self._threads,
                                   solver_options=HIGHS_OPTIONS)
            self.n_solves += 1
            status = results.termination_condition
            if status in (TerminationCondition.provenInfeasible, TerminationCondition.infeasibleOrUnbounded):
                return None
            if status != TerminationCondition.convergenceCriteriaSatisfied:
                raise RuntimeError(f"HiGHS ended with {status} (solve {self.n_solves})")
            return self._chosen_row(results.solution_loader)  # before unbarring: that drops the solution
        finally:
            self.solve_time_s += time.perf_counter() - tick
            self._unbar(barred)

    def _chosen_row(self, loader) -> int:
        y_values = loader.get_vars(list(self.model.y.values()))
        pattern = {t: -1 for t in self.problem.robot_types}
        for k, v in enumerate(self.model.y.values()):
            if y_values[v] > 0.5:
                pattern[self._type_of_group[self._group_of_option[k]]] = int(self._group_of_option[k])
        candidates = self._rows_of_pattern[tuple(pattern[t] for t in self.problem.robot_types)]
        z_vars = [self.model.z[int(r)] for r in candidates]
        z_values = loader.get_vars(z_vars)
        return int(candidates[int(np.argmax([z_values[v] for v in z_vars]))])

    def best_row(self, weights: dict[str, float], upper: dict[str, float] | None = None,
                 accept=None, batteries: dict[str, str] | None = None) -> tuple[int, FrontPoint] | None:
        """solve_row with exact bounds: the chosen row and its exact point (row_design.row_point).

        ``accept(point) -> bool`` is the exact (float) form of the bounds. HiGHS may let a design
        through that misses a bound by its tolerances (integrality 1e-6 lets T_r z_r exceed a
        bound by ~1e-6 T_r), so (a) rows whose values lie within that band of a bound are checked
        exactly beforehand and barred if they fail ``accept``, and (b) an answer that still fails
        ``accept`` (or whose battery is over the mass limit by a tolerance) is barred and the
        query re-solved, counted in ``n_retries``. Tolerances therefore never admit a wrong design.
        """
        upper = upper or {}
        check_objective_names(list(weights) + list(upper))
        barred = self._uncertain_failures(upper, accept, batteries)
        while True:
            row = self.solve_row(weights, upper, exclude=barred)
            if row is None:
                return None
            point = self._exact_point(row, accept, batteries)
            if point is not None:
                return row, point
            barred.append(row)
            self.n_retries += 1

    def _exact_point(self, row: int, accept, batteries) -> FrontPoint | None:
        """The exact point of ``row`` if it exists and passes ``accept``, else None."""
        try:
            point = row_point(self.problem, row, batteries)
        except InfeasibleRobot:
            return None
        return point if accept is None or accept(point) else None

    def _uncertain_failures(self, upper: dict[str, float], accept, batteries) -> list[int]:
        """Rows within the solver's tolerance band (1e-5 relative) of a bound that fail it exactly."""
        near = np.zeros(len(self.tables.rows), dtype=bool)
        for j, bound in upper.items():
            if math.isfinite(bound):
                values = self.screen[j]
                near |= np.abs(values - bound) <= BOUND_BAND * max(1.0, abs(bound))
        return [int(r) for r in np.flatnonzero(near) if self._exact_point(int(r), accept, batteries) is None]

    def minimize(self, objective: str, bounds: dict[str, float] | None = None,
                 fix: dict | None = None) -> FrontPoint | None:
        """The design minimising ``objective`` with f_j <= bounds[j] (inclusive); None if none exists.

        Lexicographic: a second solve minimises the sum of the other objectives among designs at
        the optimal value, so the design returned is Pareto-optimal, not merely optimal. ``fix``
        pins design fields for this query: "planner", "n_<type>", "actuation_<type>",
        "battery_<type>", e.g. {"planner": "AGD", "n_ground": 0, "battery_aerial_m": "LiPo"}.
        Budgets and fleet limits of the problem always apply. Among designs with equal
        objectives the answer is whichever HiGHS returns (solve_milp applies the row tie rule).
        """
        check_objective_names([objective] + list(bounds or {}))
        bounds = {j: float(b) for j, b in (bounds or {}).items()}
        fix = dict(fix or {})
        batteries = {key.split("_", 1)[1]: value for key, value in fix.items() if key.startswith("battery_")}
        barred = self._bar(self._incompatible(fix))
        try:
            first = self.best_row({objective: 1.0}, bounds, lambda p: _within(p, bounds), batteries)
            if first is None:
                return None
            best = first[1]
            # Second stage: at most the optimum (plus float slack the exact check takes back).
            cap = dict(bounds)
            cap[objective] = closed_bound(getattr(best, objective))
            second = self.best_row({j: 1.0 for j in OBJECTIVES if j != objective}, cap,
                                   lambda p: _within(p, bounds) and getattr(p, objective) <= getattr(best, objective),
                                   batteries)
            return best if second is None else second[1]
        finally:
            self._unbar(barred)

    # -- barring rows and options ----------------------------------------------------------------
    def _incompatible(self, fix: dict) -> list:
        """The binaries a ``fix`` (see minimize) sets to 0."""
        rows, options = self.tables.rows, self.tables.options
        zero_rows = np.zeros(len(rows), dtype=bool)
        zero_options = np.zeros(len(options), dtype=bool)
        for key, value in fix.items():
            field, _, t = key.partition("_")
            if key == "planner":
                zero_rows |= rows["planner"].to_numpy() != value
            elif field == "n" and t in self.problem.robot_types:
                zero_rows |= rows[f"n_{t}"].to_numpy() != int(value)
            elif field in ("actuation", "battery") and t in self.problem.robot_types:
                column = "variant" if field == "actuation" else "battery"
                zero_options |= (options["robot_type"].to_numpy() == t) & (options[column].to_numpy() != value)
            else:
                raise ValueError(f"cannot fix {key!r}; expected planner, n_<type>, actuation_<type> or "
                                 f"battery_<type> with <type> in {', '.join(self.problem.robot_types)}")
        return ([self.model.z[int(r)] for r in np.flatnonzero(zero_rows)]
                + [self.model.y[int(k)] for k in np.flatnonzero(zero_options)])

    def _bar(self, variables: list) -> list:
        """Fix binaries to 0 in the persistent model (those already fixed are left alone)."""
        variables = [v for v in variables if not v.fixed]
        for v in variables:
            v.fix(0)
        if variables:
            self._solver_instance().update_variables(variables)
        return variables

    def _unbar(self, variables: list) -> None:
        for v in variables:
            v.unfix()
        if variables:
            self._solver_instance().update_variables(variables)


def _within(point: FrontPoint, bounds: dict[str, float]) -> bool:
    return all(getattr(point, j) <= b for j, b in bounds.items())
