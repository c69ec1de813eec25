"""The co-design MILP over design-table rows, built once in HiGHS and re-solved with new bounds.

Math (rows r of the design table; v_{r,j} the exact value of objective j at row r's design):

    z_r in {0,1}     row r (planner + fleet, batteries in closed form) is chosen
    one_row          sum_r z_r = 1
    def_<j>          f_j = sum_r v_{r,j} z_r              j in cost_usd, energy_wh, time_s
    limit_<name>     sum_{r excluded by the limit} z_r = 0  one per fleet limit set (problem.limit_exclusions)
    budget_<j>       f_j <= B_j                            the problem's budgets
    epsilon bounds   f_j <= eps_j                          column bounds of f, set per query
    minimise         sum_j w_j f_j                         weights set per query

v_{r,j} are data (row_design.row_objectives, bit-identical to row_design.row_point): for a fixed
row every discrete choice is fixed except the batteries, and C_t = E_t with the least-cost
mass-feasible technology (resources.design_robot) is optimal for every objective at once (cost
grows with C, energy is n C, time does not depend on it). R binaries, 3 continuous variables,
4 + (limits) + (budgets) rows, about 3R nonzeros.

Where this deviates from the design card's formulation (per type a one-hot over count x
variant x technology with a continuous capacity and the count x capacity products linearised):
those R + 2K binaries and K capacities are eliminated by the closed form above, which keeps the
model exact. With them, the LP relaxation mixed batteries fractionally and HiGHS branched on
almost every query.

Each query (minimise sum w_j f_j subject to f_j <= b_j inclusive and f_j < u_j strict) is
presolved exactly before HiGHS sees it ("fixing out"): a row whose exact values break a bound,
or that no design, fleet limit or budget admits, gets column upper bound 0 (highspy
changeColsBounds on the columns whose bound moved; nothing is rebuilt). A strict bound becomes
the closed bound eps_j = the largest value of f_j below u_j among the rows left, so the epsilon
of the epsilon-constraint is exact per query (no design lost to a too-large epsilon, none let in
by a solver tolerance). A query that leaves no row is infeasible, and one that leaves a single
row is solved by it (one_row fixes its z to 1), without a HiGHS run (``n_empty``,
``n_singletons``): most stage-2 queries of a sweep are of that kind.

Solving. Every bound is then implied for every row left, so the feasible set of the relaxation
is the simplex over those rows and each of its vertices is one row: the relaxation is integral.
HiGHS therefore solves it first (option solve_relaxation, dual simplex hot-started from the
previous query's basis: the incumbent basis warm-starts the next solve) and the vertex it
returns is the MILP optimum; only if that answer were not integral would HiGHS's branch and
bound run, warm-started from the query's incumbent row (``start``, setSolution; counted in
``n_branch_and_bound``, 0 on every table tried). Skipping the MIP machinery matters: HiGHS's MIP
setup is paid on every run even when the root LP is integral (its cost: docs/performance.md).
The answer is finally certified in exact float arithmetic against every row left (O(R) numpy):
if some row has a strictly smaller weighted objective (possible only within solver tolerances),
the query is re-solved over those rows (counted in ``n_retries``). Bounds and optimality are
therefore exact; HiGHS chooses the row.

Model size. The model starts with a column per design-table row; ``focus(rows)`` rebuilds it
over fewer rows when the caller knows the others cannot meet any coming query (the sweep: rows
outside the search region), because a HiGHS run costs O(columns) even when columns are fixed at
0 (its cost per column: docs/performance.md). A query that needs a dropped row reloads the full
model first, so focusing never changes an answer.

Fixing a battery technology for one query (``minimize(fix={"battery_<t>": ...})``) swaps in the
per-row values with that technology imposed (the model is reloaded with them) and restores them
after.

Side constraints (model.side_constraints): the row-separable ones are folded into the rows
(per-battery limits into row_objectives' battery choice, count limits into limit_exclusions);
the coupled ones make the closed form inexact, so this model refuses them (epsilon_sweep then
runs on solvers.pyomo_model).

Model magnitudes: HiGHS treats |coefficients| >= 1e15 as infinite, so a catalog value that
makes a design's cost reach that (e.g. cost_usd = 1e308) is refused as an InputError naming it.
"""
from __future__ import annotations

import math
import os
import sys
import time

import highspy
import numpy as np

from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.front import FrontPoint
from milpdesign.model.objectives import BUDGETS, OBJECTIVES, check_objective_names
from milpdesign.model.problem import DesignProblem, limit_exclusions
from milpdesign.solvers.row_design import RowObjectives, candidate_mask, row_objectives, row_point

# Simplex (a vertex, hence one row, is what makes the relaxation's answer integral); presolve off
# (each query is presolved exactly by fixing columns out); mip_rel_gap = 0 for the branch and
# bound fallback (the default 1e-4 would lose front points; its answer is certified anyway).
HIGHS_OPTIONS = {"solver": "simplex", "presolve": "off", "mip_rel_gap": 0.0, "mip_abs_gap": 1e-7,
                 "random_seed": 0, "output_flag": False}
# A relaxation's answer counts as integral when every z is this close to 0 or 1.
INTEGRALITY_TOLERANCE = 1e-9
# HiGHS's large_matrix_value: coefficients at or above it are read as infinite.
MAX_COEFFICIENT = 1e15


class DesignMILP:
    """The MILP of one DesignProblem (module docstring), built once and re-solved per query.

    Example::

        milp = DesignMILP(problem)
        p = milp.minimize("cost_usd", bounds={"time_s": 300.0})   # cheapest design with time <= 300 s
        p.fleet_label, p.cost_usd                                  # None when no design qualifies

    Complexity: building is O(R * types * batteries); a query is O(R) numpy work (O(len(among))
    with ``among``) plus at most one HiGHS run of an integral relaxation, O(columns).
    """

    def __init__(self, problem: DesignProblem, threads: int = 1):
        if problem.constraints.side.coupled:
            raise ValueError(f"the row model is not exact under {', '.join(problem.constraints.side.coupled)}: "
                             "use the structured model (solvers.pyomo_model)")
        tick = time.perf_counter()
        self.problem = problem
        self._threads = threads
        self._exclusions = limit_exclusions(problem)
        self._use_rows(row_objectives(problem), None)
        self._check_magnitudes()
        self._load(np.arange(len(problem.table)))
        self.build_time_s = time.perf_counter() - tick
        self.n_solves = self.n_retries = self.n_empty = self.n_singletons = self.n_branch_and_bound = 0
        self.n_loads = 1
        self.solve_time_s = 0.0

    def _use_rows(self, rows: RowObjectives, batteries: dict | None) -> None:
        """Take ``rows`` (row_objectives, ``batteries`` imposed or None) as the queries' data."""
        self.rows, self._batteries = rows, batteries
        self.admitted = candidate_mask(self.problem, rows)
        self._admitted_rows = np.flatnonzero(self.admitted)
        self.values = rows.matrix()  # R x OBJECTIVES, exact (row_design.row_objectives)
        self._by_objective = {j: np.ascontiguousarray(self.values[:, i]) for i, j in enumerate(OBJECTIVES)}

    def _load(self, columns: np.ndarray) -> None:
        """(Re)build the HiGHS model with z columns for the rows ``columns`` (ascending)."""
        self.highs, self.row_index = build_model(self.problem, self.rows, self._exclusions, columns, self._threads)
        self._col_row = columns  # z column -> design-table row
        self._in_model = np.zeros(len(self.problem.table), dtype=bool)
        self._in_model[columns] = True
        self._z_upper = self.rows.designed[columns].astype(float)  # the z column bounds HiGHS holds
        self._f = np.arange(len(columns), len(columns) + len(OBJECTIVES), dtype=np.int32)

    def focus(self, rows: np.ndarray) -> None:
        """Keep only the columns of ``rows`` (ascending positions): the caller knows no query needs
        the others for a while (epsilon_sweep: rows outside the search region). A query that
        needs a dropped row reloads the full model first, so answers never change."""
        self._load(rows[self._in_model[rows]])
        self.n_loads += 1

    @property
    def n_columns(self) -> int:
        """z columns in the HiGHS model now (R, or fewer after focus)."""
        return len(self._col_row)

    # -- queries ---------------------------------------------------------------------------------
    def solve_row(self, weights: dict[str, float], upper: dict[str, float] | None = None,
                  strict: dict[str, float] | None = None, exclude=None, start: int | None = None,
                  among: np.ndarray | None = None) -> int | None:
        """Minimise sum weights[j] f_j s.t. f_j <= upper[j] and f_j < strict[j]; the row or None.

        Exact (module docstring). ``exclude`` (bool mask over rows) bars rows for this query;
        ``start`` is an incumbent row to warm-start from (ignored if it is not feasible);
        ``among`` (ascending admitted row positions) promises that no other row can meet the
        bounds, so the presolve only looks at those (epsilon_sweep: the search region). Raises
        RuntimeError when HiGHS ends without a proof either way.
        """
        upper, strict = upper or {}, strict or {}
        check_objective_names(list(weights) + list(upper) + list(strict))
        rows = self._admitted_rows if among is None else among
        keep = np.ones(len(rows), dtype=bool) if exclude is None else ~exclude[rows]
        for j, b in upper.items():
            keep &= self._by_objective[j][rows] <= b
        for j, u in strict.items():
            keep &= self._by_objective[j][rows] < u
        left = rows[keep]
        column = {j: i for i, j in enumerate(OBJECTIVES)}
        w = np.array([float(weights.get(j, 0.0)) for j in OBJECTIVES])
        while True:
            if len(left) == 0:
                self.n_empty += 1
                return None
            if len(left) == 1:  # one_row then fixes z = 1 for the only row left: decided by presolve
                self.n_singletons += 1
                return int(left[0])
            if not self._in_model[left].all():
                self._load(np.arange(len(self.problem.table)))
                self.n_loads += 1
            f_upper = np.full(len(OBJECTIVES), math.inf)
            for j, b in upper.items():
                f_upper[column[j]] = b
            for j in strict:  # the exact epsilon: the largest value left below the strict bound
                f_upper[column[j]] = min(f_upper[column[j]], float(self._by_objective[j][left].max()))
            row = self._run(left, f_upper, w, start)
            # Certificate: no row left is strictly better than the answer, in exact arithmetic
            # (one vector of sums, so the answer is compared with its own sum bit for bit; each
            # retry drops at least the answer, so the loop ends).
            objective = self.values[left] @ w
            better = objective < objective[np.searchsorted(left, row)]
            if not better.any():
                return row
            self.n_retries += 1
            left = left[better]

    def _run(self, left: np.ndarray, f_upper: np.ndarray, w: np.ndarray, start: int | None) -> int:
        """One HiGHS solve over the rows ``left``: the relaxation, then branch and bound if needed."""
        h = self.highs
        tick = time.perf_counter()
        columns = np.searchsorted(self._col_row, left)
        upper = np.zeros(len(self._col_row))
        upper[columns] = 1.0
        changed = np.flatnonzero(upper != self._z_upper).astype(np.int32)
        if len(changed):  # only the columns whose bound moved: the simplex basis stays valid
            h.changeColsBounds(len(changed), changed, np.zeros(len(changed)), upper[changed])
            self._z_upper = upper
        h.changeColsBounds(len(self._f), self._f, np.full(len(self._f), -math.inf), f_upper)
        h.changeColsCost(len(self._f), self._f, w)
        z = self._solve(relaxation=True)
        if not np.all(np.abs(z - np.round(z)) <= INTEGRALITY_TOLERANCE):
            self.n_branch_and_bound += 1
            if start is not None and start in left:
                solution = np.zeros(len(self._col_row) + len(self._f))
                solution[np.searchsorted(self._col_row, start)] = 1.0
                solution[len(self._col_row):] = self.values[start]
                h.setSolution(len(solution), np.arange(len(solution), dtype=np.int32), solution)
            z = self._solve(relaxation=False)
        self.solve_time_s += time.perf_counter() - tick
        return int(left[np.argmax(z[columns])])

    def _solve(self, relaxation: bool) -> np.ndarray:
        h = self.highs
        h.setOptionValue("solve_relaxation", relaxation)
        h.run()
        self.n_solves += 1
        status = h.getModelStatus()
        if status != highspy.HighsModelStatus.kOptimal:
            # Every row left meets the bounds, so the query is feasible: any other status is a failure.
            raise RuntimeError(f"HiGHS ended with {h.modelStatusToString(status)} (solve {self.n_solves})")
        return np.asarray(h.getSolution().col_value[:len(self._col_row)])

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
        check_objective_names([objective, *list(bounds or {})])
        bounds = {j: float(b) for j, b in (bounds or {}).items()}
        fix = dict(fix or {})
        excluded = self._incompatible(fix)
        batteries = {key.split("_", 1)[1]: value for key, value in fix.items() if key.startswith("battery_")}
        restore = self._impose_batteries(batteries) if batteries else None
        try:
            row = self.solve_row({objective: 1.0}, bounds, exclude=excluded)
            if row is None:
                return None
            cap = {**bounds, objective: float(self.values[row, OBJECTIVES.index(objective)])}
            row = self.solve_row({j: 1.0 for j in OBJECTIVES if j != objective}, cap, exclude=excluded, start=row)
            return row_point(self.problem, row, self._batteries)  # the first row meets cap: row is not None
        finally:
            if restore is not None:
                restore()

    # -- fixing design fields ---------------------------------------------------------------------
    def _incompatible(self, fix: dict) -> np.ndarray:
        """The rows a ``fix`` (see minimize) excludes (battery fixes are imposed, not excluded)."""
        table = self.problem.table
        out = np.zeros(len(table), dtype=bool)
        for key, value in fix.items():
            field, _, t = key.partition("_")
            if key == "planner":
                out |= table["planner"].astype(str).to_numpy() != value
            elif field == "n" and t in self.problem.robot_types:
                out |= np.asarray(table[f"n_{t}"], dtype=float) != int(value)
            elif field == "actuation" and t in self.problem.robot_types:
                out |= (np.asarray(table[f"n_{t}"], dtype=float) > 0) & (
                    table[f"actuation_{t}"].astype(str).to_numpy() != value)
            elif field == "battery" and t in self.problem.robot_types:
                if value not in [b.technology for b in self.problem.catalog.batteries]:
                    raise ValueError(f"cannot fix {key!r} to {value!r}: not a catalog battery technology")
            else:
                raise ValueError(f"cannot fix {key!r}; expected planner, n_<type>, actuation_<type> or "
                                 f"battery_<type> with <type> in {', '.join(self.problem.robot_types)}")
        return out

    def _impose_batteries(self, batteries: dict[str, str]):
        """Per-row values with ``batteries`` imposed, loaded into the model; returns the undo."""
        saved, columns = (self.rows, self._batteries), self._col_row
        self._use_rows(row_objectives(self.problem, batteries), batteries)
        self._load(columns)

        def restore():
            self._use_rows(*saved)
            self._load(columns)

        return restore

    def _check_magnitudes(self) -> None:
        """Refuse values HiGHS would read as infinite, naming the catalog value responsible."""
        for j, values in self.rows.values.items():
            big = self.admitted & ~(np.abs(values) < MAX_COEFFICIENT)
            if big.any():
                r = int(np.flatnonzero(big)[0])
                raise too_large_error(self.problem, j, r, float(values[r]))


def too_large_error(problem: DesignProblem, objective: str, row: int, value: float) -> InputError:
    """InputError naming the catalog value that makes row ``row``'s ``objective`` too large."""
    catalog: Catalog = problem.catalog
    record = problem.table.iloc[row]
    suspects = []  # (USD it contributes per unit, file, label, field, value)
    if objective == "cost_usd":
        for t in problem.robot_types:
            if int(record[f"n_{t}"]) > 0:
                v = str(record[f"actuation_{t}"])
                cost = catalog.actuation_module(t, v).cost_usd
                suspects.append((cost, "actuation.csv", f"{t} {v}", "cost_usd", cost))
                cost = catalog.sensing_module(t).cost_usd
                suspects.append((cost, "sensing.csv", t, "cost_usd", cost))
                suspects += [(1.0 / b.alpha_wh_per_usd, "battery.csv", b.technology, "alpha_wh_per_usd",
                              b.alpha_wh_per_usd) for b in catalog.batteries]
    if not suspects:
        return InputError("design table", f"value too large: {objective} = {value:g}, beyond what the MILP "
                                          f"can represent ({MAX_COEFFICIENT:g})", row=row, field=objective)
    _, name, label, field, shown = max(suspects, key=lambda s: abs(s[0]))
    return InputError(f"{catalog.source}/{name}" if catalog.source else name,
                      f"catalog value too large: {label} {field} = {shown:g} makes design-table row {row} cost "
                      f"{value:g} USD, beyond what the MILP can represent ({MAX_COEFFICIENT:g})", field=field)


def _new_highs() -> highspy.Highs:
    """A Highs instance without HiGHS's banner: its C++ core prints one on standard output at the
    first construction in a process, which options cannot silence, so file descriptor 1 points
    at /dev/null while it is made."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            return highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def build_model(problem: DesignProblem, rows: RowObjectives, exclusions: dict, columns: np.ndarray,
                threads: int = 1) -> tuple[highspy.Highs, dict]:
    """The HiGHS model of the module docstring over the rows ``columns``; returns it and {row name: index}.

    Column i < len(columns) is z of row columns[i] (binary; upper bound 0 where the row realises
    no design), then f in OBJECTIVES order. ``exclusions`` is problem.limit_exclusions. Built from
    numpy arrays in CSR form: O(R) and no per-row Python objects.
    """
    n_z = len(columns)
    h = _new_highs()
    for key, value in {**HIGHS_OPTIONS, "threads": threads}.items():
        h.setOptionValue(key, value)
    designed = rows.designed[columns]
    h.addVars(n_z + len(OBJECTIVES), np.r_[np.zeros(n_z), np.full(len(OBJECTIVES), -math.inf)],
              np.r_[designed.astype(float), np.full(len(OBJECTIVES), math.inf)])
    if n_z:
        h.changeColsIntegrality(n_z, np.arange(n_z, dtype=np.int32),
                                np.full(n_z, int(highspy.HighsVarType.kInteger), dtype=np.uint8))
    names, lower, upper, entries = [], [], [], []  # entries: (column indices, coefficients) per row

    def add(name, lo, hi, cols, coefs):
        names.append(name)
        lower.append(lo)
        upper.append(hi)
        entries.append((np.asarray(cols, dtype=np.int32), np.asarray(coefs, dtype=float)))

    live = np.flatnonzero(designed)
    add("one_row", 1.0, 1.0, np.arange(n_z), np.ones(n_z))
    for i, j in enumerate(OBJECTIVES):
        add(f"def_{j}", 0.0, 0.0, np.r_[live, n_z + i], np.r_[-rows.values[j][columns[live]], 1.0])
    for name, excluded in exclusions.items():
        cols = np.flatnonzero(excluded[columns])
        if len(cols):
            add(f"limit_{name}", 0.0, 0.0, cols, np.ones(len(cols)))
    for i, j in enumerate(OBJECTIVES):
        budget = getattr(problem.constraints, BUDGETS[j])
        if budget is not None:
            add(f"budget_{j}", -math.inf, float(budget), [n_z + i], [1.0])
    starts = np.cumsum([0] + [len(c) for c, _ in entries])[:-1].astype(np.int32)
    h.addRows(len(names), np.array(lower), np.array(upper), int(sum(len(c) for c, _ in entries)), starts,
              np.concatenate([c for c, _ in entries]), np.concatenate([v for _, v in entries]))
    for i, name in enumerate(names):
        h.passRowName(i, name)
    return h, {name: i for i, name in enumerate(names)}
