"""What a study report says, as values: picks on a front, counts, lists, contrasts and the
catalog's capabilities.

Every function here is pure (fronts, design tables, the study and the catalog in; numbers, lists,
frames and small frozen dataclasses out) so that each statement of a report can be unit-tested on
hand-made fronts. ``milpdesign.report.study_report`` only formats these values into Markdown.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from milpdesign.model.catalog import Catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.front import Front, FrontPoint
from milpdesign.model.objectives import nondominated_mask
from milpdesign.model.study import Comparison, Study, Task, enumerate_fleets

NEAR_FASTEST_SLACK = 0.25  # "near-fastest": the cheapest design within 25 % of the fastest time


# --- designs and fleets ------------------------------------------------------------------------

def design_key(point: FrontPoint) -> tuple:
    """Planner and fleet: the discrete design (batteries follow from it)."""
    return (point.planner, point.fleet)


# --- the main front ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Span:
    low: float
    high: float


def span(points, key: str) -> Span:
    values = [getattr(p, key) for p in points]
    return Span(min(values), max(values))


@dataclass(frozen=True)
class Picks:
    """Four designs worth naming on a front (they may coincide on a small front)."""

    cheapest: FrontPoint
    fastest: FrontPoint
    knee: FrontPoint
    near_fastest: FrontPoint

    def as_dict(self) -> dict[str, FrontPoint]:
        return {"cheapest": self.cheapest, "fastest": self.fastest, "knee": self.knee,
                "near-fastest": self.near_fastest}


def picks(front: Front) -> Picks:
    """Cheapest, fastest, the knee of the time-cost trade-off (``Front.knee``) and the cheapest
    design within 25 % of the fastest time: the front's own picks."""
    if not front.points:
        raise ValueError("an empty front has no picks")
    fastest = front.fastest()
    return Picks(front.cheapest(), fastest, front.knee(),
                 front.cheapest(max_time_s=(1 + NEAR_FASTEST_SLACK) * fastest.time_s))


def design_space_mask(table: pd.DataFrame, study: Study, catalog: Catalog) -> pd.Series:
    """Rows of a design table inside the study's main design space (its [fleet] limits and planners).

    A study's table also holds the fleets only its comparisons admit (Case Study III: ground up to
    9); the co-design front reads only the rows this mask keeps.
    """
    fleets = set(enumerate_fleets(study.constraints, catalog))
    planners = set(study.constraints.planners or study.planners)
    if study.constraints.fixed_planner is not None:
        planners = {study.constraints.fixed_planner}
    return pd.Series([r["planner"] in planners and Fleet.from_row(r) in fleets for r in table.to_dict("records")],
                     index=table.index, dtype=bool)


@dataclass(frozen=True)
class TradeoffSummary:
    """The main front of a task in numbers."""

    table_rows: int  # every row of the task's design table (comparisons' fleets included)
    space_rows: int  # rows inside the main design space
    feasible_rows: int  # of those, rows that meet the task
    points: int
    cost_usd: Span
    energy_wh: Span
    time_s: Span
    planners: tuple[tuple[str, int], ...]  # planner -> designs on the front, most first
    picks: Picks


def tradeoff_summary(front: Front, table: pd.DataFrame, study: Study, catalog: Catalog) -> TradeoffSummary:
    inside = design_space_mask(table, study, catalog)
    counts = pd.Series([p.planner for p in front.points]).value_counts()
    planners = tuple(sorted(((str(k), int(v)) for k, v in counts.items()), key=lambda kv: (-kv[1], kv[0])))
    return TradeoffSummary(len(table), int(inside.sum()), int((inside & table["feasible"].astype(bool)).sum()),
                           len(front.points), span(front.points, "cost_usd"), span(front.points, "energy_wh"),
                           span(front.points, "time_s"), planners, picks(front))


# --- comparisons -------------------------------------------------------------------------------

def dominated_count(a: np.ndarray, b: np.ndarray) -> int:
    """How many rows of ``a`` some row of ``b`` dominates (minimised; any number of columns)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if not len(a) or not len(b):
        return 0
    le = np.all(b[None, :, :] <= a[:, None, :], axis=2)
    lt = np.any(b[None, :, :] < a[:, None, :], axis=2)
    return int(np.any(le & lt, axis=1).sum())


def projected_front(front: Front, keys: tuple[str, str]) -> np.ndarray:
    """The 2-objective nondominated subset of ``front`` projected on ``keys``."""
    vals = np.array([[getattr(p, k) for k in keys] for p in front.points], float).reshape(-1, 2)
    return vals[nondominated_mask(vals)] if len(vals) else vals


@dataclass(frozen=True)
class ComparisonSummary:
    name: str
    points: int
    shared: int  # designs also on the co-design front
    dominated: int  # points strictly dominated by some co-design point
    time_s: Span | None
    cost_usd: Span | None
    restriction: bool  # every design it admits is in the main design space
    fleets_outside: int  # fleets it admits that the main design space does not
    planners_outside: tuple[str, ...]  # planners it admits that the main design space does not


def comparison_summary(study: Study, catalog: Catalog, comparison: Comparison, front: Front,
                       co_front: Front) -> ComparisonSummary:
    co_keys = {design_key(p) for p in co_front.points}
    main = set(enumerate_fleets(study.constraints, catalog))
    outside = [f for f in enumerate_fleets(comparison.constraints, catalog) if f not in main]
    c = comparison.constraints
    theirs = {c.fixed_planner} if c.fixed_planner is not None else set(c.planners or study.planners)
    extra = tuple(sorted(theirs - set(study.constraints.planners or study.planners)))
    has = bool(front.points)
    return ComparisonSummary(comparison.name, len(front.points), sum(design_key(p) in co_keys for p in front.points),
                             dominated_count(front.values(), co_front.values()),
                             span(front.points, "time_s") if has else None,
                             span(front.points, "cost_usd") if has else None,
                             study.is_restriction(comparison, catalog), len(outside), extra)


@dataclass(frozen=True)
class PlaneCount:
    """One comparison front against the co-design front in one 2-objective plane."""

    plane: tuple[str, str]
    name: str
    points: int  # the comparison's 2-D front
    dominated: int  # of those, dominated by the co-design 2-D front
    co_points: int
    co_dominated: int  # co-design 2-D points the comparison dominates


def plane_counts(co_front: Front, fronts: dict[str, Front], planes) -> list[PlaneCount]:
    out = []
    for plane in planes:
        co = projected_front(co_front, plane)
        for name, front in fronts.items():
            other = projected_front(front, plane)
            out.append(PlaneCount(tuple(plane), name, len(other), dominated_count(other, co), len(co),
                                  dominated_count(co, other)))
    return out


@dataclass(frozen=True)
class TypeContrast:
    """Catalog figures of the robot types a comparison keeps against those it excludes.

    ``cheaper_energy`` / ``cheaper_sweep`` say which side ("kept" or "excluded") is better on every
    variant (its whole range below the other's), or None when the ranges overlap.
    """

    name: str
    kept: tuple[str, ...]
    excluded: tuple[str, ...]
    wh_per_ha_kept: Span
    wh_per_ha_excluded: Span
    usd_per_sweep_kept: Span
    usd_per_sweep_excluded: Span
    cheaper_energy: str | None
    cheaper_sweep: str | None


def _which_lower(kept: Span, excluded: Span) -> str | None:
    if kept.high < excluded.low:
        return "kept"
    if excluded.high < kept.low:
        return "excluded"
    return None


def type_contrast(comparison: Comparison, catalog: Catalog) -> TypeContrast | None:
    """Why a type-restricted comparison trades differently; None when it excludes no catalog type."""
    allowed = comparison.constraints.allowed_types
    if allowed is None:
        return None
    kept = tuple(t for t in catalog.robot_types if t in allowed)
    excluded = tuple(t for t in catalog.robot_types if t not in allowed)
    if not kept or not excluded:
        return None
    caps = robot_capabilities_frame(catalog)
    inside = caps["robot"].str.split().str[0].isin(kept)

    def rng(col, mask):
        return Span(float(caps.loc[mask, col].min()), float(caps.loc[mask, col].max()))
    wk, we = rng("Wh per ha", inside), rng("Wh per ha", ~inside)
    uk, ue = rng("USD per m²/s", inside), rng("USD per m²/s", ~inside)
    return TypeContrast(comparison.name, kept, excluded, wk, we, uk, ue, _which_lower(wk, we), _which_lower(uk, ue))


# --- several tasks -----------------------------------------------------------------------------

def only_under_last(fronts: dict[str, Front]) -> list[FrontPoint]:
    """Designs (planner and fleet) on the last task's front and on no other task's front, by cost."""
    names = list(fronts)
    seen = {design_key(p) for t in names[:-1] for p in fronts[t].points}
    return sorted((p for p in fronts[names[-1]].points if design_key(p) not in seen),
                  key=lambda p: (p.cost_usd, p.time_s, p.energy_wh))


def combines_other_tasks(tasks: tuple[Task, ...]) -> bool:
    """True when the last task asks exactly for every requirement of the other tasks (one fleet for all)."""
    if len(tasks) < 3:
        return False
    others = {r for t in tasks[:-1] for r in t.requirements}
    return set(tasks[-1].requirements) == others


def fastest_planners(table: pd.DataFrame) -> dict[Fleet, str]:
    """Per fleet that meets the task, the planner with the least mission time (ties: table order)."""
    ok = table[table["feasible"].astype(bool)]
    best = {}
    for _, row in ok.sort_values("time_s", kind="stable").iterrows():
        best.setdefault(Fleet.from_row(row), str(row["planner"]))
    return best


@dataclass(frozen=True)
class PlannerSwitch:
    fleet: Fleet
    first: tuple[str, ...]  # its planners on the first task's front, in front order
    second: tuple[str, ...]  # its planners on the second task's front (none in common with ``first``)


def fastest_planner_switches(first: pd.DataFrame, second: pd.DataFrame) -> tuple[int, int]:
    """(fleets meeting both tasks, of those the ones whose fastest planner differs)."""
    a, b = fastest_planners(first), fastest_planners(second)
    common = set(a) & set(b)
    return len(common), sum(a[f] != b[f] for f in common)


def front_planner_switches(first: Front, second: Front) -> list[PlannerSwitch]:
    """Fleets on both fronts with no planner in common (a fleet may hold several points, with several
    planners, on one front), in the first front's order."""
    a, b = {}, {}
    for front, planners in ((first, a), (second, b)):
        for p in front.points:
            fleet_planners = planners.setdefault(p.fleet, [])
            if p.planner not in fleet_planners:
                fleet_planners.append(p.planner)
    out = []
    for fleet, pa in a.items():
        pb = b.get(fleet)
        if pb and not set(pa) & set(pb):
            out.append(PlannerSwitch(fleet, tuple(pa), tuple(pb)))
    return out


# --- the worked example ------------------------------------------------------------------------

def example_design(front: Front) -> FrontPoint:
    """The front design shown in the planner and trajectory figures: the one mixing the most robot
    types, then with the fewest robots (a readable figure), then the cheapest."""
    if not front.points:
        raise ValueError("an empty front has no example design")
    return min(front.points, key=lambda p: (-len(p.fleet.groups), p.fleet.size, p.cost_usd, p.time_s))


def example_map(study: Study) -> str:
    """The map the worked example runs on: the first task's first map (the main front's task)."""
    return study.tasks[0].requirements[0].map


def example_coverage_target(study: Study) -> float | None:
    """The first task's coverage threshold on the example map (None when it asks for detection only)."""
    return next((r.coverage for r in study.tasks[0].requirements
                 if r.map == example_map(study) and r.coverage is not None), None)


def example_fleet(study: Study, catalog: Catalog) -> Fleet:
    """Without a front: the study fleet mixing the most types with the fewest robots (first in the
    study's enumeration, so the catalog's first variants)."""
    fleets = enumerate_fleets(study.constraints, catalog)
    if not fleets:
        raise ValueError(f"{study.path}: the design space holds no fleet")
    return min(fleets, key=lambda f: (-len(f.groups), f.size))


# --- the catalog ---------------------------------------------------------------------------------

def robot_capabilities_frame(catalog: Catalog) -> pd.DataFrame:
    """What each (type, variant) brings at cruise: the numbers behind most trade-offs on a front.

    Sweep rate 2 r_s v_max, cruise power P_idle + P_req + c_vel v_max^2, energy per hectare swept,
    module cost per unit sweep rate, and the largest battery the mass limit allows (best rho).
    """
    from milpdesign.model.resources import battery_mass_budget_kg

    best_rho = max(b.rho_wh_per_kg for b in catalog.batteries)
    rows = []
    for a in catalog.actuation:
        s = catalog.sensing_module(a.robot_type)
        sweep_m2ps = 2 * s.sensing_radius_m * a.v_max_mps
        power_w = a.p_idle_w + s.p_req_w + a.c_vel_ws2_per_m2 * a.v_max_mps ** 2
        rows.append({"robot": f"{a.robot_type} {a.variant}", "sweep (m²/s)": sweep_m2ps, "cruise power (W)": power_w,
                     "Wh per ha": power_w / sweep_m2ps * 1e4 / 3600,
                     "modules (USD)": a.cost_usd + s.cost_usd,
                     "USD per m²/s": (a.cost_usd + s.cost_usd) / sweep_m2ps,
                     "max battery (Wh)": battery_mass_budget_kg(catalog, a.robot_type, a.variant) * best_rho})
    return pd.DataFrame(rows)
