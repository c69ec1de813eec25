"""DARP-W and AGD-W on polygon maps (issue 23): who may cover what, reach, blocked areas, coverage.

The maps are harbour-hetero's (harbour: a basin, a fenced yard, one depot; quay: three holes, a yard
blocking ground, a no-fly zone blocking aerial robots, two depots) and a map a ground zone cuts in
two for ground robots.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely

from simulation.evaluator import evaluate
from simulation.geometry import blocked_area, coverable_area, default_starts_xy, free_area
from simulation.model import MapSpec, NoGoZone
from simulation.planners import get_planner
from simulation.planners.weighted_polygon import (
    allocate_areas,
    attainable_coverage,
    coverage_classes,
    inside_reach,
    robot_domain,
)
from simulation.run import RunSpec, execute_plan, plan_run
from tests.support.fleets import robot

from milpdesign.decisions.trajectory import run_trajectories
from milpdesign.model.catalog import load_catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import load_study

STUDY = Path(__file__).resolve().parents[2] / "data" / "studies" / "harbour-hetero.toml"
WEIGHTED = ("DARP-W", "AGD-W")
# A map cut in two for ground robots by a zone from the bottom edge to the top one; a depot each side.
SPLIT = MapSpec("split", 300.0, 200.0, boundary_xy=((0, 0), (300, 0), (300, 200), (0, 200)),
                no_go=(NoGoZone(((140, 0), (160, 0), (160, 200), (140, 200)), ("ground",)),),
                starts_xy=((10.0, 10.0), (290.0, 10.0)))


@pytest.fixture(scope="module")
def study():
    return load_study(STUDY)


def _fleet(labels):
    return [robot(*label.split()) for label in labels]


def _run(world, planner, robots, target=0.95):
    spec = RunSpec.build(world, planner, robots, coverage_target=target)
    plan = plan_run(spec)
    return spec, plan, execute_plan(spec, plan)


@pytest.mark.parametrize("planner", WEIGHTED)
@pytest.mark.parametrize("map_name, labels", [
    ("harbour", ["aerial_l V1", "ground V1"]),
    ("quay", ["aerial_m V1", "aerial_l V2", "ground V2"]),
])
def test_regions_lie_in_each_robots_domain_and_the_run_meets_the_task(study, planner, map_name, labels):
    world = study.maps[map_name]
    robots = _fleet(labels)
    spec, plan, trajectories = _run(world, planner, robots)
    assert plan.feasible
    starts = plan.launch_points(spec.starts_xy)
    active = [j for j, w in enumerate(plan.waypoints) if len(w)]
    for j in active:  # every robot's region is what it may cover, from the part of the map it can reach
        domain = robot_domain(world, robots[j].kind, tuple(starts[j]))
        assert plan.regions[j].difference(domain.buffer(1e-6)).area <= 1e-3 * plan.regions[j].area
    for a in active:  # regions are disjoint
        for b in active:
            if a < b:
                assert plan.regions[a].intersection(plan.regions[b]).area <= 1e-3 * free_area(world).area
    for r, t in zip(robots, trajectories):  # no sample enters what blocks the robot's kind
        blocked = blocked_area(world, r.kind)
        assert blocked.is_empty or not shapely.contains_xy(blocked, t.x_m, t.y_m).any()
    evaluation = evaluate(world, robots, trajectories, cell_m=spec.cell_m, dt_s=spec.dt_s)
    assert evaluation.final_coverage >= 0.95


@pytest.mark.parametrize("planner", WEIGHTED)
def test_a_zone_blocking_ground_goes_to_the_aerial_robot(study, planner):
    world = study.maps["harbour"]
    robots = _fleet(["ground V2", "aerial_m V1"])  # the aerial robot is the slower sweeper: a small share
    _, plan, _ = _run(world, planner, robots)
    yard = shapely.Polygon(world.no_go[0].polygon_xy)
    assert plan.regions[0].intersection(yard).area <= 1e-3 * yard.area
    assert plan.regions[1].intersection(yard).area >= 0.9 * yard.area


@pytest.mark.parametrize("planner", WEIGHTED)
def test_a_ground_robot_is_given_only_the_part_of_the_map_it_can_reach(planner):
    robots = _fleet(["ground V1", "aerial_l V1"])  # ground at the left depot, aerial at the right one
    spec, plan, trajectories = _run(SPLIT, planner, robots)
    left = shapely.box(0, 0, 140, 200)
    assert plan.regions[0].difference(left).area <= 1e-6 * left.area
    assert not shapely.contains_xy(blocked_area(SPLIT, "ground"), trajectories[0].x_m, trajectories[0].y_m).any()
    assert evaluate(SPLIT, robots, trajectories, cell_m=spec.cell_m, dt_s=spec.dt_s).final_coverage >= 0.95


def test_coverage_classes_split_the_map_by_who_may_cover_it():
    robots = _fleet(["ground V1", "ground V1", "aerial_m V1"])
    starts = default_starts_xy(SPLIT, 3)  # ground at the left and right depot, the aerial robot left
    classes = {c.members: c.area for c in coverage_classes(SPLIT, robots, starts)}
    assert classes == pytest.approx({(0, 2): 140 * 200, (1, 2): 140 * 200, (2,): 20 * 200})
    assert sum(classes.values()) == pytest.approx(coverable_area(SPLIT, "aerial").area)


@pytest.mark.parametrize("targets", [[10.0, 10.0, 80.0], [60.0, 30.0, 10.0], [1.0, 1.0, 98.0]])
def test_allocation_fills_every_class_and_meets_feasible_targets(targets):
    areas, members = [40.0, 20.0, 40.0], [(0, 1, 2), (2,), (0, 2)]
    x = allocate_areas(areas, members, np.array(targets))
    assert x.sum(axis=0) == pytest.approx(areas)  # every class divided completely
    for c, m in enumerate(members):  # only among its members
        assert np.all(x[[i for i in range(3) if i not in m], c] == 0.0)
    if targets[2] >= 20.0:  # feasible: robot 2 can take the class only it may cover
        assert x.sum(axis=1) == pytest.approx(targets)
    else:
        assert x[2].sum() == pytest.approx(20.0)


@pytest.mark.parametrize("planner", WEIGHTED)
def test_a_fleet_that_cannot_see_enough_is_reported_infeasible(study, planner):
    world = study.maps["quay"]  # the no-fly zone is too large for 12 m sensors seen from outside
    robots = _fleet(["aerial_m V1", "aerial_m V2"])
    assert attainable_coverage(world, robots, default_starts_xy(world, 2)) < 0.95
    plan = get_planner(planner)(robots, world, default_starts_xy(world, 2), 0, coverage_target=0.95)
    assert not plan.feasible and plan.notes.startswith("infeasible: the fleet can reach at most")
    plan = get_planner(planner)(robots + _fleet(["ground V1"]), world, default_starts_xy(world, 3), 0,
                                coverage_target=0.95)
    assert plan.feasible


def test_lanes_across_a_hole_are_cut_at_it_for_a_ground_robot(study):
    world = study.maps["harbour"]  # basin: x 100-180, y 100-160
    lane = np.array([[20.0, 130.0], [280.0, 130.0]])
    clipped = inside_reach(world, robot("ground", "V1"), (10.0, 10.0), lane)
    assert len(clipped) == 4 and clipped[1][0] < 100 and clipped[2][0] > 180
    assert np.array_equal(inside_reach(world, robot("aerial_m", "V1"), (10.0, 10.0), lane), lane)  # flies over


@pytest.mark.parametrize("planner", WEIGHTED)
def test_exported_trajectories_never_enter_what_blocks_them(study, planner):
    catalog = load_catalog()
    for map_name, label in (("harbour", "1 aerial_m V1 + 1 ground V2"), ("quay", "1 aerial_l V1 + 1 ground V1")):
        run = run_trajectories(study, catalog, planner, Fleet.parse(label), map_name)
        assert run.spec.coverage_target == 0.95  # the design table's run
        for robot_type, t in zip(run.robot_types, run.trajectories):
            blocked = blocked_area(study.maps[map_name], catalog.robot_spec(robot_type, "V1").kind)
            assert not shapely.contains_xy(blocked, t.x_m, t.y_m).any()


def test_polygon_planner_version_enters_polygon_keys_only(study):
    robots = _fleet(["ground V1"])
    rectangle = RunSpec.build(MapSpec("M1", 400.0, 800.0), "DARP-W", robots).canonical()
    polygon = RunSpec.build(study.maps["harbour"], "DARP-W", robots).canonical()
    assert "polygon_planner_version" not in rectangle and polygon["polygon_planner_version"] >= 1
    assert "polygon_planner_version" not in RunSpec.build(study.maps["harbour"], "DARP", robots).canonical()
