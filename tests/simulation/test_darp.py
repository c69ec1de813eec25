"""DARP planner: grid, partition invariants, completeness, determinism, guards."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import label
from shapely.geometry import Point, Polygon

from simulation.geometry import default_starts_xy, free_area_m2
from simulation.model import MapSpec
from simulation.planners import darp, get_planner
from tests.support.fleets import robot
from tests.support.planner_checks import assert_regions_partition, swept_coverage_fraction

MAPS = [MapSpec("case", 400.0, 800.0), MapSpec("odd", 333.0, 517.0)]
_MIX = [("aerial_m", "V1"), ("ground", "V2"), ("aerial_l", "V1"), ("aerial_m", "V2"), ("ground", "V1"),
        ("aerial_l", "V2")]


def _fleet(n: int, offset: int = 0):
    return [robot(*_MIX[(k + offset) % len(_MIX)]) for k in range(n)]


def _assert_connected(assignment: np.ndarray, n_robots: int) -> None:
    for k in range(n_robots):
        _, n_parts = label(assignment == k)  # 4-connectivity
        assert n_parts == 1, f"robot {k} has {n_parts} components"


def test_grid_fits_map_and_footprint():
    for world in MAPS:
        for r_m in (12.0, 30.0, 40.0):
            g = darp.fit_grid(world, r_m)
            assert math.isclose(g.n_cols * g.cell_width_m, world.width_m)
            assert math.isclose(g.n_rows * g.cell_height_m, world.height_m)
            sub_w, sub_h = g.subcell_size_m
            assert math.hypot(sub_w, sub_h) / 2 <= r_m + 1e-9  # a centre waypoint covers its sub-cell
            # No coarser than needed: one column fewer would break the footprint bound.
            assert world.width_m / max(g.n_cols - 1, 1) > 2 * math.sqrt(2) * r_m or g.n_cols == 1
    g = darp.fit_grid(MAPS[0], 12.0)
    assert (g.n_rows, g.n_cols) == (24, 12)


def test_symmetric_two_robots_split_in_halves():
    p = darp.darp_partition((6, 8), [(0, 1), (0, 6)], np.random.default_rng(0))
    assert p.converged and not p.fallback
    assert np.bincount(p.assignment.ravel()).tolist() == [24, 24]
    assert np.all(p.assignment[:, :4] == 0) and np.all(p.assignment[:, 4:] == 1)


@pytest.mark.parametrize("shares", [(1.0, 3.0), (1.0, 2.0, 5.0)])
def test_unequal_shares_balanced_and_connected(shares):
    n = len(shares)
    starts = [(0, 0), (19, 19), (0, 19)][:n]
    p = darp.darp_partition((20, 20), starts, np.random.default_rng(1), target_shares=shares)
    counts = np.bincount(p.assignment.ravel(), minlength=n)
    assert p.converged
    assert np.allclose(p.target_cells, np.array(shares) / sum(shares) * 400)
    assert np.max(np.abs(counts - p.target_cells)) <= p.threshold_cells
    _assert_connected(p.assignment, n)


def test_adjacent_and_duplicate_starts_terminate():
    starts = [(0, k) for k in range(6)] + [(0, 0), (0, 0)]  # a row of neighbours and two duplicates
    p = darp.darp_partition((16, 8), starts, np.random.default_rng(2))
    assert len(set(p.start_cells)) == len(starts)
    assert p.start_cells[:6] == tuple((0, k) for k in range(6))
    assert p.iterations <= 1500
    counts = np.bincount(p.assignment.ravel(), minlength=len(starts))
    if p.converged:
        assert np.max(np.abs(counts - p.target_cells)) <= p.threshold_cells
        assert all(p.assignment[cell] == k for k, cell in enumerate(p.start_cells))
    _assert_connected(p.assignment, len(starts))


def test_fallback_is_connected_and_balanced():
    # No iterations allowed and the first assignment is unbalanced: the snake fallback must take over.
    p = darp.darp_partition((10, 6), [(0, 0), (0, 1), (0, 2)], np.random.default_rng(0), max_iter=0)
    assert p.fallback and not p.converged
    counts = np.bincount(p.assignment.ravel(), minlength=3)
    assert counts.tolist() == [20, 20, 20]
    _assert_connected(p.assignment, 3)


def test_no_overflow_over_long_runs():
    with np.errstate(all="raise"):
        darp.darp_partition((24, 12), [(0, k) for k in (0, 2, 3, 4, 6, 7, 8, 9, 11)],
                            np.random.default_rng(0), max_iter=1500, relax_every=10**6)


@pytest.mark.parametrize("world", MAPS, ids=lambda w: w.name)
@pytest.mark.parametrize("n_robots", [1, 2, 5, 9])
def test_plan_partition_and_completeness(world, n_robots):
    fleet = _fleet(n_robots)
    starts = default_starts_xy(world, n_robots)
    plan = darp.plan(fleet, world, starts, seed=7)
    assert plan.planner == "DARP" and plan.notes == ""
    assert len(plan.waypoints) == len(plan.regions) == n_robots
    assert_regions_partition(world, plan.regions)
    for k, region in enumerate(plan.regions):
        assert isinstance(region, Polygon)  # a connected region of 4-adjacent cells
        for other in plan.regions[k + 1:]:
            assert region.intersection(other).area <= 1e-6 * free_area_m2(world)
        wps = plan.waypoints[k]
        assert wps.ndim == 2 and wps.shape[1] == 2 and len(wps) >= 1
        assert all(region.covers(Point(xy)) for xy in wps)  # a robot stays in its own region
    assert swept_coverage_fraction(world, plan, fleet) >= 0.99
    # The partition behind the plan is balanced within its final threshold.
    grid = darp.fit_grid(world, min(r.sensing_radius_m for r in fleet))
    part = darp.darp_partition((grid.n_rows, grid.n_cols), [grid.cell_of(xy) for xy in starts],
                               np.random.default_rng(7))
    counts = np.bincount(part.assignment.ravel(), minlength=n_robots)
    assert np.max(np.abs(counts - part.target_cells)) <= part.threshold_cells
    _assert_connected(part.assignment, n_robots)


def test_coarse_grid_fleet_without_aerial_m():
    world = MAPS[0]
    fleet = [robot("ground", "V1"), robot("aerial_l", "V1"), robot("ground", "V2")]
    plan = darp.plan(fleet, world, default_starts_xy(world, 3), seed=0)
    assert_regions_partition(world, plan.regions)
    assert swept_coverage_fraction(world, plan, fleet) >= 0.99


def test_crowded_coarse_starts_fall_back_to_balanced_strips():
    # 6 robots on the 5 bottom cells of a 10 x 5 grid: a de-duplicated robot walls a neighbour in,
    # so DARP cannot balance; the fallback must give connected regions of 8-9 cells each.
    world = MAPS[0]
    fleet = [robot("ground", "V1"), robot("aerial_l", "V2")] * 3
    plan = darp.plan(fleet, world, default_starts_xy(world, 6), seed=0)
    assert "fallback" in plan.notes
    assert_regions_partition(world, plan.regions)
    cell_area_m2 = free_area_m2(world) / 50
    assert all(isinstance(r, Polygon) and round(r.area / cell_area_m2) in (8, 9) for r in plan.regions)
    assert swept_coverage_fraction(world, plan, fleet) >= 0.99


def test_waypoints_start_near_robot_start():
    world = MAPS[0]
    fleet = _fleet(3)
    starts = default_starts_xy(world, 3)
    plan = darp.plan(fleet, world, starts, seed=0)
    sub_w, sub_h = darp.fit_grid(world, 12.0).subcell_size_m
    for start, wps in zip(starts, plan.waypoints):
        assert math.dist(start, wps[0]) <= math.hypot(sub_w, sub_h) / 2 + 1e-9


def test_deterministic_for_seed():
    world = MAPS[1]
    fleet = _fleet(5)
    starts = default_starts_xy(world, 5)
    a = darp.plan(fleet, world, starts, seed=3)
    b = darp.plan(fleet, world, starts, seed=3)
    assert all(np.array_equal(x, y) for x, y in zip(a.waypoints, b.waypoints))
    assert all(r.equals(s) for r, s in zip(a.regions, b.regions))


def test_registry_returns_darp():
    world = MAPS[0]
    fleet = _fleet(9)
    result = get_planner("DARP")(fleet, world, default_starts_xy(world, 9), 0)
    assert result.planner == "DARP" and len(result.waypoints) == 9


def test_tiny_map_gets_a_finer_grid_so_every_robot_has_a_region():
    world, fleet = MapSpec("tiny", 60.0, 40.0), [robot("aerial_l")] * 2  # one 113 m cell at the paper's rule
    assert darp.fit_grid(world, 40.0).n_rows * darp.fit_grid(world, 40.0).n_cols == 1
    result = darp.plan(fleet, world, default_starts_xy(world, 2), 0)
    assert all(len(w) for w in result.waypoints)
    assert swept_coverage_fraction(world, result, fleet) >= 0.99


def test_bad_input():
    world = MAPS[0]
    fleet = _fleet(2)
    with pytest.raises(ValueError, match="1 starts for 2 robots"):
        darp.plan(fleet, world, [(0.0, 0.0)], 0)
    with pytest.raises(ValueError, match="non-empty"):
        darp.plan([], world, [], 0)
    with pytest.raises(ValueError, match="outside"):
        darp.plan(fleet, world, [(0.0, 0.0), (500.0, 0.0)], 0)
    with pytest.raises(ValueError, match="grid cells"):
        darp.darp_partition((1, 1), [(0, 0), (0, 0)], np.random.default_rng(0))
    with pytest.raises(ValueError, match="target_shares"):
        darp.darp_partition((4, 4), [(0, 0), (3, 3)], np.random.default_rng(0), target_shares=[1.0, -1.0])
    with pytest.raises(ValueError, match="positive"):
        darp.fit_grid(MapSpec("flat", 0.0, 10.0), 12.0)
