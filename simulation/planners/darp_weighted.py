"""DARP-W: DARP with unequal target shares, own-footprint lanes per region, free disposal.

The paper's DARP (:mod:`.darp`) divides a grid sized by the fleet's smallest sensor into equal
shares and every robot runs STC on that grid, so an aerial_l V1 (r_s = 40 m) sweeps sub-cells of
about 24 m as if it had the aerial_m's 12 m radius. DARP-W keeps DARP's balancing iteration
(:func:`simulation.planners.darp.darp_partition`, which supports per-robot target shares as the
original DARP formulation does) and changes:

* Target shares: each robot's *effective* coverage rate, measured with the executor on a
  reference strip and then iterated until the executed finish times balance
  (:func:`simulation.planners.weighted.balance`).
* Grid: a partition grid only (not a coverage grid) of about ``PARTITION_CELLS`` cells, fixed
  per map and independent of the fleet, so that a subset of a fleet (free disposal) is
  partitioned exactly as the sub-fleet would be; fine enough that small shares (an aerial_m next
  to aerial_l's: ~5 %, 22 cells) balance to within a few percent. Cells tile the map exactly
  (:func:`.darp.fit_grid`).
* Seeds: DARP grows each region from its robot's start cell; DARP-W grows it from a seed cell on
  the boundary, the robots kept in their starts' order and the seeds spaced in proportion to the
  shares along the edges the starts lie on (:func:`simulation.planners.weighted.share_anchor_params`),
  so large shares are not squeezed between neighbours that start close by. Robots transit from
  their start to their region.
* Coverage: each robot sweeps its own region (a connected union of cells; DARP guarantees the
  connectivity, the snake fallback too) with lanes spaced by its own swath, along x or y
  (:func:`simulation.planners.lanes.grid_lane_waypoints`, straight from the cell mask), which
  covers every point of the region, whatever its shape.
* Free disposal (:func:`simulation.planners.weighted.plan_with_free_disposal`).
* ``coverage_target`` (the task's required coverage, from the run spec): balancing rounds and
  free-disposal subsets are scored by the executed time to that coverage
  (:func:`simulation.planners.weighted.coverage_time_scorer`); the plan still covers everything.

* Polygon maps: the grid spans the map's box; each robot may take the cells of its domain (what
  its kind may cover, reachable from its start: DARP's per-robot obstacle cells), the target
  shares are made feasible class by class first
  (:func:`simulation.planners.weighted_polygon.allocate_areas`), lanes are clipped where they
  cross what blocks the robot, and the region's geometry is its cells within its domain.

Deterministic for a given seed (the seed drives DARP's random factors).

Example:
    >>> from simulation.geometry import default_starts_xy
    >>> from simulation.model import MapSpec
    >>> from milpdesign.model.catalog import load_catalog
    >>> world = MapSpec("demo", 200.0, 400.0)
    >>> fleet = [load_catalog().robot_spec("aerial_l", "V1"), load_catalog().robot_spec("ground", "V1")]
    >>> result = plan(fleet, world, default_starts_xy(world, 2), seed=0)
    >>> result.planner, len(result.waypoints)
    ('DARP-W', 2)
"""
from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from simulation.geometry import free_area_m2
from simulation.model import MapSpec, Plan, RobotSpec
from simulation.planners import check_plan_inputs
from simulation.planners.darp import MIN_CELL_SHARE, DarpGrid, _region_geometry, cell_boxes, darp_partition, fit_grid
from simulation.planners.lanes import grid_lane_waypoints
from simulation.planners.weighted import plan_with_free_disposal, share_anchors
from simulation.planners.weighted_polygon import allocate_areas, cell_classes, domain_key, inside_reach, robot_domain

PLANNER_NAME = "DARP-W"
PARTITION_CELLS = 450  # about this many grid cells on any map (26.7 m x 26.7 m on 400 m x 800 m)


@dataclass(frozen=True)
class CellRegion:
    """One robot's DARP region: a boolean mask over the grid's cells; on a polygon map also the
    robot's domain key (:func:`simulation.planners.weighted_polygon.domain_key`), which clips
    the region's geometry to what the robot may cover (a cell on a zone's edge is the robot's
    for the part outside the zone; its sensing reaches into the zone from there)."""

    mask: np.ndarray
    grid: DarpGrid
    domain: tuple | None = None

    @property
    def area(self) -> float:
        return float(self.mask.sum()) * self.grid.cell_width_m * self.grid.cell_height_m


@functools.lru_cache(maxsize=64)
def partition_grid(world: MapSpec) -> DarpGrid:
    """The map's fixed partition grid: about ``PARTITION_CELLS`` cells over its free area."""
    cell_m = math.sqrt(free_area_m2(world) / PARTITION_CELLS)
    return fit_grid(world, cell_m / (2.0 * math.sqrt(2.0)), min_cells=2)


@functools.lru_cache(maxsize=512)
def _domain_cells(world: MapSpec, key: tuple) -> np.ndarray:
    """Flat cells of the partition grid that a robot of domain ``key`` (kind, reachable part) may
    take: at least ``MIN_CELL_SHARE`` of the cell in its domain."""
    grid = partition_grid(world)
    kind, point = key
    domain = robot_domain(world, kind, point)
    shapely.prepare(domain)
    share = shapely.area(shapely.intersection(domain, cell_boxes(grid))) / (grid.cell_width_m * grid.cell_height_m)
    return share >= MIN_CELL_SHARE


def partitioner(world: MapSpec, starts: Sequence[tuple[float, float]], seed: int, fleet: Sequence[RobotSpec] = ()):
    """The partition function (active robots, weights) -> (regions, notes) for a map and the
    fleet's starts: DARP with target shares proportional to the weights on the map's fixed grid.
    On a polygon map each robot may take only the cells of its domain (what it may cover and can
    reach, :mod:`simulation.planners.weighted_polygon`), and the shares are first made feasible
    for that (:func:`~simulation.planners.weighted_polygon.allocate_areas` over the cell classes:
    a zone blocking ground counts against the aerial robots' shares)."""
    anchors_of = share_anchors(world, starts)
    if world.is_rectangle:
        cell_m = math.sqrt(free_area_m2(world) / PARTITION_CELLS)
        grid = fit_grid(world, cell_m / (2.0 * math.sqrt(2.0)), min_cells=len(starts))
    else:
        grid = partition_grid(world)
        keys = [domain_key(world, r, s) for r, s in zip(fleet, starts)]

    def partition(active: Sequence[int], weights: np.ndarray):
        rng = np.random.default_rng(seed)
        allowed = None
        shares = np.maximum(weights / weights.sum(), 1.0 / (grid.n_rows * grid.n_cols))
        if not world.is_rectangle:
            allowed = np.array([_domain_cells(world, keys[j]) for j in active])
            members, counts = cell_classes(allowed)
            cells = allocate_areas(counts, members, shares / shares.sum() * counts.sum()).sum(axis=1)
            shares = np.maximum(cells, 1.0) / max(counts.sum(), 1.0)
        seed_cells = [grid.cell_of(xy) for xy in anchors_of(active, shares / shares.sum())]
        result = darp_partition((grid.n_rows, grid.n_cols), seed_cells, rng, shares, allowed=allowed)
        regions = [CellRegion(result.assignment == k, grid, None if world.is_rectangle else keys[j])
                   for k, j in enumerate(active)]
        notes = ""
        if result.fallback:
            notes = (f"DARP found no connected partition within {result.threshold_cells:.0f} cells of the "
                     f"targets in {result.iterations} iterations; used the snake-order strip fallback")
        return regions, notes

    return partition


def plan(fleet: Sequence[RobotSpec], world: MapSpec, starts: Sequence[tuple[float, float]], seed: int, *,
         coverage_target: float | None = None) -> Plan:
    """DARP-W plan: per robot a connected union of grid cells (empty when idle) and its lanes."""
    check_plan_inputs(PLANNER_NAME, fleet, world, starts)

    def cover(region: CellRegion, robot: RobotSpec, start):
        grid = region.grid
        waypoints = grid_lane_waypoints(region.mask, (grid.cell_width_m, grid.cell_height_m),
                                        robot.sensing_radius_m, start)
        return waypoints if world.is_rectangle else inside_reach(world, robot, start, waypoints)

    def geometry(region: CellRegion):
        cells = _region_geometry(region.grid, np.argwhere(region.mask), world)
        return cells if region.domain is None else cells.intersection(robot_domain(world, *region.domain))

    return plan_with_free_disposal(PLANNER_NAME, fleet, starts, lambda at, robots: partitioner(world, at, seed, robots),
                                   cover,
                                   geometry, world=world, coverage_target=coverage_target, seed=seed)
