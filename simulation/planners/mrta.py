"""MRTA planner: decomposition, model-based allocation by predicted makespan, ergodic coverage.

Reference: X. Hu et al., "Large-scale heterogeneous multi-robot coverage via domain
decomposition and generative allocation" (WAFR 2022 / arXiv), simplified as in the paper's
Section 6 ("Planning Algorithms", MRTA paragraph): only subregion assignment and ergodic
planning, uniform terrain, each robot's dynamics from the actuation catalog. Ergodic coverage is
spectral multiscale coverage (:mod:`simulation.planners.ergodic`, Mathew & Mezic 2011).

What this module does:

1. Predicted performance. Robot j sweeps at rate a_j = 2 r_s,j v_max,j (m^2/s, uniform terrain),
   and its ergodic coverage of a region of area A_j is predicted to take
   ERGODIC_OVERHEAD * A_j / a_j, plus the travel time d_j / v_max,j from its start to the
   region (straight line to the region's nearest point). ERGODIC_OVERHEAD = 2.2 is the ratio of
   SMC path length to lawnmower length A / (2 r_s) measured for the 97 % stop criterion
   (2.0 to 2.7 on single regions; with 2.2 the realised/predicted finish time of 16 random
   fleets' robots averaged 1.00, sd 0.21).
2. Decomposition. The map is cut into rectangles sized from the fleet by a guillotine tree:
   each rectangle is cut across its longer side, between two groups of its robots whose shares
   of the area are closest to one half, recursively down to one robot per rectangle (near-square
   cells, no slivers: SMC needs several footprints across a region to steer). Robots are kept
   in order of their start coordinate along the cut axis (nobody crosses another's region to
   reach its own); ties, such as the default starts all on the edge y = 0, go slowest first, so
   the slow robots get the regions nearest the starts and travel least.
3. Allocation (model-based). For the tree, the predicted makespan
   T = max_j (d_j / v_j + ERGODIC_OVERHEAD A_j / a_j) with sum_j A_j = W H is minimised by
   equal finish times: A_j = a_j (T - d_j / v_j) / ERGODIC_OVERHEAD, hence
   T = (ERGODIC_OVERHEAD W H + sum_j a_j d_j / v_j) / sum_j a_j. Travel depends on the layout,
   so areas and layout are iterated to a fixed point (damped, at most 30 rounds; a robot whose
   share would fall below MIN_AREA_FRACTION of an equal share is pinned there). The tree is
   built once, from areas proportional to a_j.
4. Trajectories. Each robot runs single-agent SMC in its rectangle, starting from its start
   projected into the rectangle, until 97 % of the rectangle is covered (coarse raster) or the
   horizon cap; its path is reduced to waypoints by Douglas-Peucker with tolerance
   WAYPOINT_TOLERANCE_FRACTION * r_s (straight segments between waypoints keep the sweep within
   that tolerance). The 97 % is the default; a run for a task passes the task's required coverage
   plus :data:`simulation.planners.COVERAGE_MARGIN` (``coverage_target``), so a task asking for
   more than 97 % is not infeasible by construction. The first waypoint lies in the robot's
   rectangle; the executor supplies the transit from the start.

Departures from Hu et al.:

* Their allocation is generative (learnt from simulated team performance over terrain types);
  ours is model-based and exact for the linear rate model above, as the paper's uniform-terrain
  simplification allows.
* Their subregions come from the terrain and each receives a team; here the subregions are
  sized to the fleet and each team has exactly one robot. With rates that add linearly, a shared
  subregion predicts no faster than splitting it between the same robots, and splitting avoids
  duplicated sweeps, so teams of one are the optimum of our model. Consequently the reported
  regions (one rectangle per robot) partition the map.
* Robots move at v_max in the ergodic integration (the speed only scales time for a single
  agent; the executor applies turn and acceleration limits later).

Complexity: O(N^2) for the allocation, O(sum_j steps_j K_j^2) for the ergodic runs (K_j <= 48).

Example:
    >>> from simulation.geometry import default_starts_xy
    >>> from simulation.model import MapSpec
    >>> from milpdesign.model.catalog import load_catalog
    >>> robot = load_catalog().robot_spec  # (type, variant) -> RobotSpec
    >>> world = MapSpec("demo", 400.0, 800.0)
    >>> fleet = [robot("aerial_l", "V1"), robot("ground", "V1")]
    >>> plan_ = plan(fleet, world, default_starts_xy(world, 2), seed=0)
    >>> len(plan_.waypoints), plan_.planner
    (2, 'MRTA')
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, box

from simulation.geometry import INSIDE_MARGIN_M, coverable_area, free_area, free_area_m2, move_inside, reachable_area
from simulation.model import MapSpec, Plan, RobotSpec
from simulation.planners import check_plan_inputs
from simulation.planners.ergodic import smc_coverage

ERGODIC_OVERHEAD = 2.2
MIN_AREA_FRACTION = 0.05
WAYPOINT_TOLERANCE_FRACTION = 0.2
COVERAGE_TARGET = 0.97
_CUT_BISECTIONS = 40  # bisection steps placing a cut by free area (polygon maps): 2^-40 of the side


Rect = tuple[float, float, float, float]  # (x0, y0, x1, y1) in metres


@dataclass(frozen=True)
class Allocation:
    """One rectangle per robot in fleet order, and the predicted finish time of each robot."""

    rects_m: list[Rect]
    predicted_finish_s: np.ndarray

    @property
    def predicted_makespan_s(self) -> float:
        return float(self.predicted_finish_s.max())


def sweep_rate_m2ps(robot: RobotSpec) -> float:
    """Predicted coverage rate on uniform terrain: swath width 2 r_s times v_max."""
    return 2.0 * robot.sensing_radius_m * robot.v_max_mps


def _cut(rect: Rect, fraction: float, across_y: bool, area=None) -> tuple[Rect, Rect]:
    """Split ``rect`` into (low, high) parts, the low part holding ``fraction`` of the area (of
    the rectangle, or with ``area`` of the part of ``area`` inside it: found by bisection)."""
    x0, y0, x1, y1 = rect
    if area is not None:
        # shapely's vectorised functions, not the geometry classes: the same GEOS operations on the
        # same vertices (shapely.box lists them as shapely.geometry.box does), without the Python
        # object per bisection step that cost more than GEOS's intersection itself
        inside = shapely.area(shapely.intersection(area, shapely.box(*rect)))
        lo, hi = (y0, y1) if across_y else (x0, x1)
        for _ in range(_CUT_BISECTIONS):
            mid = 0.5 * (lo + hi)
            part = shapely.box(x0, y0, x1, mid) if across_y else shapely.box(x0, y0, mid, y1)
            lo, hi = (mid, hi) if shapely.area(shapely.intersection(area, part)) < fraction * inside else (lo, mid)
        cut = 0.5 * (lo + hi)
        return ((x0, y0, x1, cut), (x0, cut, x1, y1)) if across_y else ((x0, y0, cut, y1), (cut, y0, x1, y1))
    if across_y:
        y = y0 + fraction * (y1 - y0)
        return (x0, y0, x1, y), (x0, y, x1, y1)
    x = x0 + fraction * (x1 - x0)
    return (x0, y0, x, y1), (x, y0, x1, y1)


def _build_tree(members: list[int], rect: Rect, areas: np.ndarray, starts_xy: np.ndarray, speed: np.ndarray,
                area=None):
    """Guillotine tree: a leaf is a robot index, a node is (across_y, low subtree, high subtree).

    Each rectangle is cut across its longer side, at the prefix of the ordered members whose area
    share is closest to one half (near-square cells). Members are ordered by their start
    coordinate along the cut axis, ties (e.g. all starts on one edge) by speed, slowest first.
    """
    if len(members) == 1:
        return members[0]
    x0, y0, x1, y1 = rect
    across_y = (y1 - y0) >= (x1 - x0)
    axis = 1 if across_y else 0
    order = sorted(members, key=lambda j: (starts_xy[j, axis], speed[j], j))
    shares = np.cumsum(areas[order])[:-1] / areas[order].sum()
    k = int(np.argmin(np.abs(shares - 0.5))) + 1
    low, high = _cut(rect, float(shares[k - 1]), across_y, area)
    return (across_y, _build_tree(order[:k], low, areas, starts_xy, speed, area),
            _build_tree(order[k:], high, areas, starts_xy, speed, area))


def _tree_members(tree) -> list[int]:
    return [tree] if isinstance(tree, int) else _tree_members(tree[1]) + _tree_members(tree[2])


def _layout(tree, rect: Rect, areas: np.ndarray, rects: list, area=None) -> None:
    """Fill ``rects[j]`` for every leaf j of ``tree``, cutting ``rect`` in proportion to ``areas``."""
    if isinstance(tree, int):
        rects[tree] = rect
        return
    across_y, low_tree, high_tree = tree
    fraction = areas[_tree_members(low_tree)].sum() / areas[_tree_members(tree)].sum()
    low, high = _cut(rect, float(fraction), across_y, area)
    _layout(low_tree, low, areas, rects, area)
    _layout(high_tree, high, areas, rects, area)


def _travel_s(starts_xy: np.ndarray, rects: list, speed: np.ndarray) -> np.ndarray:
    """Straight-line time from each start to the nearest point of its rectangle."""
    lo = np.array([r[:2] for r in rects])
    hi = np.array([r[2:] for r in rects])
    return np.hypot(*(np.clip(starts_xy, lo, hi) - starts_xy).T) / speed


def equal_finish_areas(
    rate_m2ps: np.ndarray, travel_s: np.ndarray, total_area_m2: float, min_area_m2: float
) -> np.ndarray:
    """Areas A_j (summing to the total) with equal predicted finish d_j + k A_j / a_j = T.

    T = (k A + sum a_j d_j) / sum a_j over the free robots; a robot whose area would fall below
    ``min_area_m2`` (its travel alone exceeds T) is pinned at that minimum and T re-solved.
    O(N^2) worst case. Example (k = ERGODIC_OVERHEAD):

    >>> equal_finish_areas(np.array([1.0, 3.0]), np.zeros(2), 100.0, 1.0)
    array([25., 75.])
    """
    n = len(rate_m2ps)
    if min_area_m2 * n > total_area_m2:
        raise ValueError("the minimum areas exceed the total area")
    pinned = np.zeros(n, dtype=bool)
    while True:
        free = ~pinned
        free_area = total_area_m2 - min_area_m2 * pinned.sum()
        makespan_s = (ERGODIC_OVERHEAD * free_area + np.sum(rate_m2ps[free] * travel_s[free])) / rate_m2ps[free].sum()
        areas = np.where(pinned, min_area_m2, rate_m2ps * (makespan_s - travel_s) / ERGODIC_OVERHEAD)
        newly = free & (areas < min_area_m2)
        if not newly.any():
            return areas
        pinned |= newly


def allocate(fleet: Sequence[RobotSpec], world: MapSpec, starts: Sequence[tuple[float, float]]) -> Allocation:
    """Rectangles for ``fleet`` that equalise predicted finish times (travel + ergodic coverage).

    See the module docstring (steps 2 and 3). O(N^2) per fixed-point round, at most 30 rounds.
    """
    n = len(fleet)
    starts_xy = np.asarray(starts, dtype=float).reshape(n, 2)
    rate = np.array([sweep_rate_m2ps(r) for r in fleet])
    speed = np.array([r.v_max_mps for r in fleet])
    world_rect = (0.0, 0.0, float(world.width_m), float(world.height_m))
    area_m2 = free_area_m2(world)
    free = None if world.is_rectangle else free_area(world)  # polygon map: cuts balance free area
    min_area = MIN_AREA_FRACTION * area_m2 / n
    areas = area_m2 * rate / rate.sum()
    tree = _build_tree(list(range(n)), world_rect, areas, starts_xy, speed, free)
    rects: list = [None] * n
    for _ in range(30):
        _layout(tree, world_rect, areas, rects, free)
        target = equal_finish_areas(rate, _travel_s(starts_xy, rects, speed), area_m2, min_area)
        change = np.max(np.abs(target - areas)) / area_m2
        areas = 0.5 * (areas + target)  # damped: travel moves with the layout
        if change < 1e-4:
            break
    _layout(tree, world_rect, areas, rects, free)
    if free is None:
        rect_area = np.array([(r[2] - r[0]) * (r[3] - r[1]) for r in rects])
    else:
        rect_area = np.array([free.intersection(box(*r)).area for r in rects])
    finish_s = _travel_s(starts_xy, rects, speed) + ERGODIC_OVERHEAD * rect_area / rate
    return Allocation(rects_m=list(rects), predicted_finish_s=finish_s)


def waypoints_from_path(path_xy: np.ndarray, tolerance_m: float) -> np.ndarray:
    """Douglas-Peucker reduction of a sampled path (keeps both ends)."""
    if len(path_xy) < 3:
        return np.asarray(path_xy, dtype=float)
    return np.asarray(LineString(path_xy).simplify(tolerance_m, preserve_topology=False).coords)


def _smc_region(world: MapSpec, robot: RobotSpec, rect: Rect):
    """What a robot's ergodic coverage targets on a polygon map: its rectangle's part of the area
    its kind can cover (of the free area, if a zone blocking it fills the rectangle)."""
    mine = coverable_area(world, robot.kind).intersection(box(*rect))
    return mine if mine.area > 0 else free_area(world).intersection(box(*rect))


def plan(fleet: Sequence[RobotSpec], world: MapSpec, starts: Sequence[tuple[float, float]], seed: int, *,
         coverage_target: float = COVERAGE_TARGET) -> Plan:
    """MRTA plan: one rectangle per robot (partitioning the map) and its ergodic waypoints; each
    robot stops when ``coverage_target`` of its rectangle is covered (or at the horizon cap).

    Polygon maps: the guillotine cuts balance the free area (boundary minus holes) instead of
    the rectangle's, each robot's ergodic target is uniform on its rectangle's part of the area
    its kind can cover (:func:`_smc_region`), waypoints inside a zone blocking the robot move just
    outside it, and the regions are the rectangles clipped to the free area."""
    check_plan_inputs("MRTA", fleet, world, starts)
    allocation = allocate(fleet, world, starts)
    waypoints, notes = [], []
    for j, (robot, rect) in enumerate(zip(fleet, allocation.rects_m)):
        robot_seed = int(np.random.SeedSequence([seed, j]).generate_state(1)[0])
        target = None if world.is_rectangle else _smc_region(world, robot, rect)
        run = smc_coverage(rect, [starts[j]], [robot.v_max_mps], [robot.sensing_radius_m], robot_seed,
                           coverage_target=coverage_target, region=target)
        if not run.reached_target:
            notes.append(f"robot {j} ({robot.label}) stopped at the horizon cap with {run.coverage_fraction:.1%} "
                         "of its region")
        wp = waypoints_from_path(run.paths_xy[0], WAYPOINT_TOLERANCE_FRACTION * robot.sensing_radius_m)
        if not world.is_rectangle:  # SMC may steer across a zone blocking the robot: step out of it
            wp = move_inside(reachable_area(world, robot.kind), wp, INSIDE_MARGIN_M)
        waypoints.append(wp)
    regions = [box(*rect) if world.is_rectangle else free_area(world).intersection(box(*rect))
               for rect in allocation.rects_m]
    return Plan(planner="MRTA", waypoints=waypoints, regions=regions, notes="; ".join(notes))
