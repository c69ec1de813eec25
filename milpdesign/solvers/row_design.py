"""The design a design-table row realises, in closed form, and its objectives.

For one row every discrete choice is fixed except the batteries, and for those the least-cost
design is closed-form (resources.design_robot: C_t = E_t, cheapest mass-feasible technology, ties
cost -> mass -> catalog order).
"""
from __future__ import annotations

from ..front import FrontPoint, TypeDesign, evaluate_design
from ..objectives import BUDGETS
from ..problem import DesignProblem
from ..resources import design_robot


def row_point(problem: DesignProblem, row: int, batteries: dict[str, str] | None = None) -> FrontPoint:
    """The design realised by design-table row position ``row``: C_t = E_t, least-cost battery.

    ``batteries`` (type -> technology) imposes a technology instead of the least-cost one.
    Raises resources.InfeasibleRobot when a type's energy fits no (or the given) battery.
    """
    record = problem.table.iloc[row]
    types = {}
    for t in problem.robot_types:
        n = int(record[f"n_{t}"])
        if n == 0:
            types[t] = TypeDesign(0)
            continue
        variant, energy_wh = str(record[f"actuation_{t}"]), float(record[f"energy_wh_{t}"])
        robot = design_robot(problem.catalog, t, variant, energy_wh, battery=(batteries or {}).get(t))
        types[t] = TypeDesign(n, variant, robot.battery, energy_wh)
    return evaluate_design(problem.catalog, str(record["planner"]), types, float(record["time_s"]))


def within_budgets(point: FrontPoint, constraints) -> bool:
    """The optional budgets of ``constraints`` (inclusive) hold for ``point``."""
    for objective, name in BUDGETS.items():
        budget = getattr(constraints, name)
        if budget is not None and getattr(point, objective) > budget:
            return False
    return True
