"""Collision-free links between waypoints: shortest paths around what blocks a robot's kind.

A robot may not enter :func:`simulation.geometry.blocked_area` of its kind (no-go zones that block
it; holes too for ground robots). The executor joins waypoints by Reeds-Shepp paths; a straight
link between two waypoints that passes through a blocked area is replaced here by the shortest
path on the visibility graph (Lozano-Perez & Wesley 1979) of the blocked area grown by a
clearance, whose vertices become extra waypoints. The Reeds-Shepp joining then stays within a
few turning radii of that polyline, which the clearance absorbs; the executor checks the samples
and retries with a larger clearance (:func:`simulation.executor.execute`).

Visibility graph. Nodes are the vertices of the grown obstacles (mitred, so a square zone keeps
4 vertices); two nodes are joined when the segment between them does not meet the interior of
the grown obstacles (tested against them shrunk by ``_EPS_M``, so edges along an obstacle side
count). Vertex-to-vertex visibility is computed once per (map, kind, clearance); each blocked
link adds its two ends and runs Dijkstra. An end lying inside the grown obstacle (a waypoint
closer than the clearance to a zone) is first moved to its nearest point on the grown boundary.
Complexity: O(V^2) segment tests once, then O(V^2) per blocked link (a plain Dijkstra; the
graphs have a dozen nodes).
"""
from __future__ import annotations

import functools

import numpy as np
import shapely
import shapely.ops
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from simulation.geometry import blocked_area
from simulation.model import MapSpec

_EPS_M = 1e-3


class _Obstacles:
    """Grown obstacles of one (map, kind, clearance), with the visibility among their vertices."""

    def __init__(self, world: MapSpec, kind: str, clearance_m: float):
        grown = blocked_area(world, kind).buffer(clearance_m, join_style="mitre", mitre_limit=2.0)
        self.grown = grown
        self.shrunk = grown.buffer(-_EPS_M, join_style="mitre", mitre_limit=2.0)
        shapely.prepare(self.grown)
        shapely.prepare(self.shrunk)
        rings = []
        for polygon in getattr(grown, "geoms", [grown]):
            rings.append(np.asarray(polygon.exterior.coords)[:-1])
            rings.extend(np.asarray(r.coords)[:-1] for r in polygon.interiors)
        self.nodes = np.vstack(rings) if rings else np.empty((0, 2))
        n = len(self.nodes)
        i, j = np.triu_indices(n, 1)
        visible = self.visible(self.nodes[i], self.nodes[j])
        self.pairs = (i[visible], j[visible])

    def visible(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """For each pair of points, whether the segment a-b avoids the grown interior."""
        if len(a) == 0:
            return np.zeros(0, bool)
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        return ~shapely.intersects(self.shrunk, lines)

    def escape(self, xy: np.ndarray, inside: bool) -> np.ndarray:
        """``xy`` if not ``inside`` the grown obstacle (shrunk by _EPS_M), else moved to its nearest
        point on the grown boundary."""
        if not inside:
            return xy
        q = shapely.ops.nearest_points(self.grown.boundary, shapely.Point(xy))[0]
        return np.array([q.x, q.y])

    def shortest_path(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """Interior vertices of the shortest obstacle-free polyline a -> b (None if none)."""
        inside = shapely.intersects_xy(self.shrunk, [a[0], b[0]], [a[1], b[1]])
        a_out, b_out = self.escape(a, inside[0]), self.escape(b, inside[1])
        n = len(self.nodes)
        src, dst = n, n + 1
        points = np.vstack([self.nodes, a_out, b_out])
        # one predicate call for the lines a -> nodes, b -> nodes and a -> b
        seen = self.visible(np.vstack([np.repeat(a_out[None, :], n, axis=0), np.repeat(b_out[None, :], n, axis=0),
                                       a_out[None, :]]), np.vstack([self.nodes, self.nodes, b_out[None, :]]))
        from_a, from_b = np.flatnonzero(seen[:n]), np.flatnonzero(seen[n:2 * n])
        u = np.concatenate([self.pairs[0], from_a, from_b, [src] if seen[2 * n] else []]).astype(int)
        v = np.concatenate([self.pairs[1], np.full(len(from_a), src), np.full(len(from_b), dst),
                            [dst] if seen[2 * n] else []]).astype(int)
        weight = np.hypot(*(points[u] - points[v]).T) + 1e-12  # csgraph drops zero weights
        chain = _shortest_chain(n + 2, u, v, weight, src, dst)
        if chain is None:
            return None
        interior = [points[k] for k in chain]
        extra = [a_out] if not np.array_equal(a_out, a) else []
        extra_end = [b_out] if not np.array_equal(b_out, b) else []
        return np.array(extra + interior + extra_end).reshape(-1, 2)


class _Tie(Exception):
    """The shortest-path tree is not unique in floating point (equal lengths)."""


def _shortest_chain(n_nodes: int, u: np.ndarray, v: np.ndarray, weight: np.ndarray, src: int, dst: int) -> list | None:
    """Nodes strictly between ``src`` and ``dst`` on the shortest path of the undirected graph with
    edges (u, v, weight), None if dst is unreachable: the path scipy's Dijkstra returns.

    The graphs here have a dozen nodes, on which scipy's sparse-matrix set-up costs far more than a
    plain O(E log V) Dijkstra (docs/performance.md). Both add edge weights to settled distances the same way, so
    they give the same distances and the same tree whenever that tree is unique: every reached node
    has exactly one neighbour attaining its distance, and lies strictly farther than it. Otherwise
    (a tie of lengths, where the answer depends on the order scipy's heap settles nodes) scipy
    decides.
    """
    try:
        return _plain_dijkstra_chain(n_nodes, u.tolist(), v.tolist(), weight.tolist(), src, dst)
    except _Tie:
        graph = csr_matrix((weight, (u, v)), shape=(n_nodes, n_nodes))
        dist, pred = dijkstra(graph, directed=False, indices=src, return_predecessors=True)
        if not np.isfinite(dist[dst]):
            return None
        chain, k = [], pred[dst]
        while k != src:
            chain.append(int(k))
            k = pred[k]
        return chain[::-1]


def _plain_dijkstra_chain(n_nodes: int, u: list, v: list, weight: list, src: int, dst: int) -> list | None:
    """_shortest_chain by an O(V^2) Dijkstra; raises _Tie when the tree is not unique."""
    neighbours = [[] for _ in range(n_nodes)]
    for a, b, w in zip(u, v, weight):
        neighbours[a].append((b, w))
        neighbours[b].append((a, w))
    inf = float("inf")
    dist = [inf] * n_nodes
    dist[src] = 0.0
    settled = [False] * n_nodes
    for _ in range(n_nodes):
        k, best = -1, inf
        for node in range(n_nodes):
            if not settled[node] and dist[node] < best:
                k, best = node, dist[node]
        if k < 0:
            break
        settled[k] = True
        for node, w in neighbours[k]:
            if not settled[node] and best + w < dist[node]:
                dist[node] = best + w
    pred = [-1] * n_nodes
    for node in range(n_nodes):
        if node == src or dist[node] == inf:
            continue
        attaining = [k for k, w in neighbours[node] if dist[k] + w == dist[node]]
        if len(attaining) != 1 or not dist[attaining[0]] < dist[node] or any(
                dist[k] + w < dist[node] for k, w in neighbours[node]):
            raise _Tie
        pred[node] = attaining[0]
    if dist[dst] == inf:
        return None
    chain, k = [], pred[dst]
    while k != src:
        chain.append(k)
        k = pred[k]
    return chain[::-1]


@functools.lru_cache(maxsize=32)
def _obstacles(world: MapSpec, kind: str, clearance_m: float) -> _Obstacles:
    return _Obstacles(world, kind, clearance_m)


def route_waypoints(world: MapSpec, kind: str, start_xy, waypoints: np.ndarray, clearance_m: float) -> np.ndarray:
    """``waypoints`` (k, 2) with detours inserted: every straight link (from the start, then
    between consecutive waypoints) that meets the blocked area of ``kind`` grown by
    ``clearance_m`` is replaced by the shortest path around it. Raises ValueError when a link
    has no path (its end is enclosed by blocked area)."""
    waypoints = np.asarray(waypoints, float).reshape(-1, 2)
    if blocked_area(world, kind).is_empty or len(waypoints) == 0:
        return waypoints
    obstacles = _obstacles(world, kind, float(clearance_m))
    points = np.vstack([np.asarray(start_xy, float).reshape(1, 2), waypoints])
    blocked = ~obstacles.visible(points[:-1], points[1:])
    out = []
    for k in range(1, len(points)):
        if blocked[k - 1]:
            detour = obstacles.shortest_path(points[k - 1], points[k])
            if detour is None:
                raise ValueError(f"no path around the areas blocked for {kind} robots from "
                                 f"({points[k - 1][0]:.1f}, {points[k - 1][1]:.1f}) to "
                                 f"({points[k][0]:.1f}, {points[k][1]:.1f})")
            out.extend(detour)
        out.append(points[k])
    return np.array(out)


def first_blocked_sample(world: MapSpec, kind: str, x_m: np.ndarray, y_m: np.ndarray) -> int | None:
    """Index of the first sample strictly inside the blocked area of ``kind`` (None if none)."""
    blocked = blocked_area(world, kind)
    if blocked.is_empty:
        return None
    shapely.prepare(blocked)
    inside = np.flatnonzero(shapely.contains_xy(blocked, np.asarray(x_m, float), np.asarray(y_m, float)))
    return int(inside[0]) if len(inside) else None
