"""The design a design-table row realises, in closed form, and its objectives for every row at once.

For one row every discrete choice is fixed except the batteries, and for those the least-cost
design is closed-form (resources.design_robot: C_t = E_t, cheapest mass-feasible technology, ties
cost -> mass -> catalog order). ``row_point`` builds that design for one row; ``row_objectives``
computes the objectives of every row with numpy, in the same floating-point operations in the
same order as row_point (so the values are bit-identical and can be compared exactly with the
points the solvers return); ``candidate_mask`` says which rows are designs the problem admits.

Side constraints (model.side_constraints): the per-battery limits are folded in (a technology
counts only where its battery of C = E meets them); the count limits are row filters
(problem.limit_exclusions). The coupled ones (one technology, fleet mass) have no per-type closed
form: row_point then takes the least-cost assignment by enumeration (least_cost_batteries),
row_objectives' cost is only a lower bound, and ``exact_row_objectives`` prices every row
exactly (``least_cost_usd``: every (row, technology per type) at once, bit for bit
least_cost_batteries' cost), which makes the enumeration exact under them. The structured model
(solvers.pyomo_model) states the same problem as a MILP; solvers.epsilon_sweep sweeps it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from milpdesign.model.front import FrontPoint, TypeDesign, evaluate_design
from milpdesign.model.objectives import BUDGETS, OBJECTIVES
from milpdesign.model.problem import DesignProblem, limit_exclusions
from milpdesign.model.resources import MASS_TOLERANCE, InfeasibleRobot, battery_mass_budget_kg, design_robot
from milpdesign.model.side_constraints import FLEET_MASS_TOLERANCE, least_cost_batteries, row_robots


def row_point(problem: DesignProblem, row: int, batteries: dict[str, str] | None = None) -> FrontPoint:
    """The design realised by design-table row position ``row``: C_t = E_t, least-cost battery.

    ``batteries`` (type -> technology) imposes a technology instead of the least-cost one.
    Raises resources.InfeasibleRobot when a type's energy fits no (or the given) battery. Under
    coupled side constraints (and no ``batteries``) the technologies are least_cost_batteries'.
    """
    record = problem.table.iloc[row]
    side = problem.constraints.side
    if side.coupled and batteries is None:
        chosen = least_cost_batteries(problem.catalog, side, row_robots(record, problem.robot_types))
        if chosen is None:
            raise InfeasibleRobot(f"design table row {row}: no battery assignment meets the side constraints")
        batteries = chosen.batteries
    types = {}
    for t in problem.robot_types:
        n = int(record[f"n_{t}"])
        if n == 0:
            types[t] = TypeDesign(0)
            continue
        variant, energy_wh = str(record[f"actuation_{t}"]), float(record[f"energy_wh_{t}"])
        robot = design_robot(problem.catalog, t, variant, energy_wh, battery=(batteries or {}).get(t), side=side)
        types[t] = TypeDesign(n, variant, robot.battery, energy_wh)
    return evaluate_design(problem.catalog, str(record["planner"]), types, float(record["time_s"]))


@dataclass(frozen=True)
class RowObjectives:
    """Per design-table row: whether it realises a design, and that design's objectives.

    designed: feasible in simulation, finite time, and every type's energy fits a battery
              (the given one where ``batteries`` imposes it) under the mass limit.
    values:   objective name -> array; equal to row_point(row).<objective> bit for bit where
              ``designed``, NaN elsewhere.
    """

    designed: np.ndarray
    values: dict

    def matrix(self, objectives=OBJECTIVES) -> np.ndarray:
        return np.column_stack([self.values[j] for j in objectives]) if len(self.designed) else np.zeros(
            (0, len(objectives)))


def row_objectives(problem: DesignProblem, batteries: dict[str, str] | None = None) -> RowObjectives:
    """row_point's objectives for every row, vectorised per (type, variant). O(R * types * batteries).

    Replicates design_robot's choice (the least battery cost E / alpha among the technologies
    with E / rho <= budget + tolerance, then least mass, then catalog order: strict comparisons
    in catalog order) and evaluate_design's sums (types in order, n * ((actuation + sensing) +
    battery)), so no value differs from row_point in the last bit.
    """
    table, catalog, side = problem.table, problem.catalog, problem.constraints.side
    n_rows = len(table)
    time_s = np.asarray(table["time_s"], dtype=float)
    designed = np.asarray(table["feasible"], dtype=bool) & np.isfinite(time_s)
    feasible = designed.copy()
    cost, energy = np.zeros(n_rows), np.zeros(n_rows)
    for t in problem.robot_types:
        n, e, variants = _type_columns(problem, t, feasible)
        present = n > 0
        if not present.any():
            continue
        unit = np.full(n_rows, np.nan)
        for v in catalog.variants(t):
            rows = present & (variants == v)
            if not rows.any():
                continue
            a, s = catalog.actuation_module(t, v), catalog.sensing_module(t)
            limit_kg = battery_mass_budget_kg(catalog, t, v) + MASS_TOLERANCE * a.m_max_kg
            ev = e[rows]
            best_cost, best_mass = np.full(ev.shape, np.inf), np.full(ev.shape, np.inf)
            found = np.zeros(ev.shape, dtype=bool)
            for b in catalog.batteries:
                if batteries and t in batteries and b.technology != batteries[t]:
                    continue
                c, mass = ev / b.alpha_wh_per_usd, ev / b.rho_wh_per_kg
                cheaper = ~found | (c < best_cost) | ((c == best_cost) & (mass < best_mass))
                better = (mass <= limit_kg) & side.battery_allows(b, ev) & cheaper
                best_cost, best_mass = np.where(better, c, best_cost), np.where(better, mass, best_mass)
                found |= better
            unit[rows] = np.where(found, (a.cost_usd + s.cost_usd) + best_cost, np.nan)
        designed &= ~present | ~np.isnan(unit)
        with np.errstate(over="ignore"):  # inf, as row_point's float arithmetic gives (the MILP refuses it)
            cost = cost + np.where(present, n * unit, 0.0)
            energy = energy + np.where(present, n * e, 0.0)
    nan = np.where(designed, 0.0, np.nan)
    return RowObjectives(designed, {"cost_usd": np.where(designed, cost, np.nan), "energy_wh": energy + nan,
                                    "time_s": time_s + nan})


def _type_columns(problem: DesignProblem, t: str, feasible: np.ndarray):
    """Counts, energies and variants of type ``t``, checked: ValueError naming row and column."""
    table = problem.table
    n = np.asarray(pd.to_numeric(table[f"n_{t}"], errors="coerce"), dtype=float)
    bad = ~np.isfinite(n) | (n < 0) | (n != np.round(n))
    if bad.any():
        raise ValueError(f"design table row {int(np.flatnonzero(bad)[0])}: n_{t} must be a non-negative integer")
    e = np.asarray(pd.to_numeric(table[f"energy_wh_{t}"], errors="coerce"), dtype=float)
    bad = feasible & (n > 0) & ~(np.isfinite(e) & (e >= 0))
    if bad.any():
        raise ValueError(f"design table row {int(np.flatnonzero(bad)[0])}: energy_wh_{t} must be a finite "
                         f"non-negative number on a feasible row")
    variants = table[f"actuation_{t}"].astype(str).to_numpy()
    known = problem.catalog.variants(t)
    bad = (n > 0) & ~np.isin(variants, np.array(known, dtype=str))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"design table row {i}: actuation_{t} = {variants[i]!r} is not a catalog variant of "
                         f"{t} ({', '.join(sorted(known))})")
    return n, e, variants


def candidate_mask(problem: DesignProblem, rows: RowObjectives) -> np.ndarray:
    """Rows that realise a design the problem admits: designed, within every fleet limit
    (problem.limit_exclusions) and every budget (inclusive)."""
    ok = rows.designed.copy()
    for excluded in limit_exclusions(problem).values():
        ok &= ~excluded
    for objective, name in BUDGETS.items():
        budget = getattr(problem.constraints, name)
        if budget is not None:
            ok &= rows.values[objective] <= budget
    return ok


def exact_row_objectives(problem: DesignProblem) -> RowObjectives:
    """row_objectives made exact under coupled side constraints: every designed, admissible row
    re-priced by its least-cost battery assignment (least_cost_usd), rows no assignment fits
    marked undesigned. Without coupled constraints: row_objectives itself."""
    rows = row_objectives(problem)
    side = problem.constraints.side
    if not side.coupled:
        return rows
    admitted = rows.designed & candidate_mask(problem, rows)
    cost = np.full(len(problem.table), np.nan)
    cost[admitted] = least_cost_usd(problem, np.flatnonzero(admitted))
    designed = admitted & ~np.isnan(cost)
    nan = np.where(designed, 0.0, np.nan)
    return RowObjectives(designed, {"cost_usd": cost + nan, "energy_wh": rows.values["energy_wh"] + nan,
                                    "time_s": rows.values["time_s"] + nan})


# Rows priced at once by least_cost_usd: bounds its arrays to about this many assignments.
ASSIGNMENTS_PER_CHUNK = 1 << 20


def least_cost_usd(problem: DesignProblem, rows: np.ndarray) -> np.ndarray:
    """side_constraints.least_cost_batteries(...).cost_usd of each design-table row position in
    ``rows`` (feasible rows), NaN where no assignment fits; bit for bit the same value.

    Vectorised over (row, technology per type): a unit cost, unit mass and fit per (row, type,
    technology), summed in least_cost_batteries' order (types in order, n * unit, an absent type
    adding 0.0, which changes no bit); under same_battery_technology the B assignments of one
    technology, otherwise all B^T (absent types take any technology at no cost). The least cost
    among the assignments within the fleet mass limit does not depend on least_cost_batteries'
    tie rule (mass, then catalog order), which only picks among equal costs.
    O(len(rows) * B^T) numpy work (B under same_battery_technology), in chunks of rows.
    """
    table, catalog, side = problem.table, problem.catalog, problem.constraints.side
    types, batteries = problem.robot_types, catalog.batteries
    n_b, n_t = len(batteries), len(problem.robot_types)
    units = []  # per type: count [R], unit cost [R, B], unit mass [R, B], fits [R, B]
    for t in types:
        n = np.asarray(table[f"n_{t}"], dtype=float)[rows]
        e = np.asarray(table[f"energy_wh_{t}"], dtype=float)[rows]
        variants = table[f"actuation_{t}"].astype(str).to_numpy()[rows]
        cost, mass = np.zeros((len(rows), n_b)), np.zeros((len(rows), n_b))
        fits = np.ones((len(rows), n_b), dtype=bool)
        for v in catalog.variants(t):
            at = (n > 0) & (variants == v)
            if not at.any():
                continue
            a, s = catalog.actuation_module(t, v), catalog.sensing_module(t)
            limit_kg = battery_mass_budget_kg(catalog, t, v) + MASS_TOLERANCE * a.m_max_kg
            for k, b in enumerate(batteries):
                ev = e[at]
                cost[at, k] = (a.cost_usd + s.cost_usd) + ev / b.alpha_wh_per_usd
                mass[at, k] = a.mass_kg + s.mass_kg + ev / b.rho_wh_per_kg
                fits[at, k] = (ev / b.rho_wh_per_kg <= limit_kg) & side.battery_allows(b, ev)
        units.append((n, cost, mass, fits))
    mass_limit = np.inf if side.max_fleet_mass_kg is None else side.max_fleet_mass_kg * (1 + FLEET_MASS_TOLERANCE)
    out = np.full(len(rows), np.nan)
    assignments = n_b if side.same_battery_technology else n_b ** n_t
    step = max(1, ASSIGNMENTS_PER_CHUNK // assignments)
    for lo in range(0, len(rows), step):
        chunk = slice(lo, min(lo + step, len(rows)))
        cost = mass = 0.0
        ok = True
        for k, (n, unit_cost, unit_mass, fits) in enumerate(units):
            shape = (-1, n_b) if side.same_battery_technology else (-1, *(n_b if i == k else 1 for i in range(n_t)))
            present = (n[chunk] > 0)[:, None]
            count = n[chunk][:, None]
            cost = cost + np.where(present, count * unit_cost[chunk], 0.0).reshape(shape)
            mass = mass + np.where(present, count * unit_mass[chunk], 0.0).reshape(shape)
            ok = ok & (fits[chunk] | ~present).reshape(shape)
        ok = (ok & (mass <= mass_limit)).reshape(chunk.stop - lo, -1)
        least = np.where(ok, cost.reshape(chunk.stop - lo, -1), np.inf).min(axis=1)
        out[chunk] = np.where(ok.any(axis=1), least, np.nan)
    return out
