"""MRTA planner: allocation by predicted makespan, regions, completeness, determinism, speed."""
from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from simulation.geometry import default_starts_xy, free_area_m2
from simulation.model import MapSpec
from simulation.planners import get_planner
from simulation.planners.mrta import (
    ERGODIC_OVERHEAD,
    allocate,
    equal_finish_areas,
    plan,
    sweep_rate_m2ps,
    waypoints_from_path,
)
from tests.support.fleets import robot
from tests.support.planner_checks import assert_regions_partition, swept_coverage_fraction

MIXED = [
    robot("aerial_m", "V1"), robot("aerial_l", "V2"), robot("ground", "V1"),
    robot("aerial_m", "V2"), robot("ground", "V2"), robot("aerial_l", "V1"),
    robot("aerial_m", "V1"), robot("ground", "V1"), robot("aerial_m", "V2"),
]
FLEETS = {
    1: [robot("ground", "V2")],
    2: [robot("aerial_l", "V1"), robot("aerial_m", "V1")],
    5: MIXED[:5],
    9: MIXED,
}
MAPS = [MapSpec("case_400x800", 400.0, 800.0), MapSpec("odd_333x517", 333.0, 517.0)]


def _area(rect):
    return (rect[2] - rect[0]) * (rect[3] - rect[1])


def test_sweep_rate_is_swath_times_speed():
    assert sweep_rate_m2ps(robot("aerial_l", "V1")) == pytest.approx(2 * 40.0 * 20.0)


def test_without_travel_areas_are_proportional_to_sweep_rate():
    # A wide map is cut across x; starts on the outer bottom corners then lie in their own
    # regions: no travel, so equal predicted finish times mean area / (2 r_s v) is equal.
    world = MapSpec("wide", 800.0, 400.0)
    fleet = [robot("aerial_m", "V1"), robot("aerial_l", "V2")]
    alloc = allocate(fleet, world, [(0.0, 0.0), (world.width_m, 0.0)])
    areas = np.array([_area(r) for r in alloc.rects_m])
    rates = np.array([sweep_rate_m2ps(r) for r in fleet])
    np.testing.assert_allclose(areas / rates, free_area_m2(world) / rates.sum(), rtol=1e-6)
    assert areas[1] / areas[0] == pytest.approx(1280.0 / 240.0)
    assert alloc.predicted_makespan_s == pytest.approx(ERGODIC_OVERHEAD * free_area_m2(world) / rates.sum())
    assert alloc.rects_m[0][0] == 0.0 and alloc.rects_m[1][2] == world.width_m  # left / right


@pytest.mark.parametrize("world", MAPS, ids=lambda w: w.name)
def test_allocation_balances_predicted_makespan_including_travel(world):
    starts = default_starts_xy(world, len(MIXED))
    alloc = allocate(MIXED, world, starts)
    finish = alloc.predicted_finish_s
    assert finish.max() - finish.min() <= 1e-3 * finish.max()
    rates = np.array([sweep_rate_m2ps(r) for r in MIXED])
    assert ERGODIC_OVERHEAD * free_area_m2(world) / rates.sum() <= alloc.predicted_makespan_s
    assert alloc.predicted_makespan_s < 1.2 * ERGODIC_OVERHEAD * free_area_m2(world) / rates.sum()
    # Near-square cells: no region narrower than two sensing radii of its robot.
    for rect, rb in zip(alloc.rects_m, MIXED):
        assert min(rect[2] - rect[0], rect[3] - rect[1]) >= 2.0 * rb.sensing_radius_m


def test_slower_robot_gets_the_region_nearer_the_starts():
    world = MAPS[0]  # tall: cut across y
    fleet = [robot("aerial_l", "V1"), robot("ground", "V1")]
    alloc = allocate(fleet, world, default_starts_xy(world, 2))
    assert alloc.rects_m[1][1] == 0.0 and alloc.rects_m[0][3] == world.height_m
    assert _area(alloc.rects_m[0]) > _area(alloc.rects_m[1])


def test_equal_finish_areas_analytic_and_pinned():
    rates = np.array([100.0, 300.0])
    areas = equal_finish_areas(rates, np.array([0.0, 10.0]), 10_000.0, 100.0)
    finish = np.array([0.0, 10.0]) + ERGODIC_OVERHEAD * areas / rates
    assert areas.sum() == pytest.approx(10_000.0)
    assert finish[0] == pytest.approx(finish[1])
    # Travel longer than everybody else's whole mission: pinned at the minimum share.
    areas = equal_finish_areas(rates, np.array([1e6, 0.0]), 10_000.0, 100.0)
    np.testing.assert_allclose(areas, [100.0, 9_900.0])
    with pytest.raises(ValueError):
        equal_finish_areas(rates, np.zeros(2), 100.0, 60.0)


def test_robots_starting_apart_get_regions_at_their_starts():
    world = MapSpec("tall", 100.0, 4000.0)
    fleet = [robot("aerial_l", "V1"), robot("ground", "V1")]
    alloc = allocate(fleet, world, [(50.0, 4000.0), (50.0, 0.0)])
    assert alloc.rects_m[1][1] == 0.0 and alloc.rects_m[0][3] == world.height_m
    assert sum(_area(r) for r in alloc.rects_m) == pytest.approx(free_area_m2(world))
    np.testing.assert_allclose(alloc.predicted_finish_s, alloc.predicted_finish_s[0], rtol=1e-3)


@pytest.mark.parametrize("world", MAPS, ids=lambda w: w.name)
@pytest.mark.parametrize("n_robots", sorted(FLEETS))
def test_plan_is_complete_and_well_formed(world, n_robots):
    fleet = FLEETS[n_robots]
    starts = default_starts_xy(world, n_robots)
    result = plan(fleet, world, starts, seed=7)
    assert result.planner == "MRTA" and result.notes == ""
    assert len(result.waypoints) == len(result.regions) == n_robots
    assert_regions_partition(world, result.regions)
    for wps, region in zip(result.waypoints, result.regions):
        assert wps.ndim == 2 and wps.shape[1] == 2 and 2 <= len(wps) < 2000
        assert np.all((wps >= 0.0) & (wps <= [world.width_m, world.height_m]))
        assert region.buffer(1e-6).contains(Point(wps[0]))  # transit ends in the robot's own region
        assert region.buffer(1e-6).contains(Point(wps[-1]))
    assert swept_coverage_fraction(world, result, fleet) >= 0.95


def test_plan_is_deterministic_for_a_seed():
    world = MAPS[1]
    starts = default_starts_xy(world, 5)
    first = plan(FLEETS[5], world, starts, seed=3)
    again = plan(FLEETS[5], world, starts, seed=3)
    for a, b in zip(first.waypoints, again.waypoints):
        np.testing.assert_array_equal(a, b)
    assert [r.bounds for r in first.regions] == [r.bounds for r in again.regions]


def test_registry_resolves_mrta():
    assert get_planner("MRTA") is plan


def test_waypoint_reduction_keeps_ends_and_stays_within_tolerance():
    t = np.linspace(0.0, 2.0 * np.pi, 400)
    path = np.column_stack([100.0 * t, 20.0 * np.sin(t)])
    wps = waypoints_from_path(path, 1.0)
    assert len(wps) < 60
    np.testing.assert_array_equal(wps[0], path[0])
    np.testing.assert_array_equal(wps[-1], path[-1])
    # Every path sample lies within the tolerance of the reduced polyline.
    line = LineString(wps)
    assert max(line.distance(Point(p)) for p in path) <= 1.0 + 1e-9


@pytest.mark.parametrize(
    "fleet,starts",
    [
        ([], []),
        ([robot("ground")], []),
        ([robot("ground")], [(-5.0, 0.0)]),
    ],
)
def test_bad_input_raises_value_error(fleet, starts):
    with pytest.raises(ValueError):
        plan(fleet, MAPS[0], starts, seed=0)
