"""Who may cover what on a polygon map: robot domains, coverage classes and kind-aware area shares
for the heterogeneity-aware planners (DARP-W, AGD-W; :mod:`.weighted`).

On a rectangle every robot may cover every point, and a robot's share of the map is a number. On
a polygon map (boundary, holes, no-go zones per kind, depots) it is not:

* **Domain** of a robot (:func:`robot_domain`): the area it can cover, the area its kind may
  cover (:func:`simulation.geometry.coverable_area`: the free area minus the zones blocking the
  kind) within the connected part of the area its kind may be in
  (:func:`simulation.geometry.reachable_area`: aerial robots over holes too) that holds its
  start. So a free area split into pieces for a kind (a hole and a zone meeting the boundary)
  gives a ground robot only the piece it can drive to, and no robot is given area it cannot
  reach or sweep.
* **Coverage classes** (:func:`coverage_classes`): the overlay of the active robots' domains,
  each class the area that exactly one set of robots may cover: the part every robot may cover,
  a zone blocking ground that only the aerial robots may sweep, a no-fly zone only the ground
  robots may, a piece of the map only the ground robots starting there can reach. Area no
  active robot may cover (a zone blocking every kind of the fleet) is in no class: sensing from
  outside covers its rim.
* **Kind-aware shares** (:func:`allocate_areas`): the balancing (:func:`.weighted.balance`) asks
  for areas a_j proportional to the robots' measured rates; a class can only go to its members.
  The classes are filled most restricted first (fewest members, then largest), each split among
  its members in proportion to what they still need (a_j minus what they already hold; in
  proportion to a_j once every member has its fill), so a zone blocking ground goes to the aerial
  robots and counts against their share, and the ground robots take more of the common area. The
  result meets a_j exactly whenever some assignment does in the nested cases the maps have (a
  common class and exclusive classes per kind); otherwise the robots of a restricted class are
  overloaded, which the next balancing round sees in their measured finish times.
* **Attainable coverage** (:func:`attainable_coverage`): the free area within sensing reach of
  the parts of the map the fleet's robots may be in. Below the run's coverage target the fleet
  physically cannot meet the task; the plan says so (``Plan.feasible`` false, the reason in its
  notes) and still covers what it can.

Complexity: domains and classes are a few shapely overlays per (map, kinds, start components),
cached; the allocation is O(n C) for n robots and C classes.
"""
from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from simulation.executor import CLEARANCE_TURNS
from simulation.geometry import INSIDE_MARGIN_M, blocked_area, coverable_area, free_area, move_inside, reachable_area
from simulation.model import MapSpec, RobotSpec
from simulation.planners.polygon_partition import sequential_area_partition

_MIN_CLASS_FRACTION = 1e-6  # classes smaller than this share of the free area are dropped (overlay slivers)
CLIP_SLACK_M = 0.5  # lanes end this much outside the executor's detour clearance round a blocked area


def _parts(geometry) -> list[Polygon]:
    if geometry.is_empty:
        return []
    return [g for g in getattr(geometry, "geoms", [geometry]) if g.geom_type == "Polygon" and g.area > 0]


@functools.lru_cache(maxsize=256)
def reach_component(world: MapSpec, kind: str, start_xy: tuple[float, float]):
    """The connected part of ``reachable_area(world, kind)`` holding ``start_xy`` (the nearest
    part when the start lies outside every part)."""
    parts = _parts(reachable_area(world, kind))
    if not parts:
        return Polygon()
    start = Point(start_xy)
    return min(parts, key=lambda p: (p.distance(start), -p.area))


@functools.lru_cache(maxsize=256)
def robot_domain(world: MapSpec, kind: str, start_xy: tuple[float, float]):
    """What a robot of ``kind`` starting at ``start_xy`` can cover: its kind's coverable area
    within the reachable part holding its start (module doc)."""
    domain = coverable_area(world, kind).intersection(reach_component(world, kind, start_xy))
    return shapely.normalize(domain)


def domain_key(world: MapSpec, robot: RobotSpec, start_xy) -> tuple:
    """Robots with equal keys have the same domain: (kind, the reachable part's representative point)."""
    part = reach_component(world, robot.kind, (float(start_xy[0]), float(start_xy[1])))
    return robot.kind, tuple(float(v) for v in part.representative_point().coords[0])


@dataclass(frozen=True)
class CoverageClass:
    """Area (a shapely geometry) that exactly the robots ``members`` (indices into the active
    robots) may cover."""

    geometry: object
    members: tuple[int, ...]

    @property
    def area(self) -> float:
        return float(self.geometry.area)


def coverage_classes(world: MapSpec, robots: Sequence[RobotSpec], starts: Sequence) -> list[CoverageClass]:
    """The overlay of the robots' domains (module doc), members as indices into ``robots``."""
    keys = [domain_key(world, r, s) for r, s in zip(robots, starts)]
    return [CoverageClass(geometry, tuple(i for i, k in enumerate(keys) if k in chosen))
            for chosen, geometry in _overlay(world, tuple(sorted(set(keys))))]


@functools.lru_cache(maxsize=512)
def _overlay(world: MapSpec, keys: tuple) -> list[tuple[frozenset, object]]:
    """(set of domain keys, area covered by exactly those domains) for every non-empty class."""
    domains = [robot_domain(world, kind, point) for kind, point in keys]
    floor_m2 = _MIN_CLASS_FRACTION * free_area(world).area
    out = []
    for size in range(len(keys), 0, -1):
        for chosen in itertools.combinations(range(len(keys)), size):
            geometry = shapely.intersection_all([domains[i] for i in chosen])
            others = [domains[i] for i in range(len(keys)) if i not in chosen]
            if others and not geometry.is_empty:
                geometry = geometry.difference(shapely.union_all(others))
            geometry = shapely.union_all(_parts(geometry)) if not geometry.is_empty else geometry
            if not geometry.is_empty and geometry.area > floor_m2:
                out.append((frozenset(keys[i] for i in chosen), geometry))
    return out


def allocate_areas(class_areas: Sequence[float], members: Sequence[Sequence[int]], targets: np.ndarray) -> np.ndarray:
    """(robots, classes) areas: every class's area divided among its members, most restricted
    classes first, in proportion to what each member still needs of its target (module doc).

    >>> allocate_areas([10.0, 90.0], [(0,), (0, 1)], np.array([50.0, 50.0])).tolist()
    [[10.0, 40.0], [0.0, 50.0]]
    >>> allocate_areas([60.0, 40.0], [(0,), (0, 1)], np.array([20.0, 80.0])).tolist()  # robot 0 must take 60
    [[60.0, 0.0], [0.0, 40.0]]
    """
    targets = np.asarray(targets, float)
    x = np.zeros((len(targets), len(class_areas)))
    need = targets.copy()
    order = sorted(range(len(class_areas)), key=lambda c: (len(members[c]), -class_areas[c], c))
    for c in order:
        m = np.asarray(members[c], int)
        want = np.maximum(need[m], 0.0)
        if want.sum() >= class_areas[c]:
            share = class_areas[c] * want / want.sum()
        else:  # every member gets its fill, the rest in proportion to the targets
            share = want + (class_areas[c] - want.sum()) * targets[m] / targets[m].sum()
        x[m, c] = share
        need[m] -= share
    return x


def attainable_coverage(world: MapSpec, robots: Sequence[RobotSpec], starts: Sequence) -> float:
    """Share of the free area within sensing reach of the places the robots may be: each robot's
    reachable part (the one holding its start) grown by its sensing radius."""
    free = free_area(world)
    reach = shapely.union_all([reach_component(world, r.kind, (float(s[0]), float(s[1]))).buffer(r.sensing_radius_m)
                               for r, s in zip(robots, starts)])
    return float(free.intersection(reach).area / free.area)


def infeasibility(world: MapSpec, robots: Sequence[RobotSpec], starts: Sequence, coverage_target: float | None) -> str:
    """Why the fleet cannot reach ``coverage_target`` (None: full coverage) on ``world``, or ""."""
    target = 1.0 if coverage_target is None else coverage_target
    attainable = attainable_coverage(world, robots, starts)
    if attainable >= target - 1e-9:
        return ""
    return (f"infeasible: the fleet can reach at most {attainable:.1%} of the free area of map {world.name!r} "
            f"(areas blocked for its kinds, or out of its robots' reach), below the {target:.1%} target")


def polygon_partitioner(world: MapSpec, starts: Sequence, fleet: Sequence[RobotSpec]):
    """AGD-W's partition on a polygon map: (active, weights) -> (regions, notes). The coverage
    classes of the active robots are divided by :func:`allocate_areas` (areas proportional to the
    weights over the area they may cover), and each class among its members by the convex
    decomposition and walk of :func:`simulation.planners.polygon_partition.sequential_area_partition`
    from the first member's start, slowest members first (they take the pieces nearest the start,
    the fast ones transit further). A robot's region is the union of its pieces of every class."""

    def partition(active: Sequence[int], weights: np.ndarray):
        robots = [fleet[j] for j in active]
        at = [starts[j] for j in active]
        classes = coverage_classes(world, robots, at)
        areas = np.array([c.area for c in classes])
        targets = np.asarray(weights, float) / np.sum(weights) * areas.sum()
        x = allocate_areas(areas, [c.members for c in classes], targets)
        pieces: list[list] = [[] for _ in active]
        for c, cls in enumerate(classes):
            takers = [i for i in cls.members if x[i, c] > _MIN_CLASS_FRACTION * cls.area]
            takers.sort(key=lambda i: (robots[i].v_max_mps, i))
            if len(takers) == 1:
                pieces[takers[0]].append(cls.geometry)
                continue
            shares = x[takers, c] * cls.area / x[takers, c].sum()
            for i, part in zip(takers, sequential_area_partition(cls.geometry, at[takers[0]], shares)):
                pieces[i].extend(part)
        return [shapely.union_all(p) if p else Polygon() for p in pieces], ""

    return partition


def cell_classes(allowed: np.ndarray) -> tuple[list[tuple[int, ...]], np.ndarray]:
    """Coverage classes of a cell grid: (members of each distinct pattern of robots allowed on a
    free cell, cell count per pattern) from ``allowed`` (robots, cells)."""
    free = allowed.any(axis=0)
    patterns, counts = np.unique(allowed[:, free].T, axis=0, return_counts=True)
    return [tuple(np.flatnonzero(p).tolist()) for p in patterns], counts.astype(float)


def inside_reach(world: MapSpec, robot: RobotSpec, start_xy, waypoints: np.ndarray) -> np.ndarray:
    """Lane waypoints a robot can fly: each link clipped to what it may enter (the parts of the
    link within the executor's clearance of what blocks its kind cut out, so a lane across a hole
    becomes two lanes and the executor's detour joins them; waypoints in there dropped), then
    points outside the part of the map it can reach from its start moved ``INSIDE_MARGIN_M``
    inside it.

    Why clip: a whole lane left through a hole makes the executor route it by the shortest path
    round the hole, which cuts corners across the band the lane was to sweep (measured on the
    quay map of harbour-hetero, DARP-W, 2 ground V1: 8 % of the free area missed, 91.8 % coverage).
    Why the executor's clearance (:func:`clip_margin_m`): a lane end inside it makes every link
    to it a detour (measured, DARP-W on the quay, in-study: 10 shortest-path searches per
    executed robot with a 2 m margin, 43 % of the run's CPU).
    """
    points = np.asarray(waypoints, float).reshape(-1, 2)
    part = reach_component(world, robot.kind, (float(start_xy[0]), float(start_xy[1])))
    if len(points) == 0 or blocked_area(world, robot.kind).is_empty:
        return move_inside(part, points, INSIDE_MARGIN_M) if len(points) else points
    grown = _grown_blocked(world, robot.kind, clip_margin_m(robot))
    inside = shapely.intersects_xy(grown, points[:, 0], points[:, 1])
    out = [] if inside[0] else [points[0]]
    if len(points) > 1:
        links = shapely.linestrings(np.stack([points[:-1], points[1:]], axis=1))
        crossing = shapely.intersects(grown, links)
        for k in range(len(links)):
            if crossing[k]:
                a, direction = points[k], points[k + 1] - points[k]
                kept = [np.asarray(g.coords) for g in _parts_lines(links[k].difference(grown)) if g.length > 1e-6]
                kept = [c if float((c[-1] - c[0]) @ direction) >= 0 else c[::-1] for c in kept]
                kept.sort(key=lambda c: float((c[0] - a) @ direction))
                for c in kept:
                    out.extend([c[0], c[-1]])
            if not inside[k + 1]:
                out.append(points[k + 1])
    if not out:  # the whole sweep lies within the clearance: keep it, moved inside what the robot may reach
        return move_inside(part, points, INSIDE_MARGIN_M)
    points = np.asarray(out)
    points = points[np.r_[True, np.hypot(*np.diff(points, axis=0).T) > 1e-9]]
    return move_inside(part, points, INSIDE_MARGIN_M)


def clip_margin_m(robot: RobotSpec) -> float:
    """How far from what blocks it a robot's lanes end: the executor's first detour clearance
    (:data:`simulation.executor.CLEARANCE_TURNS` turning radii + 1 m) plus ``CLIP_SLACK_M``."""
    return CLEARANCE_TURNS * robot.r_turn_m + 1.0 + CLIP_SLACK_M


@functools.lru_cache(maxsize=64)
def _grown_blocked(world: MapSpec, kind: str, margin_m: float):
    """The blocked area of ``kind`` grown by ``margin_m`` as the executor grows it (mitred)."""
    grown = blocked_area(world, kind).buffer(margin_m, join_style="mitre", mitre_limit=2.0)
    shapely.prepare(grown)
    return grown


def _parts_lines(geometry) -> list:
    if geometry.is_empty:
        return []
    return [g for g in getattr(geometry, "geoms", [geometry]) if g.geom_type == "LineString"]
