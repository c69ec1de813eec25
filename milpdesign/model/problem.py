"""The design problem every solver reads: a design table, the catalog and the constraints.

Design table (a pandas DataFrame, one row per (planner, fleet) simulated for a task):

    planner                  AGD | DARP | MRTA
    n_<type>                 robots of that type in the fleet (0..)
    actuation_<type>         actuation variant of that type ("" when n_<type> = 0)
    feasible                 True when the fleet meets the task with its full trajectories
    time_s                   least mission time budget tau meeting the task (inf if infeasible)
    energy_wh_<type>         energy each robot of that type needs at tau (max over its robots and
                             over the maps of the task; 0 when n_<type> = 0)
    reason                   why a row is infeasible ("" when feasible)

for <type> in the catalog's robot types (``Catalog.robot_types``; the paper's: aerial_m, aerial_l,
ground). The MILP, the antichain solver and the enumeration all
read exactly this table; the tabulation (milpdesign.tables.design_table) writes it.

Constraints are the study's fleet limits plus optional budgets and side constraints
(model.side_constraints: battery, mass and count limits). Solvers impose them as constraints on
the same table (the Case Study II and III baselines are constraint sets, not code paths).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pandas as pd

from milpdesign.model.catalog import PAPER_ROBOT_TYPES, Catalog
from milpdesign.model.objectives import BUDGETS
from milpdesign.model.side_constraints import SideConstraints


def design_table_columns(robot_types: Sequence[str] = PAPER_ROBOT_TYPES) -> list[str]:
    """The columns of a design table over ``robot_types`` (a catalog's ``robot_types``; the
    default is the bundled catalog's)."""
    cols = ["planner"]
    for t in robot_types:
        cols += [f"n_{t}", f"actuation_{t}"]
    cols += ["feasible", "time_s"] + [f"energy_wh_{t}" for t in robot_types] + ["reason"]
    return cols


@dataclass(frozen=True)
class Constraints:
    """Which designs are admissible. ``None`` means unconstrained."""

    max_per_type: dict = field(default_factory=dict)  # type -> max count
    max_total: int | None = None
    allowed_types: tuple[str, ...] | None = None
    fixed_actuation: dict = field(default_factory=dict)  # type -> variant
    fixed_planner: str | None = None
    planners: tuple[str, ...] | None = None
    homogeneous: bool = False  # at most one robot type in the fleet
    max_cost_usd: float | None = None
    max_energy_wh: float | None = None
    max_time_s: float | None = None
    side: SideConstraints = SideConstraints()  # the study's [constraints] (model.side_constraints)

    def with_budgets(self, **budgets: float | None) -> Constraints:
        """These constraints with the budgets given by name (max_cost_usd, max_energy_wh,
        max_time_s; None: no budget) replaced, the others kept."""
        changes: dict[str, Any] = dict(budgets)  # replace() checks the names against the fields
        return replace(self, **changes)


@dataclass(frozen=True)
class DesignProblem:
    table: pd.DataFrame
    catalog: Catalog
    constraints: Constraints = Constraints()
    robot_types: tuple[str, ...] = ()  # empty (or None): the catalog's

    def __post_init__(self) -> None:
        if not self.robot_types:
            object.__setattr__(self, "robot_types", self.catalog.robot_types)
        missing = [c for c in design_table_columns(self.robot_types) if c not in self.table.columns]
        if missing:
            raise ValueError(f"design table lacks column(s) {', '.join(missing)}")


def row_admissible(row: Mapping[str, Any] | pd.Series, constraints: Constraints,
                   robot_types: Sequence[str] | None = None) -> bool:
    """Fleet limits of ``constraints`` on one design-table row (budgets excluded).

    The reference semantics; limit_exclusions is its vectorised form (used by the enumeration and
    for the MILP's limit constraints), checked against it by the tests. ``robot_types`` default: the
    row's (every ``n_<type>`` column).
    """
    if not row["feasible"] or not math.isfinite(row["time_s"]):
        return False
    if robot_types is None:
        robot_types = [c[2:] for c in row.keys() if c.startswith("n_")]  # noqa: SIM118 (a Series iterates values)
    counts = {t: int(row[f"n_{t}"]) for t in robot_types}
    if constraints.fixed_planner is not None and row["planner"] != constraints.fixed_planner:
        return False
    if constraints.planners is not None and row["planner"] not in constraints.planners:
        return False
    if constraints.max_total is not None and sum(counts.values()) > constraints.max_total:
        return False
    if constraints.homogeneous and sum(1 for n in counts.values() if n > 0) > 1:
        return False
    for t, n in counts.items():
        if n == 0:
            continue
        if constraints.allowed_types is not None and t not in constraints.allowed_types:
            return False
        if t in constraints.max_per_type and n > constraints.max_per_type[t]:
            return False
        if t in constraints.fixed_actuation and row[f"actuation_{t}"] != constraints.fixed_actuation[t]:
            return False
    return True


def _apart(a: float, b: float) -> tuple[str, str]:
    """``a`` and ``b`` with one decimal, or as many more as it takes to tell them apart."""
    digits = next((d for d in range(1, 16) if f"{a:.{d}f}" != f"{b:.{d}f}"), 16)
    return f"{a:.{digits}f}", f"{b:.{digits}f}"


def limit_exclusions(problem: DesignProblem) -> dict[str, np.ndarray]:
    """Per fleet limit of ``problem.constraints``, the mask of design-table rows it excludes.

    The vectorised form of row_admissible's fleet limits (simulated feasibility and budgets are
    not limits): a row is admissible iff it is feasible and no mask holds it. Names: planner_limit,
    max_total, homogeneous, allowed_types, max_per_type_<t>, fixed_actuation_<t>; only limits
    that are set appear, then the row-separable count side constraints (SideConstraints.row_exclusions).
    O(R * types).
    """
    table, cons = problem.table, problem.constraints
    counts = {t: np.asarray(table[f"n_{t}"], dtype=float) for t in problem.robot_types}
    present = {t: n > 0 for t, n in counts.items()}
    out = {}
    allowed = None
    if cons.fixed_planner is not None:
        allowed = {cons.fixed_planner}
    if cons.planners is not None:
        allowed = set(cons.planners) & (allowed if allowed is not None else set(cons.planners))
    if allowed is not None:
        out["planner_limit"] = ~table["planner"].isin(allowed).to_numpy()
    if cons.max_total is not None:
        out["max_total"] = sum(counts.values()) > cons.max_total
    if cons.homogeneous:
        out["homogeneous"] = sum(p.astype(int) for p in present.values()) > 1
    if cons.allowed_types is not None:
        out["allowed_types"] = np.zeros(len(table), dtype=bool)
        for t in problem.robot_types:
            if t not in cons.allowed_types:
                out["allowed_types"] |= present[t]
    for t, n_max in cons.max_per_type.items():
        if t in counts:
            out[f"max_per_type_{t}"] = counts[t] > n_max
    for t, variant in cons.fixed_actuation.items():
        if t in counts:
            out[f"fixed_actuation_{t}"] = present[t] & (table[f"actuation_{t}"].astype(str).to_numpy() != variant)
    out.update(cons.side.row_exclusions(table, problem.catalog, problem.robot_types))
    return out


def explain_infeasibility(problem: DesignProblem) -> str:
    """Why no design meets the task under ``problem.constraints``: one line for NoDesignError.

    Checks in the order the solvers' constraints bite: simulated feasibility (the table's reason
    column, most common first), the fleet limits (row_admissible), the battery mass limit (the
    least energy each blocking type/variant needs vs. what its lightest battery allows), the
    budgets (each alone, then together). O(R * types * batteries).
    """
    from collections import Counter

    from milpdesign.model.resources import InfeasibleRobot, battery_mass_budget_kg, design_robot

    table, cons, catalog = problem.table, problem.constraints, problem.catalog
    if len(table) == 0:
        return "the design table is empty"
    records = table.to_dict("records")
    simulated = [r for r in records if r["feasible"] and math.isfinite(float(r["time_s"]))]
    if not simulated:
        reasons = Counter(str(r["reason"]) or "infeasible (no reason given)" for r in records)
        listed = "; ".join(f"{reason} ({count} fleet{'s' * (count > 1)})" for reason, count in reasons.most_common())
        return f"no fleet reaches the task: {listed}"
    admissible = [r for r in records if row_admissible(r, cons, problem.robot_types)]
    if not admissible:
        return (f"the constraints exclude every simulated fleet ({len(simulated)} fleets reach the task, "
                f"none meets the fleet limits)")
    if cons.side:
        from milpdesign.model.side_constraints import explain_side_infeasibility

        reason = explain_side_infeasibility(problem, admissible)
        if reason:
            return reason
    needs: dict[tuple[str, str], float] = {}  # (type, variant) -> least energy it blocks at
    points = []
    for r in admissible:
        cost_usd = energy_wh = 0.0
        blocked = False
        for t in problem.robot_types:
            n = int(r[f"n_{t}"])
            if n == 0:
                continue
            key, e = (t, str(r[f"actuation_{t}"])), float(r[f"energy_wh_{t}"])
            try:
                cost_usd += n * design_robot(catalog, key[0], key[1], e).cost_usd
                energy_wh += n * e
            except InfeasibleRobot:
                needs[key] = min(needs.get(key, math.inf), e)
                blocked = True
        if not blocked:
            points.append({"cost_usd": cost_usd, "energy_wh": energy_wh, "time_s": float(r["time_s"])})
    if not points:
        rho = max(b.rho_wh_per_kg for b in catalog.batteries)
        lightest = next(b.technology for b in catalog.batteries if b.rho_wh_per_kg == rho)
        apart = {(t, v): _apart(e, rho * max(battery_mass_budget_kg(catalog, t, v), 0.0))
                 for (t, v), e in needs.items()}
        listed = "; ".join(f"{t} {v} needs {apart[t, v][0]} Wh, the lightest battery ({lightest}) allows "
                           f"{apart[t, v][1]} Wh" for (t, v), e in sorted(needs.items(), key=lambda kv: kv[1]))
        return f"every battery too heavy: {listed}"
    budgets = [(name, objective, getattr(cons, name)) for objective, name in BUDGETS.items()
               if getattr(cons, name) is not None]
    for name, objective, budget in budgets:
        least = min(p[objective] for p in points)
        if least > budget:
            return f"budget {name} = {budget:g} excludes every design (the least {objective} is {least:.6g})"
    if budgets and not any(all(p[o] <= b for _, o, b in budgets) for p in points):
        listed = ", ".join(f"{name} = {budget:g}" for name, _, budget in budgets)
        return f"the budgets {listed} together exclude every design"
    return "no design meets the task under the constraints"
