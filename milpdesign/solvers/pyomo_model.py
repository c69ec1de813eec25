"""The structured co-design MILP in Pyomo: module variables, every side constraint, three objectives.

This is the design card's formulation (paper "Task-Driven Co-Design of Heterogeneous Multi-Robot
Systems", Section 6): the fleet is chosen module by module, so constraints that couple robot
types (model.side_constraints: one battery technology, total fleet mass) are linear constraints
on its variables. The fast model (solvers.milp_model) prices each row in closed form instead and
is exact only while every constraint is row-separable.

Data. R: design-table rows that simulation found feasible and the fleet limits admit; for row r
its planner p(r), per type t the count n_t(r), variant v_t(r), energy per robot E_t(r), and its
time T(r). O_t: the (n, v), n >= 1, that rows use for type t; B: battery technologies (rho_b
Wh/kg, alpha_b Wh/USD); a_{t,v}, m_{t,v}: actuation cost and mass, s_t, ms_t: sensing; M_{t,v}: m_max.

Variables.

    z_r in {0,1}                row r: planner + fleet + the simulated time and energies
    x_p in {0,1}                planner p
    y_{t,n,v,b} in {0,1}        type t has n robots of variant v carrying technology b, (n,v) in O_t
    y0_t in {0,1}               type t is absent
    s_b in {0,1}                the fleet's technology (same_battery_technology only)
    C_t in [0, Cmax_t]          the battery capacity of each robot of type t, Wh (continuous)
    q_{t,n,v,b} in [0, Cmax_tnv] = C_t * y_{t,n,v,b} (Cmax_tnv: the most any row of that option
                                needs): with the constant n, n*q is the count x capacity product,
                                linearised exactly by capacity_t, product and need below
    u_{r,t,b} in [0,1]          row r's robots of type t carry technology b (only where such a
                                battery can hold E_t(r) within the mass and per-battery limits)

Constraints.

    one_row          sum_r z_r = 1
    planner_p        x_p = sum_{r: p(r) = p} z_r
    absent_t         y0_t = sum_{r: n_t(r) = 0} z_r
    share_{r,t}      sum_b u_{r,t,b} = z_r                        (n_t(r) >= 1)
    tie_{t,n,v,b}    y_{t,n,v,b} = sum_{r: n_t(r) = n, v_t(r) = v} u_{r,t,b}   (so y is one-hot per type)
    capacity_t       C_t = sum_{n,v,b} q_{t,n,v,b}
    product          q_{t,n,v,b} <= Cmax_tnv y_{t,n,v,b}           (one-hot y: q = C_t y exactly)
    need_{t,n,v,b}   q_{t,n,v,b} >= sum_{r: n_t(r)=n, v_t(r)=v} E_t(r) u_{r,t,b}
                                                                  the battery holds what the run needs
    robot_mass       q <= rho_b (M_{t,v} - m_{t,v} - ms_t) y      m <= m_max (battery mass budget)
    battery_wh       q <= max_battery_wh_b y                      per battery, by technology
    battery_kg       q <= rho_b max_battery_kg y                  per battery
    one_tech         sum_b s_b = 1,  y_{t,n,v,b} <= s_b           same_battery_technology
    fleet_mass       sum n (m_{t,v} + ms_t) y + n q / rho_b <= max_fleet_mass_kg
    total_wh         sum n q <= max_total_battery_wh
    robot_types      sum_t (1 - y0_t) <= max_robot_types
    count_<name>     lo <= sum_terms c sum_{(t,n,v) covered} n sum_b y_{t,n,v,b} <= hi
                     (min_robots, stock, linear; a term covers a type, a kind or a type + variant)
    budget_<j>       f_j <= B_j                                   the problem's budgets

Objectives (each a linear expression; a query minimises sum_j w_j f_j):

    f_cost_usd  = sum n (a_{t,v} + s_t) y_{t,n,v,b} + n q_{t,n,v,b} / alpha_b
    f_energy_wh = sum n q_{t,n,v,b}                               installed battery energy
    f_time_s    = sum_r T(r) z_r

u, need and product are the disaggregated (per row and technology) form of "C_t >= E_t(r) and
q = C_t y": with z and y integral u is integral too (u_{r,t,b} <= z_r), so u may be continuous.
The aggregated big-M form (C_t >= sum_r E_t(r) z_r, q >= C_t - Cmax_t (1 - y)) is as exact, but
its LP relaxation mixes a cheap heavy battery with a light one fractionally, so HiGHS branched on
almost every query (~0.6 s each on a 248-row table); in this form, without coupled constraints,
the relaxation is integral for a fixed row (each type's cost is linear in its u), and the
relaxation solved first is usually the MIP's answer (``n_branch_and_bound`` counts the others).

Every side constraint is monotone in C (smaller is never less feasible) and cost and energy grow
with C, so C_t = E_t(r) at an optimum: the row chosen determines energy and time, and the model
chooses the technologies.

Solving: HiGHS through Pyomo's appsi interface (persistent: a query changes only column bounds,
objective weights and one bound; mip_rel_gap = 0), or any solver Pyomo's SolverFactory knows
(``solver="cbc"``, ``"glpk"``, ``"gurobi"``... where installed), re-sent per query. ``write``
saves the model as LP or MPS for other tools (``milpdesign solve --write-model``).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pyomo.environ as pyo

from simulation.optional import MissingBackendError

from milpdesign.model.errors import InputError
from milpdesign.model.objectives import BUDGETS, OBJECTIVES
from milpdesign.model.problem import DesignProblem, limit_exclusions
from milpdesign.model.resources import MASS_TOLERANCE, battery_mass_budget_kg
from milpdesign.model.side_constraints import FLEET_MASS_TOLERANCE, term_members

# Options of the appsi HiGHS run: an exact MIP gap (front points must not be lost), one thread
# per solve (the machine's cores go to other work), quiet.
# Presolve off: HiGHS's MIP presolve took ~0.3 s per query on a 248-row table whose relaxation
# is integral at the root (measured; with it on, branch and bound under max_fleet_mass_kg on Case
# Study I also took 4x longer).
HIGHS_OPTIONS = {"mip_rel_gap": 0.0, "mip_abs_gap": 1e-9, "threads": 1, "random_seed": 0, "presolve": "off"}
# A relaxation's answer counts as integral when every binary is this close to 0 or 1.
INTEGRALITY_TOLERANCE = 1e-9
# The cost bound of a stage-2 query is loosened by this relative amount so that the design it
# comes from stays feasible despite HiGHS's tolerances; answers are re-priced exactly after.
COST_BOUND_SLACK = 1e-9
DEFAULT_SOLVER = "appsi_highs"


class StructuredModel:
    """The Pyomo model of the module docstring for one DesignProblem, re-solved per query.

    Example::

        model = StructuredModel(problem)
        row = model.best_row({"cost_usd": 1.0}, rows=np.arange(len(problem.table)))  # or None
        model.write("cs1.lp")
    """

    def __init__(self, problem: DesignProblem, solver: str = DEFAULT_SOLVER):
        tick = time.perf_counter()
        self.problem = problem
        table = problem.table
        time_s = np.asarray(table["time_s"], dtype=float)
        ok = np.asarray(table["feasible"], dtype=bool) & np.isfinite(time_s)
        for excluded in limit_exclusions(problem).values():
            ok &= ~excluded
        self.rows = np.flatnonzero(ok)  # design-table positions with a z column
        self.model = build_model(problem, self.rows)
        self._ub = np.ones(len(self.rows))
        self.solver_name = solver
        self._opt = _solver(solver)
        self._binaries = [v for v in self.model.component_data_objects(pyo.Var) if v.is_binary()]
        self._changed: list = []  # variables whose bounds moved since the last solve
        self._opt_loaded = False
        self.n_solves = self.n_branch_and_bound = 0
        self.solve_time_s = 0.0
        self.build_time_s = time.perf_counter() - tick

    def write(self, path: Path | str) -> Path:
        """The model as ``.lp`` or ``.mps`` (by suffix), objective: the sum of the three objectives."""
        path = Path(path)
        if path.suffix.lower() not in (".lp", ".mps"):
            raise InputError(path, "--write-model writes .lp or .mps files")
        m = self.model
        for j in OBJECTIVES:
            m.w[j] = 1.0
        self._set_rows(self.rows)
        m.f["cost_usd"].setub(None)
        self._changed.append(m.f["cost_usd"])
        m.write(str(path), io_options={"symbolic_solver_labels": True})
        return path

    def _set_rows(self, rows: np.ndarray) -> None:
        ub = np.zeros(len(self.rows))
        ub[np.searchsorted(self.rows, rows)] = 1.0
        z = self.model.z
        for i in np.flatnonzero(ub != self._ub):
            z[int(i)].setub(float(ub[i]))
            self._changed.append(z[int(i)])
        self._ub = ub

    def best_row(self, weights: dict, rows: np.ndarray, cost_max: float | None = None) -> int | None:
        """The row of the design minimising sum weights[j] f_j among ``rows`` (ascending positions,
        all in ``self.rows``) with f_cost <= cost_max; None when no design exists. One solve."""
        m = self.model
        for j in OBJECTIVES:
            m.w[j] = float(weights.get(j, 0.0))
        self._set_rows(rows)
        cap = None if cost_max is None else cost_max * (1 + COST_BOUND_SLACK) + COST_BOUND_SLACK
        if cap != m.f["cost_usd"].ub:
            m.f["cost_usd"].setub(cap)
            self._changed.append(m.f["cost_usd"])
        tick = time.perf_counter()
        feasible = self._solve()
        self.solve_time_s += time.perf_counter() - tick
        self.n_solves += 1
        if not feasible:
            return None
        z = np.array([pyo.value(m.z[i]) for i in range(len(self.rows))])
        return int(self.rows[int(np.argmax(z))])

    def _solve(self) -> bool:
        from pyomo.contrib.appsi.base import TerminationCondition as Appsi

        m = self.model
        if self.solver_name == DEFAULT_SOLVER:
            if self._opt_loaded:  # persistent: only the bounds that moved, and the weights
                self._opt.update_variables(self._changed)
                self._opt.update_params()
            self._changed = []
            for relaxation in (True, False):
                self._opt.highs_options = {**HIGHS_OPTIONS, "solve_relaxation": relaxation}
                result = self._opt.solve(m)
                self._opt_loaded = True
                condition = result.termination_condition
                if condition in (Appsi.infeasible, Appsi.infeasibleOrUnbounded):
                    return False
                if condition != Appsi.optimal:
                    raise RuntimeError(f"HiGHS (appsi) ended with {condition.name}")
                result.solution_loader.load_vars(self._binaries)  # z, x, y, y0, s: enough to read the row
                if not relaxation or self._integral():
                    return True
                self.n_branch_and_bound += 1
        result = self._opt.solve(m, load_solutions=False)
        condition = result.solver.termination_condition
        if condition == pyo.TerminationCondition.optimal:
            m.solutions.load_from(result)
            return True
        if condition in (pyo.TerminationCondition.infeasible, pyo.TerminationCondition.infeasibleOrUnbounded):
            return False
        raise RuntimeError(f"{self.solver_name} ended with {condition}")

    def _integral(self) -> bool:
        """Every binary of the loaded solution is 0 or 1 (then the relaxation's optimum is the MIP's)."""
        for var in self._binaries:
            value = var.value
            if value is None or min(value, 1.0 - value) > INTEGRALITY_TOLERANCE:
                return False
        return True


def _solver(name: str):
    """The Pyomo solver ``name``: appsi HiGHS (persistent) or a SolverFactory one; a missing solver
    is MissingBackendError naming it."""
    if name == DEFAULT_SOLVER:
        from pyomo.contrib.appsi.solvers.highs import Highs

        opt = Highs()
        if not opt.available():
            raise MissingBackendError(f"solver {name!r}: highspy is not installed (pip install highspy)")
        opt.highs_options = dict(HIGHS_OPTIONS)
        opt.config.load_solution = False
        opt.config.stream_solver = False
        for flag in ("check_for_new_or_removed_constraints", "check_for_new_or_removed_vars",
                     "check_for_new_or_removed_params", "check_for_new_objective", "update_constraints",
                     "update_vars", "update_params", "update_named_expressions", "update_objective"):
            setattr(opt.update_config, flag, False)  # StructuredModel reports what changed itself
        return opt
    opt = pyo.SolverFactory(name)
    if opt is None or not opt.available(exception_flag=False):
        raise MissingBackendError(f"solver {name!r} is not installed for Pyomo (the structured model also runs "
                                  f"on {DEFAULT_SOLVER}, which needs only highspy)")
    return opt


def build_model(problem: DesignProblem, rows: np.ndarray) -> pyo.ConcreteModel:
    """The Pyomo ConcreteModel of the module docstring over the design-table rows ``rows``."""
    table, catalog, cons = problem.table, problem.catalog, problem.constraints
    side = cons.side
    types = tuple(problem.robot_types)
    sub = table.iloc[rows]
    planners = [str(p) for p in sub["planner"]]
    n = {t: np.asarray(sub[f"n_{t}"], dtype=float).astype(int) for t in types}
    variant = {t: sub[f"actuation_{t}"].astype(str).to_numpy() for t in types}
    energy = {t: np.where(n[t] > 0, np.asarray(sub[f"energy_wh_{t}"], dtype=float), 0.0) for t in types}
    time_s = np.asarray(sub["time_s"], dtype=float)
    batteries = catalog.batteries
    options = {t: sorted({(int(k), str(v)) for k, v in zip(n[t], variant[t]) if k > 0}) for t in types}
    cmax = {t: float(energy[t].max(initial=0.0)) for t in types}
    cmax_option = {(t, k, v): float(energy[t][(n[t] == k) & (variant[t] == v)].max()) for t in types
                   for k, v in options[t]}
    keys = [(t, k, v, b) for t in types for k, v in options[t] for b in range(len(batteries))]

    m = pyo.ConcreteModel(name=f"milpdesign co-design ({len(rows)} rows)")
    m.R = pyo.RangeSet(0, len(rows) - 1)
    m.z = pyo.Var(m.R, domain=pyo.Binary)
    m.P = pyo.Set(initialize=sorted(set(planners)))
    m.x = pyo.Var(m.P, domain=pyo.Binary)
    m.T = pyo.Set(initialize=types)
    m.K = pyo.Set(initialize=keys, dimen=4)
    m.y = pyo.Var(m.K, domain=pyo.Binary)
    m.y0 = pyo.Var(m.T, domain=pyo.Binary)
    m.C = pyo.Var(m.T, bounds=lambda _, t: (0.0, cmax[t]))
    m.q = pyo.Var(m.K, bounds=lambda _, t, k, v, b: (0.0, cmax_option[t, k, v]))

    m.one_row = pyo.Constraint(expr=pyo.quicksum(m.z[i] for i in m.R) == 1)
    m.planner = pyo.Constraint(m.P, rule=lambda _, p: m.x[p] == pyo.quicksum(
        m.z[i] for i in m.R if planners[i] == p))
    m.absent = pyo.Constraint(m.T, rule=lambda _, t: m.y0[t] == pyo.quicksum(
        m.z[i] for i in np.flatnonzero(n[t] == 0).tolist()))
    # u_{r,t,b}: only where a technology-b battery can hold E_t(r) under the robot's mass budget
    # and the per-battery limits (the rows below state those limits for q too).
    fits = {}
    for t in types:
        for v in catalog.variants(t):
            a = catalog.actuation_module(t, v)
            budget_kg = battery_mass_budget_kg(catalog, t, v) + MASS_TOLERANCE * a.m_max_kg
            for b, tech in enumerate(batteries):
                ok = (n[t] > 0) & (variant[t] == v) & (energy[t] / tech.rho_wh_per_kg <= budget_kg)
                fits[t, v, b] = ok & side.battery_allows(tech, energy[t])
    shares = [(int(i), t, b) for t in types for v in catalog.variants(t) for b in range(len(batteries))
              for i in np.flatnonzero(fits[t, v, b])]
    m.U = pyo.Set(initialize=shares, dimen=3)
    m.u = pyo.Var(m.U, bounds=(0.0, 1.0))
    by_row: dict = {}
    by_key: dict = {}
    for i, t, b in shares:
        by_row.setdefault((i, t), []).append(b)
        by_key.setdefault((t, int(n[t][i]), str(variant[t][i]), b), []).append(i)
    present = [(int(i), t) for t in types for i in np.flatnonzero(n[t] > 0)]
    m.share = pyo.Constraint(present, rule=lambda _, i, t: pyo.quicksum(
        m.u[i, t, b] for b in by_row.get((i, t), [])) == m.z[i])
    m.tie = pyo.Constraint(m.K, rule=lambda _, t, k, v, b: m.y[t, k, v, b] == pyo.quicksum(
        m.u[i, t, b] for i in by_key.get((t, k, v, b), [])))
    m.capacity = pyo.Constraint(m.T, rule=lambda _, t: m.C[t] == pyo.quicksum(
        m.q[key] for key in keys if key[0] == t))
    m.need = pyo.Constraint(m.K, rule=lambda _, t, k, v, b: m.q[t, k, v, b] >= pyo.quicksum(
        float(energy[t][i]) * m.u[i, t, b] for i in by_key.get((t, k, v, b), [])))
    m.product = pyo.Constraint(m.K, rule=lambda _, t, k, v, b: m.q[t, k, v, b] <= cmax_option[t, k, v] * m.y[
        t, k, v, b])

    def robot_mass(_, t, k, v, b):
        a = catalog.actuation_module(t, v)
        budget_kg = battery_mass_budget_kg(catalog, t, v) + MASS_TOLERANCE * a.m_max_kg
        return m.q[t, k, v, b] <= batteries[b].rho_wh_per_kg * max(budget_kg, 0.0) * m.y[t, k, v, b]

    m.robot_mass = pyo.Constraint(m.K, rule=robot_mass)
    limited = [key for key in keys if batteries[key[3]].technology in side.max_battery_wh]
    m.battery_wh = pyo.Constraint(limited, rule=lambda _, t, k, v, b: m.q[t, k, v, b] <= side.max_battery_wh[
        batteries[b].technology] * m.y[t, k, v, b])
    if side.max_battery_kg is not None:
        m.battery_kg = pyo.Constraint(m.K, rule=lambda _, t, k, v, b: m.q[t, k, v, b] <= batteries[
            b].rho_wh_per_kg * side.max_battery_kg * m.y[t, k, v, b])
    if side.same_battery_technology:
        m.s = pyo.Var(range(len(batteries)), domain=pyo.Binary)
        m.one_tech = pyo.Constraint(expr=pyo.quicksum(m.s[b] for b in range(len(batteries))) == 1)
        m.tech_of = pyo.Constraint(m.K, rule=lambda _, t, k, v, b: m.y[t, k, v, b] <= m.s[b])

    def robot_mass_kg(t, k, v, b):
        a, s = catalog.actuation_module(t, v), catalog.sensing_module(t)
        return k * (a.mass_kg + s.mass_kg) * m.y[t, k, v, b] + k / batteries[b].rho_wh_per_kg * m.q[t, k, v, b]

    if side.max_fleet_mass_kg is not None:
        m.fleet_mass = pyo.Constraint(expr=pyo.quicksum(robot_mass_kg(*key) for key in keys) <= (
            side.max_fleet_mass_kg * (1 + FLEET_MASS_TOLERANCE)))
    if side.max_total_battery_wh is not None:
        m.total_wh = pyo.Constraint(expr=pyo.quicksum(k * m.q[t, k, v, b] for t, k, v, b in keys)
                                    <= side.max_total_battery_wh)
    if side.max_robot_types is not None:
        m.robot_types = pyo.Constraint(expr=pyo.quicksum(1 - m.y0[t] for t in types) <= side.max_robot_types)
    limits = side.count_limits()
    m.L = pyo.Set(initialize=[name for name, _ in limits])

    def count_rule(_, name):
        limit = dict(limits)[name]
        expr = 0
        for term, c in limit.counts:
            for t, only in term_members(catalog, term, types):
                expr += pyo.quicksum(c * k * m.y[t, k, v, b] for (tt, k, v, b) in keys
                                     if tt == t and (only is None or v == only))
        lo, hi = limit.min, limit.max
        return (lo if lo is not None else None, expr, hi if hi is not None else None)

    m.count = pyo.Constraint(m.L, rule=count_rule)

    def cost_term(t, k, v, b):
        a, s = catalog.actuation_module(t, v), catalog.sensing_module(t)
        return k * (a.cost_usd + s.cost_usd) * m.y[t, k, v, b] + k / batteries[b].alpha_wh_per_usd * m.q[t, k, v, b]

    m.f = pyo.Var(OBJECTIVES)
    m.def_cost_usd = pyo.Constraint(expr=m.f["cost_usd"] == pyo.quicksum(cost_term(*key) for key in keys))
    m.def_energy_wh = pyo.Constraint(expr=m.f["energy_wh"] == pyo.quicksum(k * m.q[t, k, v, b]
                                                                           for t, k, v, b in keys))
    m.def_time_s = pyo.Constraint(expr=m.f["time_s"] == pyo.quicksum(float(time_s[i]) * m.z[i] for i in m.R))
    for j, name in BUDGETS.items():
        budget = getattr(cons, name)
        if budget is not None:
            setattr(m, f"budget_{j}", pyo.Constraint(expr=m.f[j] <= float(budget)))
    m.w = pyo.Param(OBJECTIVES, mutable=True, initialize=0.0)
    m.objective = pyo.Objective(expr=pyo.quicksum(m.w[j] * m.f[j] for j in OBJECTIVES), sense=pyo.minimize)
    return m


def write_model(problem: DesignProblem, path: Path | str) -> Path:
    """Write the structured model of ``problem`` to ``path`` (.lp or .mps)."""
    return StructuredModel(problem).write(path)

