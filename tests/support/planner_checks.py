"""Shared checks for planner tests: region partitions and swept-disk completeness."""
from __future__ import annotations

import numpy as np
from shapely.geometry import LineString, Point, box
from shapely.ops import unary_union

from simulation.model import MapSpec, Plan, RobotSpec


def swept_coverage_fraction(world: MapSpec, plan: Plan, fleet: list[RobotSpec]) -> float:
    """Fraction of the map within each robot's sensing radius of the straight polyline
    through its waypoints (the planner's promise, before any dynamics)."""
    swaths = []
    for robot, wps in zip(fleet, plan.waypoints):
        wps = np.asarray(wps, dtype=float)
        if len(wps) == 0:
            continue
        geom = Point(wps[0]) if len(wps) == 1 else LineString(wps)
        swaths.append(geom.buffer(robot.sensing_radius_m, quad_segs=16))
    world_box = box(0.0, 0.0, world.width_m, world.height_m)
    return unary_union(swaths).intersection(world_box).area / world_box.area


def assert_regions_partition(world: MapSpec, regions: list, rel_tol: float = 1e-3) -> None:
    """Regions are pairwise disjoint (up to boundaries) and their union is the map."""
    world_box = box(0.0, 0.0, world.width_m, world.height_m)
    total = sum(r.area for r in regions)
    union = unary_union(regions)
    assert abs(total - world_box.area) <= rel_tol * world_box.area, (total, world_box.area)
    assert abs(union.intersection(world_box).area - world_box.area) <= rel_tol * world_box.area
