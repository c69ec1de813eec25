"""Synthetic design tables with the real columns, for solver tests and benchmarks.

Rows mimic the structure of a tabulation: every (planner, fleet) of a small design space, a mission
time that tends to fall with fleet capability, and per-robot energies that are sometimes too large
for any battery (mass-infeasible), plus rows flagged infeasible by the simulation. ``ties`` rounds
times and energies coarsely so that equal objective values occur.
"""
from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from milpdesign.model.catalog import PAPER_ROBOT_TYPES, Catalog
from milpdesign.model.problem import design_table_columns
from milpdesign.model.resources import battery_mass_budget_kg


def synthetic_design_table(catalog: Catalog, *, seed: int = 0, max_per_type: int = 3,
                           planners=("AGD", "DARP", "MRTA"), n_rows: int | None = None,
                           ties: bool = False, infeasible_fraction: float = 0.1) -> pd.DataFrame:
    """A design table over every fleet with up to ``max_per_type`` robots per type.

    With ``n_rows`` the table is resampled (with replacement of fleets, new random numbers) to
    that many rows, for 10x / 100x scaling benchmarks.
    """
    rng = np.random.default_rng(seed)
    options = []
    for t in PAPER_ROBOT_TYPES:
        options.append([(0, "")] + [(n, v) for n in range(1, max_per_type + 1) for v in catalog.variants(t)])
    fleets = [f for f in itertools.product(*options) if any(n for n, _ in f)]
    combos = [(p, f) for p in planners for f in fleets]
    if n_rows is not None:
        picks = rng.integers(0, len(combos), size=n_rows)
        combos = [combos[i] for i in picks]
    max_energy = {(t, v): battery_mass_budget_kg(catalog, t, v) * max(b.rho_wh_per_kg for b in catalog.batteries)
                  for t in PAPER_ROBOT_TYPES for v in catalog.variants(t)}
    rows = []
    for planner, fleet in combos:
        row = {"planner": planner}
        capability = 0.0
        for t, (n, v) in zip(PAPER_ROBOT_TYPES, fleet):
            row[f"n_{t}"] = n
            row[f"actuation_{t}"] = v
            if n:
                spec = catalog.robot_spec(t, v)
                capability += n * spec.v_max_mps * spec.sensing_radius_m
        time_s = 300000.0 / capability * rng.uniform(0.6, 1.6)
        for t, (n, v) in zip(PAPER_ROBOT_TYPES, fleet):
            if n == 0:
                row[f"energy_wh_{t}"] = 0.0
                continue
            # Mostly feasible, sometimes beyond the heaviest-allowed battery (1.0-1.3 x the limit).
            row[f"energy_wh_{t}"] = max_energy[(t, v)] * rng.uniform(0.02, 1.3 if rng.random() < 0.15 else 0.9)
        feasible = rng.random() >= infeasible_fraction
        if ties:
            time_s = float(np.round(time_s, -1))
            for t in PAPER_ROBOT_TYPES:
                row[f"energy_wh_{t}"] = float(np.round(row[f"energy_wh_{t}"], -1))
        row["feasible"] = feasible
        row["time_s"] = time_s if feasible else float("inf")
        row["reason"] = "" if feasible else "coverage 0.95 not reached (final 0.93)"
        rows.append(row)
    return pd.DataFrame(rows, columns=design_table_columns())
