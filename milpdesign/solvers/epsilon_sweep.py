"""Exact Pareto fronts of the co-design MILP by an epsilon-constraint method over local upper bounds.

Method (Klamroth, Lacour & Vanderpooten 2015 search-region representation, as used by Daechert &
Klamroth 2015 for tricriteria problems). Objectives (f1, f2[, f3]) are minimised; N is the set of
points found so far and U(N) its local upper bounds: the part of objective space no point of N
weakly dominates is the union of the open boxes {z < u}, u in U. Start with N = {}, U = {(inf,..)}.
For a box u solve

    stage 1   min f1  s.t.  f_j < u_j (all j)                                    -> design B
    stage 2   min sum_{j>=2} f_j  s.t.  f_j <= B_j (all j)                         -> design D

If stage 1 is infeasible, the box holds no point and u is dropped (bounding f1 < u1 too, not
only j >= 2 as in the reference, decides empty boxes in the exact presolve, without a solve:
an empty box needs no HiGHS run); otherwise D (nondominated: anything dominating it
would weakly dominate B and have a smaller stage-2 sum) lies in the box, joins N and U is updated
(every u with D < u is split into (D_j, u_-j), redundant ones removed by pairwise comparison). Each
box is either emptied or yields a new point, so the loop ends after |N| + (boxes emptied) stage-1
queries, at most about 3|N| for three objectives. Complete: every nondominated point lies in
some box until it is found. Stage-1 answers are not cached across boxes: with f1 bounded too and
empty boxes free of solves, no cached answer was reused on the tables tried.

Seeding (not in the reference): before the box loop, N starts with the supported points of up
to four weighted-sum queries (``_Sweep.seed``, each nondominated by construction). Any set of
nondominated points is a valid N, so completeness and exactness are unchanged; the gain is that
mid-front points weakly dominate many rows early, so the search region (see Cost) shrinks sooner.

Exactness. The strict bounds f_j < u_j are turned into closed epsilon-constraints f_j <= u_j -
eps_j with eps_j chosen per query from the data (u_j minus the largest value of f_j below u_j),
rows breaking any bound are fixed out of the model before HiGHS runs, and every answer is
certified optimal in exact float arithmetic (milp_model.DesignMILP.solve_row). So the sweep does
not depend on solver tolerances: every front point is exactly nondominated and none is missed.
A final nondominated filter is kept as a check (``stats["dominated_dropped"]``, always 0).

Cost. Every query costs O(region) numpy work to fix rows out (only rows of the search region
are looked at: the rows no found point weakly dominates, which hold every box); one the bounds
leave empty or with a
single row needs no HiGHS run (``stats["empty_queries"]``, ``stats["singleton_queries"]``: nearly
every stage 2, as the stage-1 answer is usually nondominated already); the others cost one
HiGHS run of an integral relaxation, itself O(columns). Rows a found point weakly dominates lie
in no later box (the search region only shrinks), so once the HiGHS model holds twice as many
columns as the region has rows it is rebuilt over the region (``DesignMILP.focus``, amortised
O(R); ``stats["model_loads"]``). So a front of |N| points costs at most 2|N| runs over a
shrinking model, O(|N| R) numpy work at most and the numpy bound updates (measured against the
enumeration: docs/performance.md, benchmarks/bench_milp.py).

Tie rule (shared with every solver): designs with exactly the same objective vector are one front
point, carried by the design of smallest table row position: after stage 2, the admitted rows
with exactly the answer's objective values are looked up (exact comparison) and the smallest
position is kept.

Example::

    front = solve_milp(problem)                                  # cost, energy, time
    front2 = solve_milp(problem, objectives=("cost_usd", "time_s"))
    front.stats["solves_per_point"]
"""
from __future__ import annotations

import math
import time

import numpy as np

from milpdesign.model.errors import NoDesignError
from milpdesign.model.front import Front
from milpdesign.model.objectives import OBJECTIVES, check_objectives, nondominated_mask
from milpdesign.model.problem import DesignProblem, explain_infeasibility
from milpdesign.solvers.milp_model import DesignMILP
from milpdesign.solvers.row_design import row_point

# Below this many columns a HiGHS run is cheap enough that rebuilding the model would not pay.
FOCUS_MIN_COLUMNS = 256


def _update_upper_bounds(bounds: np.ndarray, z) -> np.ndarray:
    """U(N + {z}) from U(N) (rows of ``bounds``): split every box containing z, drop redundant ones.

    A split box u gives the candidates (z_j, u_-j); a candidate is redundant when another local
    upper bound (kept or candidate) is componentwise >= it. O(|U| * splits * k) numpy.
    """
    z = np.asarray(z, dtype=float)
    inside = np.all(z < bounds, axis=1)
    kept, split = bounds[~inside], bounds[inside]
    k = len(z)
    candidates = np.repeat(split, k, axis=0)
    j = np.tile(np.arange(k), len(split))
    candidates[np.arange(len(candidates)), j] = z[j]
    candidates = np.unique(candidates, axis=0)  # sorted and deduplicated
    pool = np.vstack([kept, candidates])
    below = np.all(candidates[:, None, :] <= pool[None, :, :], axis=2)
    equal = np.all(candidates[:, None, :] == pool[None, :, :], axis=2)
    return np.vstack([kept, candidates[~np.any(below & ~equal, axis=1)]])


class _Sweep:
    """One front computation: the box loop and its two-stage queries, on design-table rows."""

    def __init__(self, milp: DesignMILP, objectives: tuple[str, ...]):
        self.milp, self.objectives = milp, objectives
        self.f1, self.rest = objectives[0], objectives[1:]
        self.columns = [OBJECTIVES.index(j) for j in objectives]
        self.counts = {"seed_queries": 0, "stage1_queries": 0, "stage2_queries": 0, "boxes_emptied": 0,
                       "tie_swaps": 0}
        self.region = np.flatnonzero(milp.admitted)  # rows no point found so far weakly dominates

    def vector(self, row: int) -> tuple[float, ...]:
        return tuple(float(v) for v in self.milp.values[row, self.columns])

    def run(self) -> list[int]:
        """The rows carrying the front's points, in the order found."""
        rows = self.seed()
        upper = np.full((1, len(self.objectives)), math.inf)
        for row in rows:
            upper = _update_upper_bounds(upper, self.vector(row))
        while len(upper):
            u, upper = upper[-1], upper[:-1]
            first = self.stage1(u)
            if first is None:
                self.counts["boxes_emptied"] += 1
                continue
            rows.append(self.stage2(first))
            upper = _update_upper_bounds(np.vstack([upper, u]), self.vector(rows[-1]))
            self.shrink_region(rows[-1])
        return rows

    def seed(self) -> list[int]:
        """Supported nondominated points from weighted-sum queries, before any box is solved.

        min sum_j w_j f_j / scale_j with every w_j > 0 is nondominated (a design dominating it
        would have a smaller sum); weights 1 and 1 + e_i, scales the median admitted values.
        Mid-front points weakly dominate many rows, so the search region (and the HiGHS model
        with it) shrinks early instead of at the end of the sweep.
        """
        found: list[int] = []
        if not len(self.region):
            return found
        scale = np.median(self.milp.values[self.region][:, self.columns], axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        for w in [np.ones(len(self.columns)), *list(1.0 + np.eye(len(self.columns)))]:
            # Over the region only: its minimum is still nondominated (a design dominating it would
            # be in the region or weakly dominated by a found point, which then dominates it).
            self.counts["seed_queries"] += 1
            row = self.milp.solve_row({j: float(wj / sj) for j, wj, sj in zip(self.objectives, w, scale)},
                                      among=self.region)
            if row is None:
                break
            found.append(self.smallest_tied_row(row))
            self.shrink_region(found[-1])
        return found

    def shrink_region(self, row: int) -> None:
        """Drop the rows ``row``'s point weakly dominates from the search region, and from the
        HiGHS model once it holds twice as many columns as the region has rows (amortised O(R))."""
        values = self.milp.values[self.region][:, self.columns]
        self.region = self.region[~np.all(values >= self.milp.values[row, self.columns], axis=1)]
        if self.milp.n_columns >= FOCUS_MIN_COLUMNS and 2 * len(self.region) <= self.milp.n_columns:
            self.milp.focus(self.region)

    def stage1(self, u: np.ndarray) -> int | None:
        """min f1 s.t. f_j < u_j for every j (exact: see milp_model); None when the box is empty."""
        self.counts["stage1_queries"] += 1
        strict = {j: float(b) for j, b in zip(self.objectives, u) if math.isfinite(b)}
        return self.milp.solve_row({self.f1: 1.0}, strict=strict, among=self.region)

    def stage2(self, row: int) -> int:
        """Among designs weakly dominating ``row``'s, the least sum of the bounded objectives."""
        self.counts["stage2_queries"] += 1
        cap = dict(zip(self.objectives, self.vector(row)))
        # Rows weakly dominating ``row`` are in the region (else a found point would dominate ``row``).
        return self.smallest_tied_row(self.milp.solve_row({j: 1.0 for j in self.rest}, cap, start=row,
                                                          among=self.region))

    def smallest_tied_row(self, row: int) -> int:
        """The admitted row of smallest position with exactly ``row``'s objective vector."""
        milp = self.milp
        tied = milp.admitted[:row] & np.all(milp.values[:row, self.columns] == milp.values[row, self.columns],
                                            axis=1)
        if not tied.any():
            return row
        self.counts["tie_swaps"] += 1
        return int(np.flatnonzero(tied)[0])


def solve_milp(problem: DesignProblem, objectives=OBJECTIVES, milp: DesignMILP | None = None) -> Front:
    """The exact nondominated front of ``problem`` for 2 or 3 ``objectives`` (solver="milp").

    The first objective is the one minimised in stage 1; the others are bounded. With a coupled
    side constraint (model.side_constraints.COUPLED) the fast model is not exact and the sweep
    runs on the structured model instead (solve_structured). Pass ``milp``
    to reuse a built model (any number of fronts and queries on one DesignMILP). Raises
    NoDesignError (with explain_infeasibility's reason) when no design exists.
    """
    objectives = check_objectives(objectives)
    if problem.constraints.side.coupled:
        return solve_structured(problem, objectives)
    tick = time.perf_counter()
    milp = milp or DesignMILP(problem)
    if milp.problem is not problem:
        raise ValueError("milp was built for a different DesignProblem")
    before = (milp.n_solves, milp.n_retries, milp.n_empty, milp.n_singletons, milp.n_branch_and_bound, milp.n_loads)
    sweep = _Sweep(milp, objectives)
    rows = sweep.run()
    if not rows:
        raise NoDesignError(explain_infeasibility(problem))
    # The check of the Exactness paragraph: drops nothing unless the exact certificate is broken.
    keep = nondominated_mask(np.array([sweep.vector(r) for r in rows]))
    sweep.counts["dominated_dropped"] = int((~keep).sum())
    points = [row_point(problem, r) for r, k in zip(rows, keep) if k]
    n_solves, retries, empty, singletons, branched, loads = (now - then for now, then in zip(
        (milp.n_solves, milp.n_retries, milp.n_empty, milp.n_singletons, milp.n_branch_and_bound, milp.n_loads),
        before))
    stats = {"milp_solves": n_solves, "solves_per_point": n_solves / len(points), "front_size": len(points),
             "rows": len(problem.table), "retries": retries, "empty_queries": empty, "singleton_queries": singletons,
             "branch_and_bound": branched, "model_loads": loads,
             **sweep.counts, "build_time_s": milp.build_time_s, "wall_time_s": time.perf_counter() - tick}
    return Front(objectives, points, solver="milp", stats=stats)


class _StructuredSweep:
    """The same box loop on the structured model (solvers.pyomo_model), for coupled side constraints.

    The objectives are swept with cost first (the front is a set: the order does not change it),
    because energy and time are the chosen row's data (C_t = E_t) while cost is decided by the
    model's technologies. So every strict bound of a box is on data and exact (rows breaking one
    are fixed out: z_r <= 0), the stage-1 answer's cost is compared with u_cost after the solve,
    and only stage 2 bounds cost in the model (cost <= B_cost, loosened by COST_BOUND_SLACK).
    Every answer row is re-priced exactly (side_constraints.least_cost_batteries: the least-cost
    technologies of that row under every constraint); a row the model took only within HiGHS's
    tolerances is dropped and the query re-solved. Presolve as in the fast model: a query over no
    row is empty, over one row it is that row's exact design, without a solve; rows whose
    lower-bound vector (the row-separable closed-form cost, which coupled constraints can only
    raise, with the row's energy and time) a found point weakly dominates leave the search region.
    Optimal up to HiGHS's MIP tolerances (mip_rel_gap = 0), checked against enumeration by the tests.
    """

    def __init__(self, problem: DesignProblem, objectives: tuple[str, ...], solver: str, presolve: bool = True):
        from milpdesign.model.side_constraints import least_cost_batteries, row_robots
        from milpdesign.solvers.pyomo_model import StructuredModel
        from milpdesign.solvers.row_design import candidate_mask, row_objectives

        self.problem, self.presolve = problem, presolve
        self.order = tuple(sorted(objectives, key=lambda j: j != "cost_usd"))
        self.with_cost = self.order[0] == "cost_usd"
        rows = row_objectives(problem)  # cost: a lower bound under coupled constraints; energy, time exact
        self.lower = rows.matrix(self.order)
        self.model = StructuredModel(problem, solver)
        admitted = candidate_mask(problem, rows)
        admitted[np.setdiff1d(np.arange(len(admitted)), self.model.rows)] = False
        self.region = np.flatnonzero(admitted)
        records = problem.table.to_dict("records")
        self._robots = lambda r: row_robots(records[r], problem.robot_types)
        self._least = least_cost_batteries
        self._exact: dict[int, np.ndarray | None] = {}
        self.counts = {"stage1_queries": 0, "stage2_queries": 0, "boxes_emptied": 0, "tie_swaps": 0,
                       "empty_queries": 0, "singleton_queries": 0, "bound_answers": 0, "rejected_answers": 0}

    def exact(self, row: int) -> np.ndarray | None:
        """The row's exact objective vector (sweep order) under every constraint; None if it has no design."""
        if row not in self._exact:
            p = self.problem
            best = self._least(p.catalog, p.constraints.side, self._robots(row))
            vector = None
            if best is not None and (p.constraints.max_cost_usd is None or best.cost_usd <= p.constraints.max_cost_usd):
                vector = self.lower[row].copy()
                if self.with_cost:
                    vector[0] = best.cost_usd
            self._exact[row] = vector
        return self._exact[row]

    def query(self, weights: dict, rows: np.ndarray, cost_max: float | None = None) -> int | None:
        """The best row among ``rows`` (model answer, re-priced exactly); None when none has a design."""
        while True:
            if len(rows) == 0:
                self.counts["empty_queries"] += 1
                return None
            if len(rows) == 1 and self.presolve:
                self.counts["singleton_queries"] += 1
                v = self.exact(int(rows[0]))
                return int(rows[0]) if v is not None and (cost_max is None or v[0] <= cost_max) else None
            w = np.array([weights.get(j, 0.0) for j in self.order])
            bound = self.lower[rows] @ w
            least = int(rows[np.argmin(bound)])
            v = self.exact(least)
            if self.presolve and v is not None and v @ w == bound.min() and (cost_max is None or v[0] <= cost_max):
                self.counts["bound_answers"] += 1  # its exact value meets every row's lower bound
                return least
            row = self.model.best_row(weights, rows, cost_max if self.with_cost else None)
            if row is None:
                return None
            v = self.exact(row)
            if v is not None and (cost_max is None or v[0] <= cost_max):
                return row
            self.counts["rejected_answers"] += 1
            rows = rows[rows != row]

    def run(self) -> list[int]:
        found: list[int] = []
        upper = np.full((1, len(self.order)), math.inf)
        while len(upper):
            u, upper = upper[-1], upper[:-1]
            self.counts["stage1_queries"] += 1
            box = self.region[np.all(self.lower[self.region] < u, axis=1)]
            first = self.query({self.order[0]: 1.0}, box)
            if first is None or not self.exact(first)[0] < u[0]:
                self.counts["boxes_emptied"] += 1
                continue
            row = self.smallest_tied_row(self.stage2(first))
            found.append(row)
            vector = self.exact(row)
            upper = _update_upper_bounds(np.vstack([upper, u]), tuple(vector))
            self.region = self.region[~np.all(self.lower[self.region] >= vector, axis=1)]
        return found

    def stage2(self, row: int) -> int:
        """Among designs weakly dominating ``row``'s, the least sum of the other objectives."""
        self.counts["stage2_queries"] += 1
        b = self.exact(row)
        rest = self.lower[self.region][:, 1:].sum(axis=1)
        better = self.region[np.all(self.lower[self.region] <= b, axis=1) & (rest < b[1:].sum())]
        if not len(better):
            return row
        answer = self.query({j: 1.0 for j in self.order[1:]}, np.union1d(better, [row]),
                            b[0] if self.with_cost else None)
        return row if answer is None else answer

    def smallest_tied_row(self, row: int) -> int:
        """The row of smallest position with exactly ``row``'s objective vector (the shared tie rule)."""
        v = self.exact(row)
        same = self.region[(self.region < row) & np.all(self.lower[self.region, 1:] == v[1:], axis=1)
                           & (self.lower[self.region, 0] <= v[0])]
        for r in same:
            w = self.exact(int(r))
            if w is not None and np.array_equal(w, v):
                self.counts["tie_swaps"] += 1
                return int(r)
        return row


def solve_structured(problem: DesignProblem, objectives=OBJECTIVES, solver: str = "appsi_highs",
                     presolve: bool = True) -> Front:
    """The exact front of ``problem`` on the structured model (solver="pyomo"; solver="milp" takes it
    when a coupled side constraint is set). ``solver`` is the Pyomo solver; ``presolve=False``
    sends every query that has rows to it (no singleton or bound answers: the tests' cross-check
    of the model itself). Raises NoDesignError."""
    objectives = check_objectives(objectives)
    tick = time.perf_counter()
    sweep = _StructuredSweep(problem, objectives, solver, presolve)
    rows = sweep.run()
    if not rows:
        raise NoDesignError(explain_infeasibility(problem))
    keep = nondominated_mask(np.array([sweep.exact(r) for r in rows]))
    points = [row_point(problem, r) for r, k in zip(rows, keep) if k]
    model = sweep.model
    stats = {"model": "structured (Pyomo)", "pyomo_solver": solver, "pyomo_solves": model.n_solves,
             "branch_and_bound": model.n_branch_and_bound,
             "front_size": len(points), "rows": len(problem.table), "model_rows": len(model.rows),
             "dominated_dropped": int((~keep).sum()), **sweep.counts, "build_time_s": model.build_time_s,
             "solve_time_s": model.solve_time_s, "wall_time_s": time.perf_counter() - tick}
    return Front(objectives, points, solver="pyomo", stats=stats)
