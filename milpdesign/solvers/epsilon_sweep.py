"""Exact Pareto fronts of the co-design MILP by an epsilon-constraint method over local upper bounds.

Method (Klamroth, Lacour & Vanderpooten 2015 search-region representation, as used by Daechert &
Klamroth 2015 for tricriteria problems). Objectives (f1, f2[, f3]) are minimised; N is the set of
points found so far and U(N) its local upper bounds: the part of objective space no point of N
weakly dominates is the union of the open boxes {z < u}, u in U. Start with N = {}, U = {(inf,..)}.
For a box u solve

    stage 1   min f1  s.t.  f_j <= u_j - eps_j (j >= 2)                         -> design B
    stage 2   min sum_{j>=2} f_j  s.t.  f1 <= B1, f_j <= B_j (j >= 2)             -> design D

If stage 1 is infeasible or B1 >= u1, the box holds no point (its points would satisfy the
stage-1 bounds with f1 < u1) and u is dropped; otherwise D (nondominated: anything dominating it
would weakly dominate B and have a smaller stage-2 sum) lies in the box, joins N and U is updated
(every u with D < u is split into (D_j, u_-j), redundant ones removed by pairwise comparison). Each
box is either emptied or yields a new point, so the loop ends after |N| + (boxes emptied) stage-1
queries, at most about 3|N| for three objectives; a query whose answer a previous one already
proves (looser bounds, answer inside the tighter ones) is not re-solved. Complete: every
nondominated point lies in some box until it is found.

Exactness. eps_j must turn the strict f_j < u_j into a closed bound without losing a design: u_j
is always a design's value, so any eps_j below the smallest gap between distinct values of f_j
over the designs works. Those values are data: time_s is a table column, energy_wh = sum_t n_t
E_t per row (C = E at any nondominated design), cost_usd the least-cost battery cost per row.
``objective_resolution`` computes the smallest gaps Delta_j from the table and eps_j = Delta_j/2
(on Case Study I-sized tables Delta_time is ~1e-3 s, at 10x ~1e-6 s: below HiGHS's integrality
tolerance of 1e-6, which lets a row exceed a bound by ~1e-6 of its value). So bounds do not rely
on solver tolerances: rows whose value lies within 1e-5 (relative) of a bound are checked
exactly beforehand and barred when on the wrong side, and every answer is recomputed exactly
(row_design.row_point) and checked in float arithmetic, a violator being barred and the query
re-solved (DesignMILP.best_row; ``stats["retries"]``). What remains tolerance-dependent is the
optimality of the minimised objective, to MIP_ABS_GAP = 1e-7 plus feasibility effects: two
designs whose minimised objective differs by less than ~1e-6 relative may be confused; a final
exact nondominated filter removes a point that a later, better one dominates, so the only
failure left is a box wrongly declared empty (both such designs within ~1e-6 of its bound).

Tie rule (shared with every solver): designs with exactly the same objective vector are one front
point, carried by the design of smallest table row position. Exact float ties cannot be decided
by a tolerance-based solver, so after stage 2 the rows with the same objective values (a
vectorised pre-screen, then exact row_point + problem.row_admissible + budgets) are checked and
the smallest position is kept.

Example::

    front = solve_milp(problem)                                  # cost, energy, time
    front2 = solve_milp(problem, objectives=("cost_usd", "time_s"))
    front.stats["solves_per_point"]
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import NoDesignError
from ..front import Front, FrontPoint
from ..objectives import OBJECTIVES, check_objectives, closed_bound, nondominated_mask
from ..problem import DesignProblem, explain_infeasibility, row_admissible
from .row_design import row_point, within_budgets
from .milp_model import DesignMILP


def objective_resolution(values: dict[str, np.ndarray]) -> dict[str, float]:
    """Smallest gap between distinct finite values of each objective (inf if fewer than two).

    Gaps below 1e-12 relative are float noise of equal values, not distinct values.
    """
    resolution = {}
    for j, v in values.items():
        distinct = np.unique(v[np.isfinite(v)])
        gaps = np.diff(distinct)
        gaps = gaps[gaps > 1e-12 * np.maximum(1.0, np.abs(distinct[1:]))]
        resolution[j] = float(gaps.min()) if gaps.size else math.inf
    return resolution


def _epsilon(resolution: float, scale: float) -> float:
    return resolution / 2 if math.isfinite(resolution) else 0.5 * max(1.0, scale)


def _update_upper_bounds(bounds: list[tuple], z: tuple) -> list[tuple]:
    """U(N + {z}) from U(N): split every box containing z, drop redundant local upper bounds."""
    split = [u for u in bounds if all(zj < uj for zj, uj in zip(z, u))]
    kept = [u for u in bounds if not all(zj < uj for zj, uj in zip(z, u))]
    candidates = {u[:j] + (z[j],) + u[j + 1:] for u in split for j in range(len(z))}
    pool = kept + sorted(candidates)
    fresh = [c for c in sorted(candidates)
             if not any(o != c and all(ci <= oi for ci, oi in zip(c, o)) for o in pool)]
    return kept + fresh


@dataclass
class _Answer:
    """A stage-1 query and its answer (None: infeasible), refined in place by stage 2."""

    bounds: tuple
    row: int | None
    point: FrontPoint | None
    refined: bool = False


class _Sweep:
    """One front computation: the box loop, its answer cache and the two-stage queries."""

    def __init__(self, milp: DesignMILP, objectives: tuple[str, ...], screen: dict[str, np.ndarray]):
        self.milp, self.objectives = milp, objectives
        self.f1, self.rest = objectives[0], objectives[1:]
        self.screen = screen
        scale = {j: float(np.nanmax(np.abs(v))) if np.isfinite(v).any() else 1.0 for j, v in screen.items()}
        self.resolution = objective_resolution({j: screen[j] for j in self.rest})
        self.epsilon = {j: _epsilon(self.resolution[j], scale[j]) for j in self.rest}
        self.cache: list[_Answer] = []
        self.counts = {"stage1_solves": 0, "stage2_solves": 0, "cache_hits": 0, "boxes_emptied": 0,
                       "tie_swaps": 0}

    def vector(self, point: FrontPoint) -> tuple[float, ...]:
        return point.objectives(self.objectives)

    def run(self) -> list[FrontPoint]:
        points: list[FrontPoint] = []
        upper = [(math.inf,) * len(self.objectives)]
        while upper:
            u = upper.pop()
            answer = self.answer(u)
            if answer is None:
                self.counts["boxes_emptied"] += 1
                continue
            points.append(answer)
            upper = _update_upper_bounds(upper + [u], self.vector(answer))
        return points

    def answer(self, u: tuple) -> FrontPoint | None:
        """The nondominated design in box ``u`` of least f1, or None when the box is empty.

        Stage 1 (min f1 under the bounds u_2..) is answered from the cache when an earlier query
        with looser bounds had an answer inside these bounds (or was infeasible); stage 2 runs
        only for a box that turns out non-empty, once per cached answer.
        """
        bounds = u[1:]
        entry = next((e for e in self.cache if all(b <= k for b, k in zip(bounds, e.bounds)) and (
            e.point is None or all(getattr(e.point, j) < b for j, b in zip(self.rest, bounds)))), None)
        if entry is None:
            entry = _Answer(bounds, *(self.stage1(bounds) or (None, None)))
            self.cache.append(entry)
        else:
            self.counts["cache_hits"] += 1
        if entry.point is None or getattr(entry.point, self.f1) >= u[0]:
            return None
        if not entry.refined:
            entry.row, entry.point = self.stage2(entry.row, entry.point)
            entry.refined = True
        return entry.point

    def stage1(self, bounds: tuple) -> tuple[int, FrontPoint] | None:
        """min f1 s.t. f_j < bounds_j, as f_j <= bounds_j - eps_j verified exactly."""
        strict = dict(zip(self.rest, bounds))
        closed = {j: b - self.epsilon[j] for j, b in strict.items() if math.isfinite(b)}
        self.counts["stage1_solves"] += 1
        first = self.milp.best_row({self.f1: 1.0}, closed,
                                   lambda p: all(getattr(p, j) < b for j, b in strict.items()))
        return first

    def stage2(self, row: int, best: FrontPoint) -> tuple[int, FrontPoint]:
        """Among designs weakly dominating ``best``, the least sum of the bounded objectives."""
        cap = {j: closed_bound(getattr(best, j)) for j in self.objectives}
        self.counts["stage2_solves"] += 1
        second = self.milp.best_row({j: 1.0 for j in self.rest}, cap,
                                    lambda p: all(getattr(p, j) <= getattr(best, j) for j in self.objectives))
        row, point = second if second is not None else (row, best)
        return self.smallest_tied_row(row, point)

    def smallest_tied_row(self, row: int, point: FrontPoint) -> tuple[int, FrontPoint]:
        """The design of smallest row position with exactly ``point``'s objective vector."""
        target = np.array(self.vector(point))
        near = np.ones(row, dtype=bool)
        for j, value in zip(self.objectives, target):
            near &= np.abs(self.screen[j][:row] - value) <= 1e-9 * max(1.0, abs(value))
        problem = self.milp.problem
        for r in np.flatnonzero(near):
            record = problem.table.iloc[int(r)].to_dict()
            if not row_admissible(record, problem.constraints, problem.robot_types):
                continue
            candidate = row_point(problem, int(r))
            if self.vector(candidate) == tuple(target) and within_budgets(candidate, problem.constraints):
                self.counts["tie_swaps"] += 1
                return int(r), candidate
        return row, point


def solve_milp(problem: DesignProblem, objectives=OBJECTIVES, milp: DesignMILP | None = None) -> Front:
    """The exact nondominated front of ``problem`` for 2 or 3 ``objectives`` (solver="milp").

    The first objective is the one minimised in stage 1; the others are bounded. Pass ``milp``
    to reuse a built model (any number of fronts and queries on one DesignMILP). Raises
    NoDesignError (with explain_infeasibility's reason) when no design exists.
    """
    objectives = check_objectives(objectives)
    tick = time.perf_counter()
    milp = milp or DesignMILP(problem)
    if milp.problem is not problem:
        raise ValueError("milp was built for a different DesignProblem")
    solves0, retries0 = milp.n_solves, milp.n_retries
    sweep = _Sweep(milp, objectives, milp.screen)
    points = sweep.run()
    if not points:
        raise NoDesignError(explain_infeasibility(problem))
    # Safety net for the one tolerance-dependent step (see Exactness): a point found via a
    # near-optimal stage 1 answer is dominated by a point found later. Normally drops nothing.
    keep = nondominated_mask(np.array([sweep.vector(p) for p in points]))
    sweep.counts["dominated_dropped"] = int((~keep).sum())
    points = [p for p, k in zip(points, keep) if k]
    n_solves = milp.n_solves - solves0
    stats = {"milp_solves": n_solves, "solves_per_point": n_solves / len(points), "front_size": len(points),
             "rows": len(problem.table), "retries": milp.n_retries - retries0, **sweep.counts,
             "resolution": sweep.resolution, "epsilon": sweep.epsilon, "build_time_s": milp.build_time_s,
             "wall_time_s": time.perf_counter() - tick}
    return Front(objectives, points, solver="milp", stats=stats)
