"""When does a heterogeneous fleet outperform a homogeneous one? The comparison values of one design
table (issue 14; the paper's central question, Case Study III).

Pure functions of a design table (``milpdesign.tables.design_table``) and its fronts:

* :func:`subfleet_ratios` - per (planner, fleet) row, the fastest *sub-fleet* with the same planner
  (fewer robots of some type, the same variants, at least one robot) and the ratio of the row's
  time to it. A ratio above 1 means the planner wastes robots: removing some would be faster.
  A fleet whose row is infeasible while a sub-fleet's is feasible has ratio inf.
* :func:`slower_summary` - per planner, how many rows are slower than a sub-fleet by more than a
  tolerance (1 % by default), and the worst case.
* :func:`front_indicators` - HV, GD+, IGD+ (``milpdesign.decisions.indicators``) of the fronts with and
  without some planners, jointly normalised, against the front with all planners.
* :func:`fastest`, :func:`cheapest` - the extreme designs of a front.
* :func:`budget_table` - for each cost budget, the fastest homogeneous design (one robot type)
  against the fastest heterogeneous one (two or more types) among all admissible designs.
* :func:`compare` - all of the above for one table, as one :class:`HeterogeneityComparison`;
  :func:`study_comparison` builds the table of a study's first task from the store and compares
  the paper's planners (``simulation.planners.PAPER_PLANNERS``) with the study's other planners.

Fronts are solved by exact enumeration (``milpdesign.solvers.enumeration``): identical to the MILP's
(cross-validated in the test suite) and the fastest of the three solvers (docs/performance.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from simulation.planners import PAPER_PLANNERS

from milpdesign.decisions.indicators import indicator_table
from milpdesign.model.catalog import Catalog
from milpdesign.model.front import Front, FrontPoint
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import Constraints, DesignProblem
from milpdesign.model.study import Study
from milpdesign.solvers.enumeration import candidate_points, solve_enumerate
from milpdesign.tables.design_table import build_design_table

SLOWER_TOLERANCE = 0.01  # a row counts as slower than a sub-fleet beyond this relative margin


def fleet_label_of_row(row, robot_types=None) -> str:
    """'2 aerial_m V1 + 1 ground V2' for a design-table row (types with n = 0 omitted);
    ``robot_types`` default: the row's (every ``n_<type>`` column)."""
    if robot_types is None:
        robot_types = [c[2:] for c in row if c.startswith("n_")]
    return " + ".join(f"{int(row[f'n_{t}'])} {t} {row[f'actuation_{t}']}" for t in robot_types
                      if int(row[f"n_{t}"]) > 0)


def subfleet_ratios(table: pd.DataFrame, robot_types=None) -> pd.DataFrame:
    """Per row with at least one sub-fleet row (same planner): the fastest sub-fleet and the ratio.

    Columns: planner, fleet, time_s, subfleet, subfleet_time_s, ratio (time_s / subfleet_time_s;
    inf when the row is infeasible and a sub-fleet is not; NaN when no sub-fleet is feasible).
    O(rows^2 x types) per planner, vectorised. ``robot_types`` default: the table's.
    """
    if robot_types is None:
        robot_types = [c[2:] for c in table.columns if c.startswith("n_")]
    out = []
    for planner, group in table.groupby("planner", sort=False):
        counts = group[[f"n_{t}" for t in robot_types]].to_numpy(int)
        variants = group[[f"actuation_{t}" for t in robot_types]].to_numpy(str)
        times = np.where(group["feasible"].to_numpy(bool), group["time_s"].to_numpy(float), np.inf)
        # sub[i, k]: row k is a sub-fleet of row i
        fewer = counts[None, :, :] <= counts[:, None, :]
        same_variant = (counts[None, :, :] == 0) | (variants[None, :, :] == variants[:, None, :])
        sub = np.all(fewer & same_variant, axis=2) & (counts.sum(axis=1)[None, :] < counts.sum(axis=1)[:, None])
        labels = [fleet_label_of_row(r, robot_types) for r in group.to_dict("records")]
        for i in np.flatnonzero(sub.any(axis=1)):
            candidates = np.flatnonzero(sub[i])
            k = candidates[np.argmin(times[candidates])]
            ratio = math.nan if math.isinf(times[k]) else times[i] / times[k]
            out.append({"planner": planner, "fleet": labels[i], "time_s": float(times[i]),
                        "subfleet": labels[k], "subfleet_time_s": float(times[k]), "ratio": float(ratio)})
    return pd.DataFrame(out, columns=["planner", "fleet", "time_s", "subfleet", "subfleet_time_s", "ratio"])


def slower_summary(ratios: pd.DataFrame, tolerance: float = SLOWER_TOLERANCE) -> list[dict]:
    """Per planner (table order): rows with a sub-fleet, rows slower than one by more than
    ``tolerance``, their share, and the worst finite ratio with its fleets."""
    summary = []
    for planner, group in ratios.groupby("planner", sort=False):
        slower = group["ratio"] > 1.0 + tolerance
        finite = group[np.isfinite(group["ratio"])]
        worst = finite.loc[finite["ratio"].idxmax()] if len(finite) else None
        summary.append({"planner": planner, "rows": len(group), "slower": int(slower.sum()),
                        "share": float(slower.mean()) if len(group) else 0.0,
                        "infeasible_with_feasible_subfleet": int(np.isinf(group["ratio"]).sum()),
                        "worst_ratio": float(worst["ratio"]) if worst is not None else math.nan,
                        "worst_fleet": "" if worst is None else worst["fleet"],
                        "worst_time_s": math.nan if worst is None else float(worst["time_s"]),
                        "worst_subfleet": "" if worst is None else worst["subfleet"],
                        "worst_subfleet_time_s": math.nan if worst is None else float(worst["subfleet_time_s"])})
    return summary


def front_indicators(fronts: dict[str, Front], reference_key: str) -> list[dict]:
    """HV, GD+, IGD+ of each front against ``fronts[reference_key]``, jointly normalised."""
    return indicator_table({name: f.values() for name, f in fronts.items()}, reference_key)


def fastest(front: Front) -> FrontPoint:
    """The front's fastest design (ties: cheapest, then least energy)."""
    return min(front.points, key=lambda p: (p.time_s, p.cost_usd, p.energy_wh))


def cheapest(front: Front) -> FrontPoint:
    """The front's cheapest design (ties: fastest, then least energy)."""
    return min(front.points, key=lambda p: (p.cost_usd, p.time_s, p.energy_wh))


def n_types(point: FrontPoint) -> int:
    """How many robot types the design uses (1: homogeneous)."""
    return sum(1 for d in point.types.values() if d.count > 0)


def budget_table(points: list[FrontPoint], budgets_usd) -> list[dict]:
    """For each cost budget: the fastest homogeneous and the fastest heterogeneous design costing
    at most the budget (None when there is none), and which is faster."""
    rows = []
    for budget in budgets_usd:
        within = [p for p in points if p.cost_usd <= budget]
        homo = [p for p in within if n_types(p) == 1]
        hetero = [p for p in within if n_types(p) > 1]
        best = {name: min(group, key=lambda p: (p.time_s, p.cost_usd), default=None)
                for name, group in (("homogeneous", homo), ("heterogeneous", hetero))}
        h, m = best["homogeneous"], best["heterogeneous"]
        if h is None and m is None:
            winner = ""
        elif m is None or (h is not None and h.time_s <= m.time_s):
            winner = "homogeneous"
        else:
            winner = "heterogeneous"
        rows.append({"budget_usd": float(budget), "homogeneous": h, "heterogeneous": m, "winner": winner})
    return rows


def cost_budgets(front: Front, n: int = 8) -> list[float]:
    """``n`` budgets spaced geometrically from the front's cheapest to its dearest design
    (rounded to 10 USD, distinct)."""
    costs = [p.cost_usd for p in front.points]
    grid = np.geomspace(min(costs), max(costs), n)
    return sorted({float(math.ceil(c / 10.0) * 10.0) for c in grid})


@dataclass(frozen=True)
class HeterogeneityComparison:
    """Everything the heterogeneity report section shows, as plain values."""

    paper_planners: tuple[str, ...]
    new_planners: tuple[str, ...]
    fronts: dict  # "paper planners" / "all planners" -> Front
    indicators: list[dict]
    slower: list[dict]  # slower_summary over every planner of the table
    budgets: list[dict]  # budget_table over all planners


def compare(table: pd.DataFrame, catalog: Catalog, constraints: Constraints, new_planners) -> HeterogeneityComparison:
    """Fronts with and without ``new_planners``, sub-fleet ratios and the budget table for one
    design table under ``constraints`` (the study's main design space)."""
    planners = tuple(constraints.planners or dict.fromkeys(table["planner"]))
    new = tuple(p for p in planners if p in set(new_planners))
    paper = tuple(p for p in planners if p not in new)
    problems = {"paper planners": DesignProblem(table, catalog, replace(constraints, planners=paper)),
                "all planners": DesignProblem(table, catalog, replace(constraints, planners=planners))}
    fronts = {name: solve_enumerate(problem, OBJECTIVES) for name, problem in problems.items()}
    _, points = candidate_points(problems["all planners"])
    return HeterogeneityComparison(
        paper_planners=paper, new_planners=new, fronts=fronts,
        indicators=front_indicators(fronts, "all planners"),
        slower=slower_summary(subfleet_ratios(table)),
        budgets=budget_table(points, cost_budgets(fronts["all planners"])))


def study_comparison(study: Study, catalog: Catalog, store) -> HeterogeneityComparison:
    """:func:`compare` on the design table of the study's first task (runs read from ``store``)."""
    table = build_design_table(study, study.tasks[0], catalog, store)
    return compare(table, catalog, study.constraints, [p for p in study.planners if p not in PAPER_PLANNERS])
