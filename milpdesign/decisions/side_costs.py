"""What each side constraint costs: the front without them, with each alone and with all of them.

For a study with ``[constraints]`` (model.side_constraints) the first task's design table is solved
again under four kinds of constraint sets: none (the unconstrained front), each constraint alone,
and all together (the study's front). Each is summarised by the designs a reader picks (the knee
of time against cost, and the fastest design) and what they cost in USD and seconds against the
unconstrained front. Values only: report.side_constraints_section formats them.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import pandas as pd

from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import NoDesignError
from milpdesign.model.front import Front, FrontPoint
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
    model: str  # "row model" or "structured model": which path solved it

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


def _solve(label: str, table: pd.DataFrame, catalog: Catalog, constraints: Constraints,
           side: SideConstraints) -> ConstrainedFront:
    problem = DesignProblem(table, catalog, replace(constraints, side=side))
    tick = time.perf_counter()
    model = "structured model" if side.coupled else "row model"
    try:
        front = solve(problem, "milp")
        return ConstrainedFront(label, side, front, "", time.perf_counter() - tick, model)
    except NoDesignError as exc:
        return ConstrainedFront(label, side, None, str(exc), time.perf_counter() - tick, model)


def side_costs(table: pd.DataFrame, catalog: Catalog, constraints: Constraints) -> SideCosts:
    """The fronts of SideCosts on one design table (the study's first task) under ``constraints``."""
    side = constraints.side
    lines = dict(zip(side.names(), side.describe()))
    alone = tuple(_solve(lines[name], table, catalog, constraints, side.only(name)) for name in side.names())
    return SideCosts(_solve("none", table, catalog, constraints, SideConstraints()), alone,
                     _solve("all", table, catalog, constraints, side))



