"""Planners on polygon maps: obstacle cells per robot kind, every free cell assigned once."""
from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from simulation.geometry import blocked_area, default_starts_xy, free_area, reachable_area
from simulation.model import MapSpec, NoGoZone
from simulation.planners import darp, get_planner
from simulation.planners.polygon_partition import convex_cells, sequential_area_partition
from tests.support.fleets import robot

HARBOUR = MapSpec("harbour", 600.0, 500.0, (), ((0, 0), (600, 0), (600, 300), (300, 300), (300, 500), (0, 500)),
                  (((100, 100), (180, 100), (180, 160), (100, 160)),),
                  (NoGoZone(((400, 50), (500, 50), (500, 150), (400, 150)), ("ground",)),), ((10.0, 10.0),))
MIXED = [robot("aerial_m"), robot("ground"), robot("ground", "V2")]


def test_darp_with_obstacle_cells_assigns_every_free_cell_once():
    # 4 x 6 grid; column 2 rows 0-2 is a wall nobody may take; cell (3, 5) only robot 0 may take
    allowed = np.ones((2, 24), bool)
    wall = [2, 8, 14]
    allowed[:, wall] = False
    allowed[1, 23] = False
    p = darp.darp_partition((4, 6), [(0, 0), (0, 5)], np.random.default_rng(0), allowed=allowed)
    flat = p.assignment.ravel()
    assert set(np.flatnonzero(flat == -1)) == set(wall)
    assert all(allowed[flat[c], c] for c in np.flatnonzero(flat >= 0))
    assert abs(np.count_nonzero(flat == 0) - np.count_nonzero(flat == 1)) <= 2


def test_darp_plan_on_harbour_partitions_the_free_cells():
    grid = darp.fit_grid(HARBOUR, min(r.sensing_radius_m for r in MIXED), len(MIXED))
    allowed = darp.allowed_cells(grid, HARBOUR, MIXED)
    boxes = darp.cell_boxes(grid)
    # independent check of the obstacle cells: a cell (nearly) inside the hole is free for nobody
    in_hole = shapely.area(shapely.intersection(Polygon(HARBOUR.holes_xy[0]), boxes)) > 0.99 * shapely.area(boxes)
    assert in_hole.any() and not allowed[:, in_hole].any()
    zone_area = shapely.area(shapely.intersection(Polygon(HARBOUR.no_go[0].polygon_xy), boxes))
    in_zone = zone_area > 0.99 * shapely.area(boxes)
    assert in_zone.any() and allowed[0, in_zone].all() and not allowed[1:, in_zone].any()
    plan = get_planner("DARP")(MIXED, HARBOUR, default_starts_xy(HARBOUR, 3), 0)
    assert plan.notes == ""
    # regions are disjoint, and together they are the free area's share of the usable cells
    union = shapely.union_all(plan.regions)
    assert sum(r.area for r in plan.regions) == pytest.approx(union.area)
    usable = shapely.union_all(boxes[allowed.any(axis=0)]).intersection(free_area(HARBOUR))
    assert union.symmetric_difference(usable).area < 1e-6 * usable.area
    # the ground robots' regions hold no cell inside the zone, and their waypoints are reachable
    zone = Polygon(HARBOUR.no_go[0].polygon_xy)
    for r, region, wp in zip(MIXED, plan.regions, plan.waypoints):
        kind = "aerial" if r.robot_type.startswith("aerial") else "ground"
        assert reachable_area(HARBOUR, kind).buffer(1e-6).covers(shapely.MultiPoint(wp))
        if kind == "ground":
            assert region.intersection(shapely.union_all(boxes[in_zone])).area < 1e-6 * zone.area
            assert not blocked_area(HARBOUR, kind).intersects(shapely.MultiPoint(wp))


def test_mrta_on_harbour_partitions_the_free_area_by_free_area():
    from simulation.planners.mrta import allocate
    plan = get_planner("MRTA")(MIXED, HARBOUR, default_starts_xy(HARBOUR, 3), 0)
    area = free_area(HARBOUR)
    union = shapely.union_all(plan.regions)
    assert sum(r.area for r in plan.regions) == pytest.approx(union.area, rel=1e-9)
    assert union.symmetric_difference(area).area < 1e-6 * area.area
    # the predicted finish times are equal: the cuts balanced free area, not rectangle area
    finish = allocate(MIXED, HARBOUR, default_starts_xy(HARBOUR, 3)).predicted_finish_s
    assert np.ptp(finish) < 0.02 * finish.max()
    for r, wp in zip(MIXED, plan.waypoints):
        kind = "aerial" if r.robot_type.startswith("aerial") else "ground"
        assert reachable_area(HARBOUR, kind).buffer(1e-6).covers(shapely.MultiPoint(wp))


def test_convex_cells_tile_a_holed_polygon():
    area = free_area(HARBOUR)
    cells = convex_cells(area)
    for c in cells:
        assert c.convex_hull.area == pytest.approx(c.area, rel=1e-9)
    assert sum(c.area for c in cells) == pytest.approx(area.area, rel=1e-12)
    assert shapely.union_all(cells).symmetric_difference(area).area < 1e-9 * area.area


@pytest.mark.parametrize("shares", [(0.2, 0.3, 0.1, 0.4), (0.5, 0.5), (0.05,) * 20])
def test_sequential_partition_gives_every_point_to_exactly_one_robot(shares):
    area = free_area(HARBOUR)
    regions = sequential_area_partition(area, (10.0, 10.0), [f * area.area for f in shares])
    unions = [shapely.union_all(r) for r in regions]
    assert [u.area for u in unions] == pytest.approx([f * area.area for f in shares], rel=1e-6)
    assert sum(u.area for u in unions) == pytest.approx(shapely.union_all(unions).area, rel=1e-9)  # disjoint
    assert shapely.union_all(unions).symmetric_difference(area).area < 1e-6 * area.area
    assert unions[0].distance(shapely.Point(10.0, 10.0)) < 1e-9  # the walk starts at the depot


def test_agd_on_harbour_covers_each_region_with_its_robot():
    plan = get_planner("AGD")(MIXED, HARBOUR, default_starts_xy(HARBOUR, 3), 0)
    area = free_area(HARBOUR)
    union = shapely.union_all(plan.regions)
    assert union.symmetric_difference(area).area < 1e-6 * area.area
    assert sum(r.area for r in plan.regions) == pytest.approx(union.area, rel=1e-9)  # disjoint
    zone = Polygon(HARBOUR.no_go[0].polygon_xy)
    assert plan.regions[0].intersection(zone).area == pytest.approx(zone.area)  # the aerial robot has the yard
    for r, region, wp in zip(MIXED, plan.regions, plan.waypoints):
        kind = "aerial" if r.robot_type.startswith("aerial") else "ground"
        assert reachable_area(HARBOUR, kind).buffer(1e-6).covers(shapely.MultiPoint(wp))
        # every point of the region outside what blocks the robot is within r_s of a waypoint
        sensed = shapely.MultiPoint(wp).buffer(r.sensing_radius_m)
        missed = region.difference(blocked_area(HARBOUR, kind).buffer(r.sensing_radius_m)).difference(sensed)
        assert missed.area < 1e-3 * region.area


def test_darp_fallback_on_a_polygon_respects_the_kinds():
    # max_iter=0 forces the snake fallback, whose first strip (rows 0-4, holding the zone) goes to
    # the robot starting leftmost: a ground robot here; the zone cells must still go to the aerial one
    grid = darp.fit_grid(HARBOUR, 12.0, 3)
    allowed = darp.allowed_cells(grid, HARBOUR, MIXED[1:] + MIXED[:1])
    starts = [grid.cell_of(xy) for xy in [(100.0, 0.0), (300.0, 0.0), (500.0, 0.0)]]
    p = darp.darp_partition((grid.n_rows, grid.n_cols), starts, np.random.default_rng(0), allowed=allowed, max_iter=0)
    assert p.fallback
    flat = p.assignment.ravel()
    assert set(np.flatnonzero(flat < 0)) == set(np.flatnonzero(~allowed.any(axis=0)))
    assert all(allowed[flat[c], c] for c in np.flatnonzero(flat >= 0))
    strips = darp._snake_partition(p.assignment.shape, [grid.n_cols * r + c for r, c in p.start_cells],
                                   p.target_cells, allowed.any(axis=0)).ravel()
    assert not all(allowed[strips[c], c] for c in np.flatnonzero(strips >= 0))  # the strips alone do not
