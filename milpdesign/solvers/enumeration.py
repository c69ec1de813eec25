"""Reference front by enumeration: every row's design in closed form, then the nondominated filter.

For one design-table row every discrete choice is fixed except the batteries, and for those the
least-cost design is closed-form (resources.design_robot). So the candidate points are one per
admissible, mass-feasible row within the budgets, and the front is their nondominated subset.

Algorithm: the objectives of every row as numpy arrays (row_design.row_objectives, vectorised
per (type, variant) and bit-identical to row_design.row_point), the admissible rows by mask
(row_design.candidate_mask), the nondominated vectors by objectives.nondominated_mask (moocore,
O(n log n) for 2-3 objectives), and the exact FrontPoint (row_point) built only for the
survivors. Exact ties (identical objective vectors) keep the row of smallest position, the tie
rule every solver follows. Under coupled side constraints (one technology, fleet mass) each row's
cost is its least-cost battery assignment by brute force (row_design.exact_row_objectives): the
reference the structured model is checked against.

Complexity: O(R * types * batteries) numpy work, O(R log R) for the filter, O(front) Python.

Example::

    front = solve_enumerate(DesignProblem(table, load_catalog()))
    front.points[0].fleet_label
"""
from __future__ import annotations

import time

import numpy as np

from milpdesign.model.errors import NoDesignError
from milpdesign.model.front import Front, FrontPoint
from milpdesign.model.objectives import OBJECTIVES, check_objectives, nondominated_mask
from milpdesign.model.problem import DesignProblem, explain_infeasibility
from milpdesign.solvers.row_design import candidate_mask, exact_row_objectives, row_point


def candidate_points(problem: DesignProblem) -> tuple[list[int], list[FrontPoint]]:
    """Row positions and points of every admissible, mass-feasible row within the budgets."""
    rows = np.flatnonzero(candidate_mask(problem, exact_row_objectives(problem)))
    return [int(r) for r in rows], [row_point(problem, int(r)) for r in rows]


def solve_enumerate(problem: DesignProblem, objectives=OBJECTIVES) -> Front:
    """The exact front by enumeration (solver="enumerate"). Raises NoDesignError when empty."""
    objectives = check_objectives(objectives)
    tick = time.perf_counter()
    rows = exact_row_objectives(problem)
    candidates = np.flatnonzero(candidate_mask(problem, rows))
    if not len(candidates):
        raise NoDesignError(explain_infeasibility(problem))
    values = rows.matrix(objectives)[candidates]
    kept: dict[tuple, int] = {}  # objective vector -> smallest row position (candidates ascend)
    for i in np.flatnonzero(nondominated_mask(values)):
        kept.setdefault(tuple(values[i]), int(candidates[i]))
    front = Front(objectives, [row_point(problem, r) for r in kept.values()], solver="enumerate")
    front.stats = {"rows": len(problem.table), "candidates": len(candidates), "front_size": len(front.points),
                   "rows_of_points": [kept[k] for k in sorted(kept)], "wall_time_s": time.perf_counter() - tick}
    return front
