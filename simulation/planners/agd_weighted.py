"""AGD-W: the Hert-Lumelsky anchored split with measured weights, own-footprint lanes, free disposal.

The paper's AGD (:mod:`.agd`) gives robot i an area share proportional to v_max,i r_s,i and
tiles every piece with cells inscribed in the sensing disk. AGD-W keeps the anchored area
decomposition (:func:`simulation.planners.partition.anchored_area_partition`, anchors = starts
projected to the map boundary, clustered anchors spread by the same sliver guard as AGD) and
changes what the shares, the anchors and the sweeps are:

* shares are the robots' *effective* coverage rates, measured with the executor and then iterated
  until the executed finish times balance (:func:`simulation.planners.weighted.balance`);
* anchors: in the starts' order along the boundary, spaced in proportion to the shares over the
  edges the fleet's starts lie on (:func:`simulation.planners.weighted.share_anchor_params`); robots
  transit from their start to their piece. With anchors at the starts (AGD), the large shares of
  robots starting side by side become long slanted wedges; measured on 3 aerial_m V1 + 3 aerial_l
  V1 (Case Study I map): 89 s to 95 % coverage instead of 99 s;
* each piece is swept by lanes spaced by that robot's own swath (:mod:`.lanes`), not by cells of
  side sqrt(2) r_s ordered by a tour: on the aerial_l V1 (r_s = 40 m) that is 76 m between lanes
  instead of 57 m, with straight lanes (few turns) instead of a Christofides tour;
* free disposal (:func:`simulation.planners.weighted.plan_with_free_disposal`): robots that
  would make the mission slower stay at their depot, named in the plan's notes;
* ``coverage_target`` (the task's required coverage, from the run spec): balancing rounds and
  free-disposal subsets are scored by the executed time to that coverage
  (:func:`simulation.planners.weighted.coverage_time_scorer`); the plan still covers everything.

Polygon maps: the anchored convex split becomes the kind-aware division of
:func:`simulation.planners.weighted_polygon.polygon_partitioner` (coverage classes of the robots'
domains, each divided by the convex decomposition and walk of Hert & Lumelsky,
:mod:`.polygon_partition`); lanes are clipped where they cross what blocks the robot
(:func:`simulation.planners.weighted_polygon.inside_reach`).

Complexity: the partition is O(n^3 V) per balancing round for n robots and V polygon vertices;
one executor call per active robot per round.

Example:
    >>> from simulation.geometry import default_starts_xy
    >>> from simulation.model import MapSpec
    >>> from milpdesign.model.catalog import load_catalog
    >>> world = MapSpec("demo", 200.0, 400.0)
    >>> fleet = [load_catalog().robot_spec("aerial_l", "V1"), load_catalog().robot_spec("ground", "V1")]
    >>> result = plan(fleet, world, default_starts_xy(world, 2), seed=0)
    >>> result.planner, len(result.waypoints)
    ('AGD-W', 2)
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from shapely.geometry import box

from simulation.model import MapSpec, Plan, RobotSpec
from simulation.planners import check_plan_inputs
from simulation.planners.agd import ANCHOR_GAP_FACTOR
from simulation.planners.lanes import lane_waypoints
from simulation.planners.partition import anchored_area_partition, spread_anchors
from simulation.planners.weighted import plan_with_free_disposal, share_anchors
from simulation.planners.weighted_polygon import inside_reach, polygon_partitioner

PLANNER_NAME = "AGD-W"


def partitioner(world: MapSpec, starts: Sequence[tuple[float, float]], fleet: Sequence[RobotSpec] = ()):
    """The partition function (active robots, weights) -> (regions, notes) for a map and the
    fleet's starts: on a rectangle anchored convex areas proportional to the weights, anchors by
    share; on a polygon map the kind-aware division of
    :func:`simulation.planners.weighted_polygon.polygon_partitioner` (who may cover what)."""
    if not world.is_rectangle:
        return polygon_partitioner(world, starts, fleet)
    world_box = box(0.0, 0.0, world.width_m, world.height_m)
    anchors_of = share_anchors(world, starts)

    def partition(active: Sequence[int], weights: np.ndarray):
        areas = weights / weights.sum() * world_box.area
        anchors = anchors_of(active, areas / areas.sum())
        spread = spread_anchors(world_box, anchors, areas, ANCHOR_GAP_FACTOR)
        moved = sum(math.dist(a, b) > 1e-9 * world_box.length for a, b in zip(anchors, spread))
        notes = f"sliver guard: {moved} clustered anchors spread along the boundary" if moved else ""
        return anchored_area_partition(world_box, spread if moved else anchors, areas), notes

    return partition


def plan(fleet: Sequence[RobotSpec], world: MapSpec, starts: Sequence[tuple[float, float]], seed: int, *,
         coverage_target: float | None = None) -> Plan:
    """AGD-W plan: per robot a convex piece (empty when idle) and its lane waypoints. The plan
    is deterministic and does not use ``seed`` (no random choice is made)."""
    check_plan_inputs(PLANNER_NAME, fleet, world, starts)
    bounds = (0.0, 0.0, world.width_m, world.height_m)

    def cover(region, robot: RobotSpec, start):
        waypoints = lane_waypoints(region, robot.sensing_radius_m, start, bounds)
        return waypoints if world.is_rectangle else inside_reach(world, robot, start, waypoints)

    return plan_with_free_disposal(PLANNER_NAME, fleet, starts, lambda at, robots: partitioner(world, at, robots),
                                   cover, world=world, coverage_target=coverage_target)
