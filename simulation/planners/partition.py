"""Anchored area decomposition of a convex polygon (Hert & Lumelsky 1998).

Reference: S. Hert and V. Lumelsky, "Polygon area decomposition for multiple-robot workspace
division", Int. J. Computational Geometry & Applications 8(4), 1998. Each site (anchor) lies on
the boundary and requires an area; the polygon is cut by a chord into two convex pieces, one
holding a run of consecutive sites and exactly their summed area, and both pieces are divided
recursively. Every final piece is convex, has exactly its site's area and has the site on its
boundary.

How a cut is found. Sites are ordered counter-clockwise along the boundary. A candidate group
is a run of consecutive sites i..j; its piece is the boundary arc from a point ``a`` in the gap
before site i to a point ``b`` in the gap after site j, closed by the chord a-b. The swept area
grows monotonically as ``b`` moves forward (Hert & Lumelsky's sweep), so the chord end ``b`` for
a given ``a`` is the first position whose side holds the group's required area. The run is
feasible exactly when the smallest sweep (chord from site i to site j) holds at most, and the
largest (gap end to gap end) at least, the required area; such a run always exists (a run
grows until it would exceed its requirement).

Deviations from the paper, and why:
- The sweep's stopping point is solved in closed form instead of by bisection: the swept area
  is a sum of fan triangles from ``a`` and is linear in the position of ``b`` along its final
  edge, so areas are exact to rounding (far below the required 1e-6 relative).
- Hert & Lumelsky take the first feasible cut of a fixed sweep; we choose, among all feasible
  runs and chords, the one minimising chord length / sqrt(smaller side's area), a fat-cut
  criterion that favours balanced, short cuts. This is the first of two guards against thin
  slivers; the second, :func:`spread_anchors`, separates clustered anchors before partitioning.

Complexity: with n sites and V polygon vertices, each recursion level scores O(n^2) runs with a
fixed number of O(V) sweeps, so O(n^3 V) overall.

Example:
    >>> from shapely.geometry import box
    >>> parts = anchored_area_partition(box(0, 0, 4, 2), [(1, 0), (3, 0)], [4.0, 4.0])
    >>> [round(p.area, 9) for p in parts]
    [4.0, 4.0]
"""
from __future__ import annotations

import bisect
import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

AREA_REL_TOL = 1e-6  # required areas must sum to the polygon's area within this


class _ConvexBoundary:
    """Arc-length parametrisation of a convex polygon's boundary, counter-clockwise.

    Parameter s in [0, perimeter) starts at vertex 0; values outside wrap around.
    """

    def __init__(self, vertices_xy: list[tuple[float, float]]):
        self.xy = vertices_xy
        n = len(vertices_xy)
        self.edge_len = [math.dist(vertices_xy[k], vertices_xy[(k + 1) % n]) for k in range(n)]
        self.s_vertex = [0.0]
        for length in self.edge_len[:-1]:
            self.s_vertex.append(self.s_vertex[-1] + length)
        self.perimeter = self.s_vertex[-1] + self.edge_len[-1]
        self.area = _shoelace(vertices_xy)

    def _edge_at(self, s: float) -> tuple[int, float]:
        """Edge index and offset along it of boundary parameter s (wrapped)."""
        s = s % self.perimeter
        k = bisect.bisect_right(self.s_vertex, s) - 1  # numpy's searchsorted would copy the list per call
        return k, min(s - self.s_vertex[k], self.edge_len[k])

    def point(self, s: float) -> tuple[float, float]:
        k, off = self._edge_at(s)
        (x0, y0), (x1, y1) = self.xy[k], self.xy[(k + 1) % len(self.xy)]
        lam = off / self.edge_len[k]
        return (x0 + lam * (x1 - x0), y0 + lam * (y1 - y0))

    def arc_polygon(self, a: float, b: float) -> list[tuple[float, float]]:
        """Vertices of the piece bounded by the boundary arc from a forward to b (a <= b <= a + P)
        and the chord b-a."""
        n = len(self.xy)
        k_a, off_a = self._edge_at(a)
        pts = [self.point(a)]
        span = b - a
        k = (k_a + 1) % n
        walked = self.edge_len[k_a] - off_a  # arc length from a to vertex k
        while walked < span - 1e-12 * self.perimeter:
            pts.append(self.xy[k])
            walked += self.edge_len[k]
            k = (k + 1) % n
        pts.append(self.point(b))
        return _dedupe(pts, 1e-12 * self.perimeter)


def _shoelace(pts: Sequence[tuple[float, float]]) -> float:
    total = 0.0
    for (x0, y0), (x1, y1) in zip(pts, [*list(pts[1:]), pts[0]]):
        total += x0 * y1 - x1 * y0
    return 0.5 * total


def _dedupe(pts: list, tol: float) -> list:
    out = [pts[0]]
    for p in pts[1:]:
        if math.dist(p, out[-1]) > tol:
            out.append(p)
    if len(out) > 1 and math.dist(out[0], out[-1]) <= tol:
        out.pop()
    return out


def _ccw_vertices(polygon: Polygon) -> list[tuple[float, float]]:
    coords = list(orient(polygon, 1.0).exterior.coords)[:-1]
    return _dedupe([(float(x), float(y)) for x, y in coords], 1e-12 * polygon.length)


def _boundary_params(boundary: _ConvexBoundary, anchors_xy: Sequence[tuple[float, float]]) -> list[float]:
    """Boundary parameter of each anchor's nearest boundary point (GEOS's project, all at once)."""
    ring = Polygon(boundary.xy).exterior  # shapely keeps our vertex order and start vertex
    points = shapely.points([(float(x), float(y)) for x, y in anchors_xy])
    return [float(s) % boundary.perimeter for s in shapely.line_locate_point(ring, points)]


def _best_cut(boundary: _ConvexBoundary, s_sites: list[float], areas: list[float]):
    """The fattest feasible cut (first site index, group size, chord ends a, b): every run of
    consecutive sites whose required area a chord between its gaps can hold, 9 chord positions
    each scored by chord length / sqrt(smaller side's area), the best refined by 40
    golden-section steps (kept only if no worse). The compiled
    :func:`simulation.kernels.partition.best_cut` (the former Python loops, operation for operation)."""
    from simulation.kernels.partition import best_cut  # numba: loaded only when planning

    xs, ys = (np.array(c, dtype=float) for c in zip(*boundary.xy))
    i, g, a, b = best_cut(xs, ys, np.array(boundary.s_vertex), np.array(boundary.edge_len), boundary.perimeter,
                          boundary.area, np.array(s_sites, dtype=float), np.array(areas, dtype=float))
    if g == 0:  # cannot happen for positive areas summing to the polygon's (see module doc)
        raise RuntimeError("no feasible anchored cut found")
    return i, g, a, b


def _rebase(s_sites: list[float], origin: float, span: float, per: float) -> list[float]:
    """Parameters of sites on a piece whose boundary starts at ``origin`` and follows the old
    boundary for ``span``; a site at the origin that rounding put just behind it maps to 0."""
    out = []
    for s in s_sites:
        r = (s - origin) % per
        out.append(0.0 if r > span + 1e-9 * per else r)
    return out


def _divide(vertices: list, s_sites: list[float], areas: list[float], ids: list[int], out: dict) -> None:
    if len(ids) == 1:
        out[ids[0]] = vertices
        return
    boundary = _ConvexBoundary(vertices)
    order = sorted(range(len(ids)), key=lambda m: (s_sites[m], ids[m]))
    s_sorted = [s_sites[m] for m in order]
    areas_sorted = [areas[m] for m in order]
    ids_sorted = [ids[m] for m in order]
    k = len(ids)
    i, g, a, b = _best_cut(boundary, s_sorted, areas_sorted)
    per = boundary.perimeter
    inside = [(i + m) % k for m in range(g)]
    outside = [(i + m) % k for m in range(g, k)]
    # New parameters: each piece's boundary starts at its arc's first point and keeps direction.
    s_in = _rebase([s_sorted[m] for m in inside], a, b - a, per)
    s_out = _rebase([s_sorted[m] for m in outside], b, a + per - b, per)
    _divide(boundary.arc_polygon(a, b), s_in, [areas_sorted[m] for m in inside],
            [ids_sorted[m] for m in inside], out)
    _divide(boundary.arc_polygon(b, a + per), s_out, [areas_sorted[m] for m in outside],
            [ids_sorted[m] for m in outside], out)


def anchored_area_partition(polygon: Polygon, anchors_xy: Sequence[tuple[float, float]],
                            areas_m2: Sequence[float]) -> list[Polygon]:
    """Divide a convex polygon into convex pieces of prescribed areas, each touching its anchor.

    Args:
        polygon: convex shapely Polygon without holes.
        anchors_xy: one site per piece; each is projected to the nearest boundary point.
        areas_m2: required area per site, positive, summing to ``polygon.area`` (rel. 1e-6).
    Returns:
        One Polygon per site, in input order: pairwise interior-disjoint, union = polygon,
        area = the site's requirement (to rounding), the projected site on its boundary.
    Raises:
        ValueError: on a non-convex or empty polygon, mismatched lengths, or bad areas.
    """
    if polygon.is_empty or not polygon.is_valid or len(polygon.interiors) > 0:
        raise ValueError("polygon must be a valid polygon without holes")
    if polygon.convex_hull.area - polygon.area > 1e-9 * polygon.area:
        raise ValueError("polygon must be convex")
    if len(anchors_xy) != len(areas_m2) or len(areas_m2) == 0:
        raise ValueError(f"need one area per anchor, got {len(anchors_xy)} anchors and {len(areas_m2)} areas")
    areas = [float(x) for x in areas_m2]
    if min(areas) <= 0.0 or not all(math.isfinite(x) for x in areas):
        raise ValueError("areas_m2 must be positive and finite")
    if abs(sum(areas) - polygon.area) > AREA_REL_TOL * polygon.area:
        raise ValueError(f"areas_m2 sum to {sum(areas):.6g}, polygon area is {polygon.area:.6g}")
    areas = [x * polygon.area / sum(areas) for x in areas]  # remove the tolerated mismatch
    vertices = _ccw_vertices(polygon)
    boundary = _ConvexBoundary(vertices)
    s_sites = _boundary_params(boundary, anchors_xy)
    out: dict[int, list] = {}
    _divide(vertices, s_sites, areas, list(range(len(areas))), out)
    return [Polygon(out[m]) for m in range(len(areas))]


def spread_anchors(polygon: Polygon, anchors_xy: Sequence[tuple[float, float]],
                   areas_m2: Sequence[float], gap_factor: float) -> list[tuple[float, float]]:
    """Move clustered boundary anchors apart along the boundary (the sliver guard).

    Anchors that cluster force every cut through the tiny gaps between them, so the pieces fan
    out from one spot as thin wedges. We require consecutive anchors (counter-clockwise) i, j to
    be at least ``gap_factor * (sqrt(A_i) + sqrt(A_j)) / 2`` of arc length apart, a fraction of
    the pieces' typical side. Among all placements meeting the gaps, the one moving anchors
    least (sum of squared arc-length displacements) is chosen: with u_k = s_k - (gaps before k)
    this is isotonic regression of u, solved exactly by pool-adjacent-violators in O(n). The
    cycle is opened at the largest existing gap. Anchors already far enough apart are returned
    unchanged; the counter-clockwise order of anchors is kept.

    Returns the anchors (on the boundary) in input order. Raises ValueError if the gaps do not
    fit on the perimeter.
    """
    n = len(anchors_xy)
    if len(areas_m2) != n or n == 0:
        raise ValueError("need one area per anchor")
    boundary = _ConvexBoundary(_ccw_vertices(polygon))
    per = boundary.perimeter
    s = _boundary_params(boundary, anchors_xy)
    if n == 1:
        return [boundary.point(s[0])]
    order = sorted(range(n), key=lambda m: (s[m], m))
    gaps_after = [(s[order[(k + 1) % n]] - s[order[k]]) % per for k in range(n)]
    cut = n - 1 - int(np.argmax(gaps_after[::-1]))  # open after the largest gap (ties: keep input order)
    chain = [order[(cut + 1 + k) % n] for k in range(n)]
    root = [math.sqrt(float(areas_m2[m])) for m in chain]
    need = [gap_factor * 0.5 * (root[k] + root[(k + 1) % n]) for k in range(n)]  # after chain[k]
    if sum(need) > per:
        raise ValueError(f"minimum anchor gaps sum to {sum(need):.6g} m, perimeter is {per:.6g} m")
    s_chain = [s[chain[0]] + (s[m] - s[chain[0]]) % per for m in chain]
    offsets = [0.0]
    for gap in need[:-1]:
        offsets.append(offsets[-1] + gap)
    fitted = _isotonic([sk - ok for sk, ok in zip(s_chain, offsets)])
    moved = [fk + ok for fk, ok in zip(fitted, offsets)]
    if moved[-1] - moved[0] > per - need[-1]:
        # The fit pushed the chain's ends around the cycle into each other: place the chain
        # with its gaps stretched uniformly to fill the perimeter instead.
        moved = [moved[0] + ok * per / sum(need) for ok in offsets]
    out: list = [None] * n
    for m, sk in zip(chain, moved):
        out[m] = boundary.point(sk)
    return out


def _isotonic(values: list[float]) -> list[float]:
    """Least-squares non-decreasing fit (pool adjacent violators)."""
    blocks: list[list] = []  # [mean, count]
    for v in values:
        blocks.append([v, 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            mean2, c2 = blocks.pop()
            mean1, c1 = blocks[-1]
            blocks[-1] = [(mean1 * c1 + mean2 * c2) / (c1 + c2), c1 + c2]
    out: list[float] = []
    for mean, count in blocks:
        out.extend([mean] * count)
    return out
