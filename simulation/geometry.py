"""Shapely geometry of a map: the area to cover, and where each robot kind may go.

Vocabulary (all shapely geometries, cached per map since :class:`~simulation.model.MapSpec` is
a hashable value):

- ``boundary_polygon``: the boundary polygon (the rectangle for a plain map).
- ``free_area``: the boundary minus the holes, the area coverage is measured over. No-go zones
  stay in it (robots of other kinds, or sensing from outside, may cover them).
- ``blocked_area(kind)``: what a robot of ``kind`` may not enter: the zones that block the kind,
  and for ground robots the holes too (aerial robots fly over holes).
- ``coverable_area(kind)``: the free area minus the zones that block the kind, the part a
  robot of that kind can visit to cover.
- ``reachable_area(kind)``: the boundary polygon minus ``blocked_area(kind)``, where a robot of
  that kind may be (aerial robots over holes too).
- ``common_area``: the free area minus every zone, where any robot may be (default starts).
"""
from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
import shapely
import shapely.ops
from shapely.geometry import Polygon, box

from simulation.model import ROBOT_KINDS, MapSpec

# Folded into the run key of polygon maps only (simulation.run): bump it when a change alters
# results on polygon maps alone, so rectangle keys (the paper's studies) stay put.
GEOMETRY_VERSION = "1"
INSIDE_MARGIN_M = 2.0  # how far inside its reachable area a planner moves an unreachable waypoint


@functools.lru_cache(maxsize=64)
def boundary_polygon(world: MapSpec) -> Polygon:
    if world.boundary_xy:
        return Polygon(world.boundary_xy)
    return box(0.0, 0.0, world.width_m, world.height_m)


@functools.lru_cache(maxsize=64)
def free_area(world: MapSpec):
    area = boundary_polygon(world)
    if world.holes_xy:
        area = area.difference(shapely.union_all([Polygon(h) for h in world.holes_xy]))
    return area


def zones_blocking(world: MapSpec, kind: str) -> list[Polygon]:
    return [Polygon(z.polygon_xy) for z in world.no_go if kind in z.blocks]


@functools.lru_cache(maxsize=128)
def blocked_area(world: MapSpec, kind: str):
    """Union of what a robot of ``kind`` may not enter (possibly empty)."""
    if kind not in ROBOT_KINDS:
        raise ValueError(f"unknown robot kind {kind!r}; known: {', '.join(ROBOT_KINDS)}")
    parts = zones_blocking(world, kind)
    if kind == "ground":
        parts += [Polygon(h) for h in world.holes_xy]
    return shapely.union_all(parts) if parts else Polygon()


@functools.lru_cache(maxsize=128)
def coverable_area(world: MapSpec, kind: str):
    zones = zones_blocking(world, kind)
    area = free_area(world)
    return area.difference(shapely.union_all(zones)) if zones else area


@functools.lru_cache(maxsize=128)
def reachable_area(world: MapSpec, kind: str):
    blocked = blocked_area(world, kind)
    outer = boundary_polygon(world)
    return outer if blocked.is_empty else outer.difference(blocked)


def move_inside(area, points_xy: np.ndarray, margin_m: float) -> np.ndarray:
    """Points of (k, 2) ``points_xy`` outside ``area`` moved to the nearest point of ``area``
    shrunk by ``margin_m`` (of ``area`` itself where the shrunk area is empty or farther than
    the margin allows); points inside stay. O(k log V)."""
    points = np.array(points_xy, dtype=float).reshape(-1, 2)
    shapely.prepare(area)
    outside = ~shapely.intersects_xy(area, points[:, 0], points[:, 1])
    if not outside.any():
        return points
    inner = area.buffer(-margin_m, join_style="mitre") if margin_m > 0 else area
    target = inner if not inner.is_empty else area
    for k in np.flatnonzero(outside):
        q = shapely.ops.nearest_points(target, shapely.Point(points[k]))[0]
        points[k] = (q.x, q.y)
    return points


@functools.lru_cache(maxsize=64)
def common_area(world: MapSpec):
    zones = [Polygon(z.polygon_xy) for z in world.no_go]
    area = free_area(world)
    return area.difference(shapely.union_all(zones)) if zones else area


def nearest_points_in(area, points_xy: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """Each point if it lies in ``area``, else its nearest point of ``area``'s boundary."""
    out = []
    for x, y in points_xy:
        p = shapely.Point(x, y)
        if area.covers(p):
            out.append((float(x), float(y)))
        else:
            q = shapely.ops.nearest_points(area, p)[0]
            out.append((float(q.x), float(q.y)))
    return out


def cell_centre_mask(area, n_rows: int, n_cols: int, cell_h_m: float, cell_w_m: float):
    """Boolean (n_rows, n_cols) raster: True where the cell centre lies in ``area`` (boundary
    included). Cell (j, i) has its centre at ((i + 0.5) cw, (j + 0.5) ch). O(cells log V)."""
    xs = (np.arange(n_cols) + 0.5) * cell_w_m
    ys = (np.arange(n_rows) + 0.5) * cell_h_m
    gx, gy = np.meshgrid(xs, ys)
    shapely.prepare(area)
    return shapely.intersects_xy(area, gx.ravel(), gy.ravel()).reshape(n_rows, n_cols)


def free_area_m2(world: MapSpec) -> float:
    """Area to cover: the rectangle, or the boundary polygon minus its holes."""
    if world.is_rectangle:
        return world.width_m * world.height_m
    return float(free_area(world).area)


def default_starts_xy(world: MapSpec, n_robots: int) -> list[tuple[float, float]]:
    """Start positions in fleet order.

    With depots, robot i starts at depot ``i mod n_depots`` (fleet order, round robin). Without,
    robots are evenly spaced along the bottom edge (y = 0): spacing width/n keeps starts in
    distinct, usually non-adjacent planner cells. On a polygon map without depots each of those
    points moves to its nearest point of the area every robot may enter.
    """
    if world.starts_xy:
        return [tuple(world.starts_xy[i % len(world.starts_xy)]) for i in range(n_robots)]
    starts = [((i + 0.5) * world.width_m / n_robots, 0.0) for i in range(n_robots)]
    if world.is_rectangle:
        return starts
    return nearest_points_in(common_area(world), starts)
