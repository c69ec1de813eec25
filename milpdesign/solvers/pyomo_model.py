"""The structured co-design MILP in Pyomo: module variables, every side constraint, three objectives.

This is the design card's formulation (paper "Task-Driven Co-Design of Heterogeneous Multi-Robot
Systems", Sections 4-6): the fleet is chosen module by module, so constraints that couple robot
types (model.side_constraints: one battery technology, total fleet mass) are linear constraints
on its variables. It is the declared, extensible model of the problem (a new side constraint is
a Param and a rule here) and the cross-check of the fast paths: the row model
(solvers.milp_model) prices each row in closed form and is exact only while every constraint is
row-separable; under coupled constraints a row's exact price is its least-cost battery
assignment (row_design.exact_row_objectives), which the tests compare with this model.

Sets (Pyomo name: symbol, what it ranges over)

    ROWS                r         design-table rows that simulation found feasible and the fleet
                                  limits admit (model row i is table row StructuredModel.rows[i])
    PLANNERS            p         the planners of those rows
    ROBOT_TYPES         t         the problem's robot types
    TECHNOLOGIES        b         the catalog's battery technologies (by name)
    VARIANTS            (t, v)    every catalog actuation variant v of type t
    OPTIONS             (t,n,v,b) O_t x B: n >= 1 robots of variant v (a pair some row uses) with technology b
    SHARES              (r, t, b) where a technology-b battery can hold E_t(r) within the robot's
                                  mass budget and the per-battery limits
    PRESENT             (r, t)    n_t(r) >= 1
    OBJECTIVES          j         cost_usd, energy_wh, time_s
    COUNT_LIMITS                  min_robots.<term>, stock.<term>, linear[<i>]
    ROWS_OF_PLANNER[p], ROWS_WITHOUT[t], TECHNOLOGIES_OF[r,t], ROWS_OF_OPTION[t,n,v,b]: the index
    sets the sums below run over (p(r) = p; n_t(r) = 0; the b of (r,t,b) in SHARES; the r of
    (r,t,b) in SHARES with n_t(r) = n, v_t(r) = v)

Parameters

    row_time_s[r]                 T(r), s
    row_energy_wh[r,t]            E_t(r), Wh per robot (0 where the type is absent)
    rho_wh_per_kg[b]              rho_b;  alpha_wh_per_usd[b]: alpha_b
    module_cost_usd[t,v]          a_{t,v} + s_t (actuation + sensing);  module_mass_kg[t,v]: m_{t,v} + ms_t
    battery_mass_budget_kg[t,v]   M_{t,v} = m_max - m_{t,v} - ms_t (with resources.MASS_TOLERANCE)
    type_capacity_max_wh[t]       Cmax_t = max_r E_t(r);  option_capacity_max_wh[t,n,v,b]: Cmax_tnv,
                                  the most any row of that option needs
    max_battery_wh[b], max_battery_kg, max_fleet_mass_kg, max_total_battery_wh, max_robot_types,
    count_coefficient[c,t,v], count_min[c], count_max[c], budget[j]
                                  the side constraints and budgets (None: not set, the rule skips)
    weight[j]                     w_j, mutable: set per query

Variables

    pick_row[r]            z_r in {0,1}       row r: planner + fleet + the simulated time and energies
    pick_planner[p]        x_p in {0,1}       planner p
    pick_option[t,n,v,b]   y_{t,n,v,b} {0,1}  type t has n robots of variant v carrying technology b
    type_absent[t]         y0_t in {0,1}      type t is absent
    capacity_wh[t]         C_t in [0, Cmax_t] the battery capacity of each robot of type t, Wh
    option_capacity_wh     q_{t,n,v,b} in [0, Cmax_tnv] = C_t y_{t,n,v,b}: with the constant n, n q
      [t,n,v,b]                               is the count x capacity product, linearised exactly
    row_share[r,t,b]       u_{r,t,b} in [0,1] row r's robots of type t carry technology b
    fleet_technology[b]    s_b in {0,1}       the fleet's technology (same_battery_technology only)
    objective_value[j]     f_j                the objectives

Constraints (rule functions ``<name>_rule``)

    one_row                   sum_r z_r = 1
    planner_of_row[p]         x_p = sum_{r: p(r) = p} z_r
    absent_type[t]            y0_t = sum_{r: n_t(r) = 0} z_r
    row_technology_share[r,t] sum_b u_{r,t,b} = z_r                                   (n_t(r) >= 1)
    option_of_rows[t,n,v,b]   y_{t,n,v,b} = sum_{r: n_t(r)=n, v_t(r)=v} u_{r,t,b}   (y one-hot per type)
    type_capacity[t]          C_t = sum_{n,v,b} q_{t,n,v,b}
    battery_holds_row_energy  q_{t,n,v,b} >= sum_{r: n_t(r)=n, v_t(r)=v} E_t(r) u_{r,t,b}
    capacity_only_if_chosen   q_{t,n,v,b} <= Cmax_tnv y_{t,n,v,b}      (one-hot y: q = C_t y exactly)
    robot_mass                q <= rho_b max(M_{t,v}, 0) y             m <= m_max (battery mass budget)
    battery_wh_limit          q <= max_battery_wh_b y                  per battery, by technology
    battery_kg_limit          q <= rho_b max_battery_kg y              per battery
    one_technology            sum_b s_b = 1                            same_battery_technology
    option_technology         y_{t,n,v,b} <= s_b                       same_battery_technology
    fleet_mass                sum n (m_{t,v} + ms_t) y + n q / rho_b <= max_fleet_mass_kg (1 + FLEET_MASS_TOLERANCE)
    total_battery_wh          sum n q <= max_total_battery_wh
    robot_type_count          sum_t (1 - y0_t) <= max_robot_types
    count_limit[c]            lo_c <= sum count_coefficient[c,t,v] n y_{t,n,v,b} <= hi_c
                              (min_robots, stock, linear; a term covers a type, a kind or a type + variant)
    objective_definition[j]   f_cost_usd  = sum n (a_{t,v} + s_t) y_{t,n,v,b} + n q_{t,n,v,b} / alpha_b
                              f_energy_wh = sum n q_{t,n,v,b}          installed battery energy
                              f_time_s    = sum_r T(r) z_r
    budget_limit[j]           f_j <= B_j                               the problem's budgets
    objective                 minimise sum_j w_j f_j

row_share, battery_holds_row_energy and capacity_only_if_chosen are the disaggregated (per row
and technology) form of "C_t >= E_t(r) and q = C_t y": with z and y integral u is integral too
(u_{r,t,b} <= z_r), so u may be continuous. The aggregated big-M form (C_t >= sum_r E_t(r) z_r,
q >= C_t - Cmax_t (1 - y)) is as exact, but its LP relaxation mixes a cheap heavy battery with a
light one fractionally, so HiGHS branched on almost every query; in this form, without coupled
constraints, the relaxation is integral for a fixed row (each type's cost is linear in its u),
and the relaxation solved first is usually the MIP's answer (``n_branch_and_bound`` counts the
others).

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
from dataclasses import dataclass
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
# Presolve off: the relaxation is usually integral at the root, and HiGHS's MIP presolve cost
# more than the solve on every query of the case studies (branch and bound under
# max_fleet_mass_kg too).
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
            m.weight[j] = 1.0
        self._set_rows(self.rows)
        m.objective_value["cost_usd"].setub(None)
        self._changed.append(m.objective_value["cost_usd"])
        m.write(str(path), io_options={"symbolic_solver_labels": True})
        return path

    def _set_rows(self, rows: np.ndarray) -> None:
        ub = np.zeros(len(self.rows))
        ub[np.searchsorted(self.rows, rows)] = 1.0
        z = self.model.pick_row
        for i in np.flatnonzero(ub != self._ub):
            z[int(i)].setub(float(ub[i]))
            self._changed.append(z[int(i)])
        self._ub = ub

    def best_row(self, weights: dict, rows: np.ndarray, cost_max: float | None = None) -> int | None:
        """The row of the design minimising sum weights[j] f_j among ``rows`` (ascending positions,
        all in ``self.rows``) with f_cost <= cost_max; None when no design exists. One solve."""
        m = self.model
        for j in OBJECTIVES:
            m.weight[j] = float(weights.get(j, 0.0))
        self._set_rows(rows)
        cost = m.objective_value["cost_usd"]
        cap = None if cost_max is None else cost_max * (1 + COST_BOUND_SLACK) + COST_BOUND_SLACK
        if cap != cost.ub:
            cost.setub(cap)
            self._changed.append(cost)
        tick = time.perf_counter()
        feasible = self._solve()
        self.solve_time_s += time.perf_counter() - tick
        self.n_solves += 1
        if not feasible:
            return None
        z = np.array([pyo.value(m.pick_row[i]) for i in range(len(self.rows))])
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
                result.solution_loader.load_vars(self._binaries)  # every binary: enough to read the row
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
    """The Pyomo ConcreteModel of the module docstring over the design-table rows ``rows``.

    Model row i (the set ROWS) is design-table row ``rows[i]``. Components are declared variables
    first, then constraints, each in the order of the module docstring: that order is the column
    and row order HiGHS receives. Size: O(R * types * technologies) columns and nonzeros.
    """
    data = _model_data(problem, rows)
    m = pyo.ConcreteModel(name=f"milpdesign co-design ({len(rows)} rows)")

    # -- sets -----------------------------------------------------------------------------------
    m.ROWS = pyo.RangeSet(0, len(rows) - 1)
    m.PLANNERS = pyo.Set(initialize=sorted(set(data.planners)))
    m.ROBOT_TYPES = pyo.Set(initialize=data.types)
    m.TECHNOLOGIES = pyo.Set(initialize=[b.technology for b in data.batteries])
    m.VARIANTS = pyo.Set(initialize=[(t, v) for t in data.types for v in problem.catalog.variants(t)], dimen=2)
    m.OPTIONS = pyo.Set(initialize=data.options, dimen=4)
    m.SHARES = pyo.Set(initialize=data.shares, dimen=3)
    m.PRESENT = pyo.Set(initialize=data.present, dimen=2)
    m.OBJECTIVES = pyo.Set(initialize=OBJECTIVES)
    m.COUNT_LIMITS = pyo.Set(initialize=list(data.count_limits))
    m.ROWS_OF_PLANNER = pyo.Set(m.PLANNERS, initialize=lambda _, p: [
        i for i, planner in enumerate(data.planners) if planner == p])
    m.ROWS_WITHOUT = pyo.Set(m.ROBOT_TYPES, initialize=lambda _, t: np.flatnonzero(data.n[t] == 0).tolist())
    m.TECHNOLOGIES_OF = pyo.Set(m.PRESENT, initialize=lambda _, i, t: data.technologies_of.get((i, t), []))
    m.ROWS_OF_OPTION = pyo.Set(m.OPTIONS, initialize=lambda _, *key: data.rows_of_option.get(key, []))

    # -- parameters -----------------------------------------------------------------------------
    catalog, side, cons = problem.catalog, problem.constraints.side, problem.constraints
    m.row_time_s = pyo.Param(m.ROWS, initialize=lambda _, i: float(data.time_s[i]))
    m.row_energy_wh = pyo.Param(m.ROWS, m.ROBOT_TYPES, initialize=lambda _, i, t: float(data.energy[t][i]))
    m.rho_wh_per_kg = pyo.Param(m.TECHNOLOGIES, initialize={b.technology: b.rho_wh_per_kg for b in data.batteries})
    m.alpha_wh_per_usd = pyo.Param(m.TECHNOLOGIES, initialize={
        b.technology: b.alpha_wh_per_usd for b in data.batteries})
    m.module_cost_usd = pyo.Param(m.VARIANTS, initialize=lambda _, t, v: (
        catalog.actuation_module(t, v).cost_usd + catalog.sensing_module(t).cost_usd))
    m.module_mass_kg = pyo.Param(m.VARIANTS, initialize=lambda _, t, v: (
        catalog.actuation_module(t, v).mass_kg + catalog.sensing_module(t).mass_kg))
    m.battery_mass_budget_kg = pyo.Param(m.VARIANTS, initialize=lambda _, t, v: _battery_budget_kg(catalog, t, v))
    m.type_capacity_max_wh = pyo.Param(m.ROBOT_TYPES, initialize=lambda _, t: float(data.energy[t].max(initial=0.0)))
    m.option_capacity_max_wh = pyo.Param(m.OPTIONS, initialize=lambda _, t, n, v, b: data.capacity_max_wh[t, n, v])
    # Side constraints and budgets; None: not set (its constraint is skipped).
    m.max_battery_wh = pyo.Param(m.TECHNOLOGIES, within=pyo.Any, initialize=lambda _, b: side.max_battery_wh.get(b))
    m.max_battery_kg = pyo.Param(within=pyo.Any, initialize=side.max_battery_kg)
    m.max_fleet_mass_kg = pyo.Param(within=pyo.Any, initialize=side.max_fleet_mass_kg)
    m.max_total_battery_wh = pyo.Param(within=pyo.Any, initialize=side.max_total_battery_wh)
    m.max_robot_types = pyo.Param(within=pyo.Any, initialize=side.max_robot_types)
    m.count_coefficient = pyo.Param(m.COUNT_LIMITS, m.VARIANTS, initialize=data.count_coefficients, default=0.0)
    m.count_min = pyo.Param(m.COUNT_LIMITS, within=pyo.Any, initialize=lambda _, c: data.count_limits[c].min)
    m.count_max = pyo.Param(m.COUNT_LIMITS, within=pyo.Any, initialize=lambda _, c: data.count_limits[c].max)
    m.budget = pyo.Param(m.OBJECTIVES, within=pyo.Any, initialize=lambda _, j: getattr(cons, BUDGETS[j]))
    m.weight = pyo.Param(m.OBJECTIVES, mutable=True, initialize=0.0)  # set per query

    # -- variables ------------------------------------------------------------------------------
    m.pick_row = pyo.Var(m.ROWS, domain=pyo.Binary)
    m.pick_planner = pyo.Var(m.PLANNERS, domain=pyo.Binary)
    m.pick_option = pyo.Var(m.OPTIONS, domain=pyo.Binary)
    m.type_absent = pyo.Var(m.ROBOT_TYPES, domain=pyo.Binary)
    m.capacity_wh = pyo.Var(m.ROBOT_TYPES, bounds=lambda m, t: (0.0, m.type_capacity_max_wh[t]))
    m.option_capacity_wh = pyo.Var(m.OPTIONS, bounds=lambda m, *key: (0.0, m.option_capacity_max_wh[key]))
    m.row_share = pyo.Var(m.SHARES, bounds=(0.0, 1.0))
    if side.same_battery_technology:
        m.fleet_technology = pyo.Var(m.TECHNOLOGIES, domain=pyo.Binary)
    m.objective_value = pyo.Var(m.OBJECTIVES)

    # -- constraints ----------------------------------------------------------------------------
    m.one_row = pyo.Constraint(rule=one_row_rule)
    m.planner_of_row = pyo.Constraint(m.PLANNERS, rule=planner_of_row_rule)
    m.absent_type = pyo.Constraint(m.ROBOT_TYPES, rule=absent_type_rule)
    m.row_technology_share = pyo.Constraint(m.PRESENT, rule=row_technology_share_rule)
    m.option_of_rows = pyo.Constraint(m.OPTIONS, rule=option_of_rows_rule)
    m.type_capacity = pyo.Constraint(m.ROBOT_TYPES, rule=type_capacity_rule)
    m.battery_holds_row_energy = pyo.Constraint(m.OPTIONS, rule=battery_holds_row_energy_rule)
    m.capacity_only_if_chosen = pyo.Constraint(m.OPTIONS, rule=capacity_only_if_chosen_rule)
    m.robot_mass = pyo.Constraint(m.OPTIONS, rule=robot_mass_rule)
    m.battery_wh_limit = pyo.Constraint(m.OPTIONS, rule=battery_wh_limit_rule)
    m.battery_kg_limit = pyo.Constraint(m.OPTIONS, rule=battery_kg_limit_rule)
    if side.same_battery_technology:
        m.one_technology = pyo.Constraint(rule=one_technology_rule)
        m.option_technology = pyo.Constraint(m.OPTIONS, rule=option_technology_rule)
    m.fleet_mass = pyo.Constraint(rule=fleet_mass_rule)
    m.total_battery_wh = pyo.Constraint(rule=total_battery_wh_rule)
    m.robot_type_count = pyo.Constraint(rule=robot_type_count_rule)
    m.count_limit = pyo.Constraint(m.COUNT_LIMITS, rule=count_limit_rule)
    m.objective_definition = pyo.Constraint(m.OBJECTIVES, rule=objective_definition_rule)
    m.budget_limit = pyo.Constraint(m.OBJECTIVES, rule=budget_limit_rule)
    m.objective = pyo.Objective(rule=weighted_objectives_rule, sense=pyo.minimize)
    return m


@dataclass(frozen=True)
class _Data:
    """What the model's sets and parameters are built from (model row i is table row rows[i])."""

    types: tuple
    batteries: tuple
    planners: list  # per model row
    n: dict  # type -> robots per model row
    energy: dict  # type -> E_t(r) per model row, 0 where the type is absent
    time_s: np.ndarray
    options: list  # (t, n, v, b) in the order of the columns
    capacity_max_wh: dict  # (t, n, v) -> the most any row of that option needs
    shares: list  # (i, t, b) where a technology-b battery can hold E_t(i) within every per-robot limit
    present: list  # (i, t) with n_t(i) >= 1
    technologies_of: dict  # (i, t) -> the b of its shares
    rows_of_option: dict  # (t, n, v, b) -> the i of its shares
    count_limits: dict  # name -> LinearCounts
    count_coefficients: dict  # (name, t, v) -> coefficient of a robot of type t, variant v


def _model_data(problem: DesignProblem, rows: np.ndarray) -> _Data:
    table, catalog, side = problem.table, problem.catalog, problem.constraints.side
    types = tuple(problem.robot_types)
    sub = table.iloc[rows]
    n = {t: np.asarray(sub[f"n_{t}"], dtype=float).astype(int) for t in types}
    variant = {t: sub[f"actuation_{t}"].astype(str).to_numpy() for t in types}
    energy = {t: np.where(n[t] > 0, np.asarray(sub[f"energy_wh_{t}"], dtype=float), 0.0) for t in types}
    batteries = catalog.batteries
    used = {t: sorted({(int(k), str(v)) for k, v in zip(n[t], variant[t]) if k > 0}) for t in types}
    capacity_max = {(t, k, v): float(energy[t][(n[t] == k) & (variant[t] == v)].max()) for t in types
                    for k, v in used[t]}
    options = [(t, k, v, b.technology) for t in types for k, v in used[t] for b in batteries]
    # A row's type may carry technology b only where such a battery holds E_t(r) under the
    # robot's mass budget and the per-battery limits (the constraints state those limits for q too).
    shares = []
    for t in types:
        for v in catalog.variants(t):
            budget_kg = _battery_budget_kg(catalog, t, v)
            for b in batteries:
                fits = (n[t] > 0) & (variant[t] == v) & (energy[t] / b.rho_wh_per_kg <= budget_kg)
                shares += [(int(i), t, b.technology) for i in np.flatnonzero(fits & side.battery_allows(b, energy[t]))]
    technologies_of: dict = {}
    rows_of_option: dict = {}
    for i, t, b in shares:
        technologies_of.setdefault((i, t), []).append(b)
        rows_of_option.setdefault((t, int(n[t][i]), str(variant[t][i]), b), []).append(i)
    limits = dict(side.count_limits())
    coefficients: dict = {}
    for name, limit in limits.items():
        for term, c in limit.counts:
            for t, only in term_members(catalog, term, types):
                for v in catalog.variants(t) if only is None else (only,):
                    coefficients[name, t, v] = coefficients.get((name, t, v), 0.0) + c
    return _Data(types, batteries, [str(p) for p in sub["planner"]], n, energy,
                 np.asarray(sub["time_s"], dtype=float), options, capacity_max, shares,
                 [(int(i), t) for t in types for i in np.flatnonzero(n[t] > 0)], technologies_of, rows_of_option,
                 limits, coefficients)


def _battery_budget_kg(catalog, t: str, v: str) -> float:
    """M_{t,v}: the battery mass a robot of type t, variant v may carry (with resources' tolerance)."""
    return battery_mass_budget_kg(catalog, t, v) + MASS_TOLERANCE * catalog.actuation_module(t, v).m_max_kg


# -- rules (one per constraint of the module docstring) ---------------------------------------------
def one_row_rule(m):
    return pyo.quicksum(m.pick_row[i] for i in m.ROWS) == 1


def planner_of_row_rule(m, p):
    return m.pick_planner[p] == pyo.quicksum(m.pick_row[i] for i in m.ROWS_OF_PLANNER[p])


def absent_type_rule(m, t):
    return m.type_absent[t] == pyo.quicksum(m.pick_row[i] for i in m.ROWS_WITHOUT[t])


def row_technology_share_rule(m, i, t):
    return pyo.quicksum(m.row_share[i, t, b] for b in m.TECHNOLOGIES_OF[i, t]) == m.pick_row[i]


def option_of_rows_rule(m, t, n, v, b):
    return m.pick_option[t, n, v, b] == pyo.quicksum(m.row_share[i, t, b] for i in m.ROWS_OF_OPTION[t, n, v, b])


def type_capacity_rule(m, t):
    return m.capacity_wh[t] == pyo.quicksum(m.option_capacity_wh[key] for key in m.OPTIONS if key[0] == t)


def battery_holds_row_energy_rule(m, t, n, v, b):
    return m.option_capacity_wh[t, n, v, b] >= pyo.quicksum(
        m.row_energy_wh[i, t] * m.row_share[i, t, b] for i in m.ROWS_OF_OPTION[t, n, v, b])


def capacity_only_if_chosen_rule(m, *key):
    return m.option_capacity_wh[key] <= m.option_capacity_max_wh[key] * m.pick_option[key]


def robot_mass_rule(m, t, n, v, b):
    mass_wh = m.rho_wh_per_kg[b] * max(m.battery_mass_budget_kg[t, v], 0.0)
    return m.option_capacity_wh[t, n, v, b] <= mass_wh * m.pick_option[t, n, v, b]


def battery_wh_limit_rule(m, *key):
    limit_wh = m.max_battery_wh[key[3]]
    if limit_wh is None:
        return pyo.Constraint.Skip
    return m.option_capacity_wh[key] <= limit_wh * m.pick_option[key]


def battery_kg_limit_rule(m, *key):
    if m.max_battery_kg.value is None:
        return pyo.Constraint.Skip
    return m.option_capacity_wh[key] <= m.rho_wh_per_kg[key[3]] * m.max_battery_kg.value * m.pick_option[key]


def one_technology_rule(m):
    return pyo.quicksum(m.fleet_technology[b] for b in m.TECHNOLOGIES) == 1


def option_technology_rule(m, t, n, v, b):
    return m.pick_option[t, n, v, b] <= m.fleet_technology[b]


def fleet_mass_rule(m):
    if m.max_fleet_mass_kg.value is None:
        return pyo.Constraint.Skip
    return pyo.quicksum(n * m.module_mass_kg[t, v] * m.pick_option[t, n, v, b]
                        + n / m.rho_wh_per_kg[b] * m.option_capacity_wh[t, n, v, b]
                        for t, n, v, b in m.OPTIONS) <= m.max_fleet_mass_kg.value * (1 + FLEET_MASS_TOLERANCE)


def total_battery_wh_rule(m):
    if m.max_total_battery_wh.value is None:
        return pyo.Constraint.Skip
    return _energy_wh(m) <= m.max_total_battery_wh.value


def robot_type_count_rule(m):
    if m.max_robot_types.value is None:
        return pyo.Constraint.Skip
    return pyo.quicksum(1 - m.type_absent[t] for t in m.ROBOT_TYPES) <= m.max_robot_types.value


def count_limit_rule(m, name):
    terms = [(m.count_coefficient[name, t, v] * n, m.pick_option[t, n, v, b]) for t, n, v, b in m.OPTIONS
             if m.count_coefficient[name, t, v] != 0.0]
    if not terms:  # it covers no robot of these rows: the row filters (limit_exclusions) carry it
        return pyo.Constraint.Skip
    return (m.count_min[name], pyo.quicksum(c * y for c, y in terms), m.count_max[name])


def _cost_usd(m):
    return pyo.quicksum(n * m.module_cost_usd[t, v] * m.pick_option[t, n, v, b]
                        + n / m.alpha_wh_per_usd[b] * m.option_capacity_wh[t, n, v, b] for t, n, v, b in m.OPTIONS)


def _energy_wh(m):
    return pyo.quicksum(n * m.option_capacity_wh[t, n, v, b] for t, n, v, b in m.OPTIONS)


def _time_s(m):
    return pyo.quicksum(m.row_time_s[i] * m.pick_row[i] for i in m.ROWS)


OBJECTIVE_EXPRESSIONS = {"cost_usd": _cost_usd, "energy_wh": _energy_wh, "time_s": _time_s}


def objective_definition_rule(m, j):
    return m.objective_value[j] == OBJECTIVE_EXPRESSIONS[j](m)


def budget_limit_rule(m, j):
    if m.budget[j] is None:
        return pyo.Constraint.Skip
    return m.objective_value[j] <= float(m.budget[j])


def weighted_objectives_rule(m):
    return pyo.quicksum(m.weight[j] * m.objective_value[j] for j in m.OBJECTIVES)


def write_model(problem: DesignProblem, path: Path | str) -> Path:
    """Write the structured model of ``problem`` to ``path`` (.lp or .mps)."""
    return StructuredModel(problem).write(path)

