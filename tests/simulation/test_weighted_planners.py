"""DARP-W and AGD-W: own-footprint lanes, weighted shares, free disposal, monotonicity, completeness."""
from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon, box
from shapely.ops import unary_union

from simulation.executor import execute
from simulation.geometry import default_starts_xy, free_area_m2
from simulation.model import MapSpec
from simulation.planners import PLANNER_MODULES, agd_weighted, darp_weighted, get_planner
from simulation.planners.darp import _region_geometry
from simulation.planners.lanes import LANE_FILL, lane_waypoints
from simulation.planners.weighted import MIN_SHARE, balanced_areas, effective_rate_m2ps, idle_robots, shares_error
from simulation.run import RunSpec, simulate
from tests.support.fleets import robot
from tests.support.planner_checks import assert_regions_partition

NEW_PLANNERS = ("DARP-W", "AGD-W")
SMALL = MapSpec("small", 160.0, 320.0)


def makespan_s(fleet, starts, plan) -> float:
    return max(execute(r, s, w).duration_s for r, s, w in zip(fleet, starts, plan.waypoints))


def swath(waypoints: np.ndarray, radius_m: float):
    geom = Point(waypoints[0]) if len(waypoints) == 1 else LineString(waypoints)
    return geom.buffer(radius_m, quad_segs=32)


@pytest.mark.parametrize("region", [
    box(0, 0, 100, 400),
    box(0, 0, 100, 100).difference(box(30, 30, 70, 100)),  # U shape: two lane pieces per band
    Polygon([(0, 0), (200, 0), (60, 300)]),  # slanted triangle: a tilted sweep
    box(0, 0, 200, 200).difference(box(80, 80, 120, 120)),  # a hole
])
def test_lanes_cover_any_region_within_the_sensing_radius(region):
    r_s = 12.0
    wps = lane_waypoints(region, r_s, (0.0, 0.0), bounds=(0.0, 0.0, 200.0, 400.0))
    missed = region.difference(swath(wps, r_s)).area
    assert missed <= 1e-6 * region.area
    # lanes are spaced by the robot's own swath: about area / (2 LANE_FILL r_s) of path, not more
    # than one extra lane per piece (a cell grid of side sqrt(2) r_s needs ~1.41x this).
    length = LineString(wps).length if len(wps) > 1 else 0.0
    assert length <= 1.25 * region.area / (2 * LANE_FILL * r_s) + 2 * 200.0


def test_lanes_of_a_big_sensor_are_wider_than_the_paper_darp_grid():
    # aerial_l V1 (r_s = 40 m) on a 228 m wide strip: 2 lanes 76 m apart (the paper's DARP on a
    # fleet with an aerial_m sweeps this at ~24 m sub-cells: 10 lanes).
    wps = lane_waypoints(box(0, 0, 152, 800), 40.0, (0.0, 0.0))
    assert sorted(set(np.round(wps[:, 0], 6))) == [38.0, 114.0]


def test_effective_rate_is_below_the_ideal_swath_rate():
    for kind in [("aerial_m", "V1"), ("aerial_l", "V1"), ("ground", "V2")]:
        r = robot(*kind)
        rate = effective_rate_m2ps(r)
        assert 0.3 * 2 * r.sensing_radius_m * r.v_max_mps < rate < 2 * r.sensing_radius_m * r.v_max_mps


@pytest.mark.parametrize("weights", [np.array([1.0, 2.0, 4.0]), np.array([0.08, 0.46, 0.46])])
def test_darp_w_shares_within_5_percent_of_targets(weights):
    starts = default_starts_xy(SMALL, 3)
    cells, _ = darp_weighted.partitioner(SMALL, starts, seed=0)([0, 1, 2], weights)
    assert shares_error(cells, weights) <= 0.05
    regions = [_region_geometry(c.grid, np.argwhere(c.mask), SMALL) for c in cells]
    assert_regions_partition(SMALL, regions)
    assert all(r.geom_type == "Polygon" for r in regions)  # connected


def test_agd_w_shares_match_targets_and_partition_the_map():
    starts = default_starts_xy(SMALL, 4)
    weights = np.array([1.0, 5.0, 5.0, 2.0])
    regions, _ = agd_weighted.partitioner(SMALL, starts)([0, 1, 2, 3], weights)
    assert shares_error(regions, weights) <= 1e-6
    assert_regions_partition(SMALL, regions)


@pytest.mark.parametrize("planner", NEW_PLANNERS)
def test_adding_a_robot_never_slows_the_mission_by_more_than_1_percent(planner):
    # Robots keep their starts when one is appended; the new robot starts further along the edge.
    kinds = [("aerial_l", "V1"), ("ground", "V1"), ("aerial_m", "V1"), ("aerial_l", "V2")]
    starts = [(20.0 + 24.0 * k, 0.0) for k in range(len(kinds))]
    plan = get_planner(planner)
    previous = None
    for n in range(1, len(kinds) + 1):
        fleet = [robot(*k) for k in kinds[:n]]
        time_s = makespan_s(fleet, starts[:n], plan(fleet, SMALL, starts[:n], 0))
        if previous is not None:
            assert time_s <= 1.01 * previous, (n, time_s, previous)
        previous = time_s


def coverage_time_s(planner, fleet, target=0.95) -> float:
    """Time to ``target`` coverage of SMALL by the evaluator, the design table's measure, with the
    run's default starts (evenly spaced over the whole fleet) and the target passed to the planner."""
    result = simulate(RunSpec.build(SMALL, planner, fleet, coverage_target=target))
    assert result.ok, result.error
    return result.evaluation.time_to_coverage_s(target)


# DARP-W's bound is looser: no subset of the larger fleet can reproduce the smaller fleet's starts
# (its sub-fleets are planned at their own starts, then flown from the larger fleet's); measured
# 1.2 % here (45.2 s vs 44.7 s at 4 robots; 2.2 % before sub-fleets were planned as their own
# runs), the same order as in benchmarks/bench_hetero.py.
@pytest.mark.parametrize("planner, tolerance", [("DARP-W", 0.02), ("AGD-W", 0.01)])
def test_adding_a_robot_that_moves_the_others_starts_never_slows_the_task_much(planner, tolerance):
    # The design table's case: a fleet of n + 1 robots starts evenly spaced along y = 0 over
    # n + 1 slots, so appending a robot moves every other start; the time measured is the time
    # to the task's coverage (95 %). Includes a slow ground robot and a second aerial_m, which the
    # planners must idle or give a small share.
    kinds = [("aerial_l", "V2"), ("ground", "V1"), ("aerial_m", "V1"), ("ground", "V1"), ("aerial_m", "V1")]
    times = [coverage_time_s(planner, [robot(*k) for k in kinds[:n]]) for n in range(1, len(kinds) + 1)]
    for n in range(1, len(kinds)):
        assert times[n] <= (1.0 + tolerance) * min(times[:n]), (n, times)


def test_balanced_areas_equalise_finish_times_and_drop_late_robots():
    rates, transit = np.array([2.0, 1.0, 1.0]), np.array([10.0, 0.0, 30.0])
    areas = balanced_areas(rates, transit, 400.0)
    finish = transit + areas / rates
    assert areas.sum() == pytest.approx(400.0) and np.ptp(finish) == pytest.approx(0.0, abs=1e-9)
    # a robot whose transit alone outlasts the others' finish gets only the minimum share
    areas = balanced_areas(rates, np.array([10.0, 0.0, 1e4]), 400.0)
    assert areas[2] == pytest.approx(MIN_SHARE * 400.0)
    assert 10.0 + areas[0] / 2.0 == pytest.approx(areas[1] / 1.0)


@pytest.mark.parametrize("planner", NEW_PLANNERS)
def test_idle_robots_are_reported_and_draw_no_energy(planner):
    # Two slow ground robots beside two aerial_l on a small map, at a 95 % task: the ground robot
    # starting at the corner would finish its share after the aerial_l have covered 95 %, so at
    # least one ground robot stays at its depot.
    fleet = [robot("ground"), robot("aerial_l"), robot("aerial_l"), robot("ground")]
    result = simulate(RunSpec.build(SMALL, planner, fleet, coverage_target=0.95))
    assert result.ok, result.error
    idle = idle_robots(result.notes)
    assert idle and set(idle) <= {0, 3}
    for j in idle:
        assert result.robots[j].n_waypoints == 0 and result.robots[j].final_energy_wh == 0.0
        assert f"robot {j} ({fleet[j].label})" in result.notes
    assert result.evaluation.final_coverage == 1.0


@pytest.mark.parametrize("planner", NEW_PLANNERS)
def test_every_cell_assigned_once_and_covered(planner):
    fleet = [robot("aerial_m", "V2"), robot("aerial_l", "V1"), robot("ground", "V2")]
    starts = default_starts_xy(SMALL, 3)
    plan = get_planner(planner)(fleet, SMALL, starts, 0)
    active = [r for r in plan.regions if not r.is_empty]
    assert_regions_partition(SMALL, active)
    for k, a in enumerate(active):
        for b in active[k + 1:]:
            assert a.intersection(b).area <= 1e-6 * free_area_m2(SMALL)
    swaths = [swath(w, r.sensing_radius_m) for r, w in zip(fleet, plan.waypoints) if len(w)]
    assert box(0, 0, SMALL.width_m, SMALL.height_m).difference(unary_union(swaths)).area <= 1e-6 * free_area_m2(SMALL)
    wps = np.vstack([w for w in plan.waypoints if len(w)])
    assert wps.min() >= 0.0 and np.all(wps.max(axis=0) <= [SMALL.width_m, SMALL.height_m])


@pytest.mark.parametrize("planner", NEW_PLANNERS)
def test_new_planners_are_registered_and_deterministic(planner):
    assert planner in PLANNER_MODULES
    fleet = [robot("aerial_l", "V2"), robot("ground")]
    starts = default_starts_xy(SMALL, 2)
    a, b = (get_planner(planner)(fleet, SMALL, starts, 3) for _ in range(2))
    assert a.notes == b.notes and all(np.array_equal(x, y) for x, y in zip(a.waypoints, b.waypoints))


def test_idle_robots_parses_notes():
    notes = ("sliver guard: 1 clustered anchors spread; "
             "idle at depot (free disposal): robot 0 (aerial_m:V1), robot 3 (ground:V2)")
    assert idle_robots(notes) == [0, 3]
    assert idle_robots("") == []


CS1 = MapSpec("M1", 400.0, 800.0)  # Case Study I's map


# Fleets with one extra slow robot against the same fleet without it, at the design table's
# default starts (evenly spaced over the whole fleet, so the larger fleet's starts differ) and its
# 95 % task. Before sub-fleets were planned as their own runs (free disposal screened subsets at
# the larger fleet's starts and greedily), both failed: on Case Study I's map (its worst DARP-W
# row) 161.3 s vs 131.5 s, on the small map 37.3 s vs 36.9 s (1.1 %).
@pytest.mark.parametrize("world, extra, base", [
    (CS1, [("aerial_m", "V1")], [("aerial_l", "V2"), ("aerial_l", "V2"), ("ground", "V2"), ("ground", "V2")]),
    (SMALL, [], [("aerial_l", "V1"), ("ground", "V2"), ("ground", "V2"), ("ground", "V2")]),
])
def test_an_extra_slow_robot_never_slows_the_fleet_by_more_than_1_percent(world, extra, base):
    sub = base if extra else base[:-1]  # the small case: the fleet without its last ground robot
    times = []
    for kinds in (extra + base, sub):
        result = simulate(RunSpec.build(world, "DARP-W", [robot(*k) for k in kinds], coverage_target=0.95))
        assert result.ok, result.error
        times.append(result.evaluation.time_to_coverage_s(0.95))
    assert times[0] <= 1.01 * times[1], times


@pytest.mark.parametrize("planner", NEW_PLANNERS)
def test_sub_fleet_memo_does_not_change_plans(planner):
    # Sub-fleet plans are memoised per process; a plan must not depend on what ran before it.
    from simulation.planners import weighted
    fleet = [robot("aerial_m", "V1"), robot("aerial_l", "V2"), robot("ground", "V1"), robot("ground", "V1")]
    plan = get_planner(planner)

    def run(kinds):
        return plan(kinds, SMALL, default_starts_xy(SMALL, len(kinds)), 0, coverage_target=0.95)

    weighted.clear_subfleet_plans()
    cold = run(fleet)
    weighted.clear_subfleet_plans()
    run(fleet[1:3])  # a sub-fleet first: its plan is then read from the memo
    warm = run(fleet)
    assert cold.notes == warm.notes
    assert all(np.array_equal(a, b) for a, b in zip(cold.waypoints, warm.waypoints))
    assert weighted._SUBFLEET_PLANS  # the memo was used


def test_a_deployed_sub_fleet_launches_where_that_fleet_starts():
    """On Case Study I's map, aerial_m V1 + aerial_l V2 + ground V2 idles its aerial_m and deploys the
    other two as the 2-robot fleet deploys itself: launch points are that fleet's default starts, the
    idle robot keeps its own, the executed trajectories begin there, and the row is not slower than
    the sub-fleet's own run (flown from the 3-robot starts it was 2.4 % slower)."""
    from simulation.run import execute_plan, plan_run
    kinds = [("aerial_m", "V1"), ("aerial_l", "V2"), ("ground", "V2")]
    spec = RunSpec.build(CS1, "DARP-W", [robot(*k) for k in kinds], coverage_target=0.95)
    plan = plan_run(spec)
    assert idle_robots(plan.notes) == [0] and "launched from the default starts of a 2-robot fleet" in plan.notes
    assert plan.launch_points(spec.starts_xy) == [spec.starts_xy[0], *default_starts_xy(CS1, 2)]
    for trajectory, xy in zip(execute_plan(spec, plan), plan.launch_points(spec.starts_xy)):
        assert (trajectory.x_m[0], trajectory.y_m[0]) == pytest.approx(xy)
    sub = RunSpec.build(CS1, "DARP-W", [robot(*k) for k in kinds[1:]], coverage_target=0.95)
    fleet_s, sub_s = (simulate(s).evaluation.time_to_coverage_s(0.95) for s in (spec, sub))
    assert fleet_s <= sub_s * 1.001
