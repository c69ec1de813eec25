"""What each side constraint costs: the front without them, with each alone and with all of them.

For a study with ``[constraints]`` (model.side_constraints) the first task's design table is solved
again under four kinds of constraint sets: none (the unconstrained front), each constraint alone,
and all together (the study's front). Each is summarised by the designs a reader picks (the knee
of time against cost, and the fastest design) and what they cost in USD and seconds against the
unconstrained front. Values only: report.side_constraints_section formats them.

Which solver (``SOLVERS``): a set without a coupled constraint by the row model ("milp", as the
study's front); a set with one by the enumeration ("enumerate": each row priced by its least-cost
battery assignment, row_design.exact_row_objectives, then the nondominated filter), which is exact
for any constraint set, and gives the same front design by design as the structured model
(solvers.pyomo_model, which solves the study's own front; tests/decisions/test_side_costs.py checks the two
on cs1-logistics-like tables). With a results-store folder every front is remembered like the
study's (decisions.solve_memo.solve: ``solved.json``, keyed by the problem's digest, the solver
and the solver code), so a warm run solves none of them again.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd

from milpdesign.decisions import solve_memo
from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import NoDesignError
from milpdesign.model.front import Front, FrontPoint
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import Constraints, DesignProblem
from milpdesign.model.side_constraints import SideConstraints
from milpdesign.solvers import solve


@dataclass(frozen=True)
class ConstrainedFront:
    """One constraint set's front, or the reason no design meets it."""

    label: str  # "none", a constraint's line (e.g. "max_fleet_mass_kg = 40") or "all"
    side: SideConstraints
    front: Front | None
    reason: str  # why no design exists ("" when the front has points)
    solve_s: float
    model: str  # which path solved it: "row model" or "enumeration" (SOLVERS)

    @property
    def knee(self) -> FrontPoint | None:
        return self.front.knee() if self.front else None

    @property
    def fastest(self) -> FrontPoint | None:
        return self.front.fastest() if self.front else None


@dataclass(frozen=True)
class SideCosts:
    """The unconstrained front, one per constraint alone and the study's own (all together)."""

    unconstrained: ConstrainedFront
    alone: tuple[ConstrainedFront, ...]
    together: ConstrainedFront


# whether a constraint set has a coupled constraint -> (solver, the path's name in the report)
SOLVERS = {False: ("milp", "row model"), True: ("enumerate", "enumeration")}


def _solve(label: str, table: pd.DataFrame, catalog: Catalog, constraints: Constraints, side: SideConstraints,
           folder: Path | None) -> ConstrainedFront:
    problem = DesignProblem(table, catalog, replace(constraints, side=side))
    solver, model = SOLVERS[bool(side.coupled)]
    tick = time.perf_counter()
    try:
        if folder is None:
            front = solve(problem, solver)
            return ConstrainedFront(label, side, front, "", time.perf_counter() - tick, model)
        front, solve_s = solve_memo.solve(folder, problem, solver, OBJECTIVES)
        return ConstrainedFront(label, side, front, "", solve_s, model)
    except NoDesignError as exc:
        return ConstrainedFront(label, side, None, str(exc), time.perf_counter() - tick, model)


def side_costs(table: pd.DataFrame, catalog: Catalog, constraints: Constraints,
               folder: Path | None = None) -> SideCosts:
    """The fronts of SideCosts on one design table (the study's first task) under ``constraints``;
    remembered in the results-store folder ``folder`` (decisions.solve_memo) when given. A
    remembered front's solve_s is the seconds its solve took."""
    side = constraints.side
    lines = dict(zip(side.names(), side.describe()))
    alone = tuple(_solve(lines[name], table, catalog, constraints, side.only(name), folder) for name in side.names())
    return SideCosts(_solve("none", table, catalog, constraints, SideConstraints(), folder), alone,
                     _solve("all", table, catalog, constraints, side, folder))
