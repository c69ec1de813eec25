"""Area partition of a non-convex polygon with holes into robot regions of prescribed areas.

Hert & Lumelsky ("Polygon area decomposition for multiple-robot workspace division", 1998) divide
a non-convex polygon by first decomposing it into convex pieces and then dividing area along the
pieces' adjacency, cutting single convex pieces with their anchored convex algorithm
(:func:`simulation.planners.partition.anchored_area_partition`). We follow that structure:

1. Convex decomposition (:func:`convex_cells`): vertical lines through every vertex cut the
   polygon into trapezoids (within a slab no vertex lies inside, so every component of polygon
   and slab is bounded by two edges and two vertical sides, hence convex); adjacent pieces are
   then merged greedily while their union stays convex (fewer, fatter pieces, fewer cuts).
2. Order (:func:`cell_order`): a depth-first walk of the adjacency graph (pieces sharing a
   boundary of positive length) from the piece nearest the start, neighbours nearest first, so
   consecutive pieces are mostly adjacent and the regions grow as connected sweeps.
3. Division (:func:`sequential_area_partition`): robots take area along that order; a piece
   that holds the end of one robot's share is cut by the anchored convex algorithm into the part
   completing that share (anchored where the previous region meets the piece) and the rest
   (anchored towards the next piece), and the rest carries on.

Deviation: Hert & Lumelsky process the pieces' adjacency tree from its leaves and route each
region through a single anchor on the outer boundary; we walk the pieces in depth-first order
instead, which handles holes (whose adjacency graph has cycles) the same way as simple polygons
but may leave a region in more than one component where the walk backtracks (the robot then
transits between them). Every region has exactly its area (to rounding), regions are disjoint
and their union is the polygon.

Complexity: O(V) slabs, each O(V) to intersect; merging O(P^2) unions for P pieces; the cuts as
in :mod:`simulation.planners.partition`.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box

from simulation.planners.partition import anchored_area_partition

_CONVEX_TOL = 1e-9  # relative area slack when testing a union for convexity
_MIN_PIECE_FRACTION = 1e-9  # pieces smaller than this share of the polygon are dropped (rounding)


def _polygon_parts(geometry) -> list[Polygon]:
    if geometry.is_empty:
        return []
    if geometry.geom_type == "Polygon":
        return [geometry]
    return [g for g in getattr(geometry, "geoms", []) if g.geom_type == "Polygon" and g.area > 0]


def _is_convex(polygon: Polygon) -> bool:
    return polygon.geom_type == "Polygon" and not polygon.interiors and \
        polygon.convex_hull.area - polygon.area <= _CONVEX_TOL * polygon.area


def convex_cells(area) -> list[Polygon]:
    """Convex pieces whose union is ``area`` (a Polygon, possibly with holes, or MultiPolygon)."""
    xs = sorted({float(x) for p in _polygon_parts(area)
                 for ring in (p.exterior, *p.interiors) for x, _ in ring.coords})
    _x0, y0, _x1, y1 = area.bounds
    pieces = []
    for lo, hi in itertools.pairwise(xs):
        if hi - lo <= 0:
            continue
        for part in _polygon_parts(area.intersection(box(lo, y0 - 1.0, hi, y1 + 1.0))):
            if part.area > _MIN_PIECE_FRACTION * area.area:
                pieces.append(shapely.normalize(part.simplify(0.0)))
    merged = True
    while merged:  # greedy: merge the first adjacent pair whose union is convex, until none
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                if pieces[i].intersection(pieces[j]).length <= 0:
                    continue
                union = shapely.union(pieces[i], pieces[j]).simplify(0.0)
                if _is_convex(union):
                    pieces[i] = union
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    return pieces


def cell_order(cells: Sequence[Polygon], start_xy: Sequence[float]) -> list[int]:
    """Depth-first order of the pieces' adjacency graph from the piece nearest ``start_xy``;
    unvisited neighbours nearest (centroid distance) first; other components follow, nearest first."""
    n = len(cells)
    centroids = np.array([c.centroid.coords[0] for c in cells])
    adjacent = [[j for j in range(n) if j != i and cells[i].intersection(cells[j]).length > 0] for i in range(n)]
    start = Point(start_xy)
    order, seen = [], np.zeros(n, bool)
    while len(order) < n:
        remaining = [i for i in range(n) if not seen[i]]
        here = centroids[order[-1]] if order else np.asarray(start_xy, float)
        root = min(remaining, key=lambda i: (cells[i].distance(Point(here)) if order else cells[i].distance(start), i))
        stack = [root]
        while stack:
            i = stack.pop()
            if seen[i]:
                continue
            seen[i] = True
            order.append(i)
            nxt = sorted((j for j in adjacent[i] if not seen[j]),
                         key=lambda j: -math.dist(centroids[i], centroids[j]))  # nearest popped first
            stack.extend(nxt)
    return order


def _anchor(piece: Polygon, toward) -> tuple[float, float]:
    """The point of ``piece``'s boundary nearest ``toward`` (a geometry)."""
    ring = piece.exterior
    return tuple(ring.interpolate(ring.project(toward.centroid if not toward.is_empty else piece.centroid)).coords[0])


def sequential_area_partition(area, start_xy: Sequence[float], areas_m2: Sequence[float]) -> list[list[Polygon]]:
    """For each required area (in order), the convex pieces of that robot's region.

    The areas must be positive and sum to ``area.area`` (relative 1e-6). See the module docstring.
    """
    need = np.asarray(areas_m2, float)
    if len(need) == 0 or np.any(need <= 0) or not np.all(np.isfinite(need)):
        raise ValueError("areas_m2 must be positive and finite")
    if abs(need.sum() - area.area) > 1e-6 * area.area:
        raise ValueError(f"areas_m2 sum to {need.sum():.6g}, the polygon's area is {area.area:.6g}")
    need = need * area.area / need.sum()
    cells = convex_cells(area)
    order = cell_order(cells, start_xy)
    queue = [cells[i] for i in order]
    regions: list[list[Polygon]] = [[] for _ in need]
    robot, left = 0, need[0]
    previous = Point(start_xy)
    while queue and robot < len(need):
        piece = queue.pop(0)
        last = robot == len(need) - 1
        if last or piece.area <= left * (1.0 + 1e-9):
            regions[robot].append(piece)
            left -= piece.area
            previous = piece
            if left <= 1e-9 * area.area and not last:
                robot += 1
                left = need[robot]
            continue
        # the piece completes this robot's share: cut it, anchored at the previous region's side
        following = queue[0] if queue else Point(np.asarray(piece.centroid.coords[0]) + 1.0)
        a, b = _anchor(piece, previous), _anchor(piece, following)
        if math.dist(a, b) <= 1e-9 * piece.length:  # the two anchors coincide: use opposite vertices
            coords = np.asarray(piece.exterior.coords)[:-1]
            b = tuple(coords[int(np.argmax(np.hypot(*(coords - np.asarray(a)).T)))])
        mine, rest = anchored_area_partition(piece, [a, b], [left, piece.area - left])
        regions[robot].append(mine)
        previous = mine
        queue.insert(0, rest)
        robot += 1
        left = need[robot]
    return regions
