"""Executor on polygon maps: links around blocked areas, and runs that still enter them fail."""
from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings, strategies as st
from shapely.geometry import Polygon

from simulation.avoidance import first_blocked_sample, route_waypoints
from simulation.executor import BlockedZoneError, execute
from simulation.geometry import blocked_area, reachable_area
from simulation.model import MapSpec, NoGoZone
from simulation.run import RunSpec, simulate
from tests.support.fleets import robot

SQUARE = ((0.0, 0.0), (600.0, 0.0), (600.0, 300.0), (0.0, 300.0))
ZONE = NoGoZone(((250.0, 50.0), (350.0, 50.0), (350.0, 250.0), (250.0, 250.0)), ("ground",))
WORLD = MapSpec("z", 600.0, 300.0, (), SQUARE, (), (ZONE,))


def test_ground_link_goes_around_the_zone_and_aerial_flies_over():
    ground = execute(robot("ground"), (100.0, 150.0), np.array([[500.0, 150.0]]), world=WORLD)
    assert first_blocked_sample(WORLD, "ground", ground.x_m, ground.y_m) is None
    length = np.sum(np.hypot(np.diff(ground.x_m), np.diff(ground.y_m)))
    # shortest way round: via two corners of the zone grown by the clearance c = 2 r_turn + 1 m
    c = 3.0
    around = 2 * math.hypot(150.0 - c, 100.0 + c) + 100.0 + 2 * c
    assert around < length < 1.01 * around
    aerial = execute(robot("aerial_m"), (100.0, 150.0), np.array([[500.0, 150.0]]), world=WORLD)
    assert np.sum(np.hypot(np.diff(aerial.x_m), np.diff(aerial.y_m))) == pytest.approx(400.0, abs=1e-6)


def test_route_is_the_visibility_graph_shortest_path():
    routed = route_waypoints(WORLD, "ground", (100.0, 150.0), np.array([[500.0, 140.0]]), 5.0)
    # detour through two grown corners on the side nearer the target's offset
    assert len(routed) == 3 and np.allclose(routed[-1], (500.0, 140.0))
    assert {tuple(p) for p in routed[:2]} in ({(245.0, 45.0), (355.0, 45.0)}, {(245.0, 255.0), (355.0, 255.0)})


def test_run_entering_a_blocked_zone_fails_with_the_reason():
    inside = MapSpec("z", 600.0, 300.0, (), SQUARE, (), (ZONE,), ((100.0, 150.0),))
    with pytest.raises(BlockedZoneError, match="blocked for ground robots"):
        execute(robot("ground"), (100.0, 150.0), np.array([[300.0, 150.0]]), world=inside)
    spec = RunSpec.build(inside, "DARP", [robot("ground")])
    result = simulate(spec)
    assert result.ok  # DARP keeps the ground robot's waypoints out of the zone ...
    spec_aerial = RunSpec.build(inside, "DARP", [robot("aerial_l")])
    assert simulate(spec_aerial).ok  # ... and an aerial robot may fly over it


@st.composite
def polygon_maps(draw):
    """A star-shaped boundary around the centre of a 400 m square with 1-2 ground zones and a hole."""
    n = draw(st.integers(5, 9))
    radii = draw(st.lists(st.floats(120.0, 195.0), min_size=n, max_size=n))
    angles = np.sort(np.asarray(draw(st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n, unique=True)))) * 2 * math.pi
    boundary = tuple((200.0 + r * math.cos(a), 200.0 + r * math.sin(a)) for r, a in zip(radii, angles))
    assume_valid = Polygon(boundary)
    if not assume_valid.is_valid or assume_valid.area < 1e4:
        boundary = ((5.0, 5.0), (395.0, 5.0), (395.0, 395.0), (5.0, 395.0))
    zones = []
    for _ in range(draw(st.integers(1, 2))):
        x, y = draw(st.floats(80.0, 260.0)), draw(st.floats(80.0, 260.0))
        w, h = draw(st.floats(15.0, 60.0)), draw(st.floats(15.0, 60.0))
        zones.append(NoGoZone(((x, y), (x + w, y), (x + w, y + h), (x, y + h)), ("ground",)))
    hx, hy = draw(st.floats(120.0, 240.0)), draw(st.floats(120.0, 240.0))
    hole = ((hx, hy), (hx + 20.0, hy), (hx + 10.0, hy + 25.0))
    if not Polygon(boundary).contains(Polygon(hole)):
        hole = None
    return MapSpec("random", max(x for x, _ in boundary), max(y for _, y in boundary), (), boundary,
                   (hole,) if hole else (), tuple(zones))


@settings(max_examples=25, deadline=None)
@given(world=polygon_maps(), seed=st.integers(0, 2**16), variant=st.sampled_from(["V1", "V2"]))
def test_ground_samples_never_enter_blocked_areas(world, seed, variant):
    reach = reachable_area(world, "ground")
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = reach.bounds
    points = rng.uniform((x0, y0), (x1, y1), size=(200, 2))
    # random points, then one on each side of every zone, so that links cross the zones
    sides = []
    for zone in world.no_go:
        (zx0, zy0), (zx1, _), (_, zy1) = zone.polygon_xy[:3]
        sides += [(zx0 - 15.0, 0.5 * (zy0 + zy1)), (zx1 + 15.0, 0.5 * (zy0 + zy1))]
    points = np.vstack([points[:4], sides, points[4:6]])
    points = points[shapely.contains_xy(reach.buffer(-2.0), points[:, 0], points[:, 1])]
    assume(len(points) >= 2 and shapely.LineString(points).intersects(blocked_area(world, "ground")))
    traj = execute(robot("ground", variant), tuple(points[0]), points[1:], world=world)
    blocked = blocked_area(world, "ground")
    assert not shapely.contains_xy(blocked, traj.x_m, traj.y_m).any()
    assert np.allclose((traj.x_m[-1], traj.y_m[-1]), points[-1], atol=1e-6)



@settings(max_examples=8, deadline=None)
@given(world=polygon_maps(), planner=st.sampled_from(["AGD", "DARP", "MRTA"]))
def test_planned_ground_runs_stay_out_of_blocked_areas(world, planner):
    """Planner and executor together, as a run: a ground robot and an aerial one on a random map."""
    from simulation.run import execute_plan, plan_run
    spec = RunSpec.build(world, planner, [robot("ground", "V2"), robot("aerial_l")])
    trajectories = execute_plan(spec, plan_run(spec))
    ground = trajectories[0]
    assert not shapely.contains_xy(blocked_area(world, "ground"), ground.x_m, ground.y_m).any()


def test_aerial_robot_avoids_a_no_fly_zone_but_crosses_holes():
    hole = ((120.0, 100.0), (180.0, 100.0), (180.0, 200.0), (120.0, 200.0))
    no_fly = MapSpec("nf", 600.0, 300.0, (), SQUARE, (hole,), (NoGoZone(ZONE.polygon_xy, ("aerial",)),))
    traj = execute(robot("aerial_l"), (50.0, 150.0), np.array([[550.0, 150.0], [50.0, 160.0]]), world=no_fly)
    assert not shapely.contains_xy(Polygon(ZONE.polygon_xy), traj.x_m, traj.y_m).any()
    assert shapely.contains_xy(Polygon(no_fly.holes_xy[0]), traj.x_m, traj.y_m).any()  # flies over the hole
    ground = execute(robot("ground"), (50.0, 150.0), np.array([[550.0, 150.0]]), world=no_fly)
    assert not shapely.contains_xy(Polygon(no_fly.holes_xy[0]), ground.x_m, ground.y_m).any()
    assert shapely.contains_xy(Polygon(ZONE.polygon_xy), ground.x_m, ground.y_m).any()  # the zone blocks aerial only
