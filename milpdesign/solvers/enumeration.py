"""Brute-force reference front: every admissible row, batteries sized in closed form.

For one design-table row every discrete choice is fixed except the batteries, and for those the
least-cost design is closed-form (resources.design_robot: C_t = E_t, cheapest mass-feasible
technology, ties cost -> mass -> catalog order). So the set of candidate points is one point per
admissible, mass-feasible row within the budgets, and the front is its nondominated subset
(objectives.nondominated_mask). Exact ties (identical objective vectors) keep the row of smallest
position, the tie rule every solver follows.

Complexity: O(R * types * batteries) for the points, O(R * front) for the filter.

Example::

    front = solve_enumerate(DesignProblem(table, load_catalog()))
    front.points[0].fleet_label
"""
from __future__ import annotations

import time

import numpy as np

from ..errors import NoDesignError
from ..front import Front, FrontPoint
from ..objectives import check_objectives, nondominated_mask
from ..problem import OBJECTIVES, DesignProblem, explain_infeasibility, row_admissible
from ..resources import InfeasibleRobot
from .row_design import row_point, within_budgets


def candidate_points(problem: DesignProblem) -> tuple[list[int], list[FrontPoint]]:
    """Row positions and points of every admissible, mass-feasible row within the budgets."""
    rows, points = [], []
    for position, record in enumerate(problem.table.to_dict("records")):
        if not row_admissible(record, problem.constraints, problem.robot_types):
            continue
        try:
            point = row_point(problem, position)
        except InfeasibleRobot:
            continue
        if within_budgets(point, problem.constraints):
            rows.append(position)
            points.append(point)
    return rows, points


def solve_enumerate(problem: DesignProblem, objectives=OBJECTIVES) -> Front:
    """The exact front by enumeration (solver="enumerate"). Raises NoDesignError when empty."""
    objectives = check_objectives(objectives)
    tick = time.perf_counter()
    rows, points = candidate_points(problem)
    if not points:
        raise NoDesignError(explain_infeasibility(problem))
    values = np.array([p.objectives(objectives) for p in points], dtype=float)
    kept = {}
    for i in np.flatnonzero(nondominated_mask(values)):
        key = tuple(values[i])
        if key not in kept or rows[i] < rows[kept[key]]:
            kept[key] = i
    front = Front(objectives, [points[i] for i in kept.values()], solver="enumerate")
    front.stats = {"rows": len(problem.table), "candidates": len(points), "front_size": len(front.points),
                   "rows_of_points": [rows[i] for i in sorted(kept.values(), key=lambda i: tuple(values[i]))],
                   "wall_time_s": time.perf_counter() - tick}
    return front
