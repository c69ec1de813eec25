"""DARP-W: DARP with unequal target shares, own-footprint lanes per region, free disposal.

The paper's DARP (:mod:`.darp`) divides a grid sized by the fleet's smallest sensor into equal
shares and every robot runs STC on that grid, so an aerial_l V1 (r_s = 40 m) sweeps sub-cells of
about 24 m as if it had the aerial_m's 12 m radius. DARP-W keeps DARP's balancing iteration
(:func:`simulation.planners.darp.darp_partition`, which supports per-robot target shares as the
original DARP formulation does) and changes:

* Target shares: each robot's *effective* coverage rate, measured with the executor on a
  reference strip and then iterated until the executed finish times balance
  (:func:`simulation.planners.weighted.balance`).
* Grid: a partition grid only (not a coverage grid), with cells no larger than the paper's DARP
  cell (2 sqrt(2) r_s,min) and fine enough that the smallest target holds
  ``MIN_CELLS_PER_TARGET`` cells (DARP balances to within a few cells, so coarse grids cannot
  express small shares); cells are shrunk to tile the map exactly (:func:`.darp.fit_grid`).
* Coverage: each robot sweeps its own region (a connected union of cells; DARP guarantees the
  connectivity, the snake fallback too) with lanes spaced by its own swath (:mod:`.lanes`),
  which covers every point of the region, whatever its shape.
* Free disposal (:func:`simulation.planners.weighted.plan_with_free_disposal`).

Deterministic for a given seed (the seed drives DARP's random factors).

Example:
    >>> from simulation.model import MapSpec, default_starts_xy
    >>> from tests.fleets import robot
    >>> world = MapSpec("demo", 200.0, 400.0)
    >>> fleet = [robot("aerial_l", "V1"), robot("ground", "V1")]
    >>> result = plan(fleet, world, default_starts_xy(world, 2), seed=0)
    >>> result.planner, len(result.waypoints)
    ('DARP-W', 2)
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from simulation.model import MapSpec, Plan, RobotSpec
from simulation.planners import check_plan_inputs
from simulation.planners.darp import _region_geometry, darp_partition, fit_grid
from simulation.planners.weighted import effective_rate_m2ps, plan_with_free_disposal

PLANNER_NAME = "DARP-W"
MIN_CELLS_PER_TARGET = 12
MAX_CELLS = 600  # bounds the DARP iteration's cost (O(robots x cells) per iteration)


def plan(fleet: Sequence[RobotSpec], world: MapSpec, starts: Sequence[tuple[float, float]], seed: int) -> Plan:
    """DARP-W plan: per robot a connected union of grid cells (empty when idle) and its lanes."""
    check_plan_inputs(PLANNER_NAME, fleet, world, starts)
    rates = np.array([effective_rate_m2ps(r) for r in fleet])
    min_cells = min(MAX_CELLS, math.ceil(MIN_CELLS_PER_TARGET * rates.sum() / rates.min()))
    grid = fit_grid(world, min(r.sensing_radius_m for r in fleet), min_cells=max(min_cells, len(fleet)))
    start_cells = [grid.cell_of(xy) for xy in starts]

    def partition(active: Sequence[int], weights: np.ndarray):
        rng = np.random.default_rng(seed)
        shares = np.maximum(weights / weights.sum(), 1.0 / (grid.n_rows * grid.n_cols))
        result = darp_partition((grid.n_rows, grid.n_cols), [start_cells[j] for j in active], rng, shares)
        regions = [_region_geometry(grid, np.argwhere(result.assignment == k), world) for k in range(len(active))]
        notes = ""
        if result.fallback:
            notes = (f"DARP found no connected partition within {result.threshold_cells:.0f} cells of the "
                     f"targets in {result.iterations} iterations; used the snake-order strip fallback")
        return regions, notes

    return plan_with_free_disposal(PLANNER_NAME, fleet, starts, partition, (0.0, 0.0, world.width_m, world.height_m))
