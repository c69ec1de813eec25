"""Visiting order of waypoints from a fixed start: an open travelling-salesman path.

Method. The paper orders each robot's waypoints with Christofides' heuristic (N. Christofides,
"Worst-case analysis of a new heuristic for the travelling salesman problem", 1976; reprinted
Operations Research Forum 2022). Christofides builds a closed tour over the start and the
waypoints (the tour networkx.approximation.christofides returns on the complete Euclidean graph,
reproduced node for node without building that graph by :func:`christofides_cycle`); we rotate it to
the start and drop the closing edge on the side that removes the longer edge, i.e. keep the
better of the two directions. Then 2-opt and Or-opt (segments of 1-3 waypoints, either
orientation) with neighbour lists and don't-look bits improve the open path, followed by a few
seeded double-bridge kicks (iterated local search; a kick is kept only if it shortens the path).

Deviations, and why:
- Christofides' matching step is ~O(n^3) (run by the compiled port
  :mod:`simulation.kernels.matching` of networkx's blossom matching; the limit below shapes the
  plans, so it stays whatever the matching costs), too slow for the ~1000 waypoints of a
  small-footprint robot under a per-run budget of about a second. Above
  ``CHRISTOFIDES_MAX_POINTS`` waypoints the construction is a boustrophedon (strip) seed instead:
  points binned into strips along x or y and swept in serpentine order, the shortest of several
  strip widths, axes and sweep senses; a caller that knows its lawnmower order (AGD's channels)
  passes it as ``initial_order``. The same local search improves the shortest such seed and,
  separately, a nearest-neighbour path (better on scattered points); the shorter result wins.
  On grid-like waypoints a boustrophedon is already near-optimal and the local search only
  shortens a path, so the result is never worse than it.
- Below the limit the best seed is improved too and the shorter of the two results is kept, a
  cheap safeguard that keeps small tours from being worse than a lawnmower.
- The open path is handled as a closed tour with a dummy end node at distance 0 from every
  waypoint, pinned after the last waypoint: every local-search move is then an ordinary
  closed-tour move that never touches the edges at the start or at the dummy.

Complexity: local search O(n k) per pass with k = 8 neighbours, moves O(n) each; Christofides
O(n^3) below the limit (measured: docs/performance.md, benchmarks/bench_planners.py).

Example:
    >>> order_tour([(0, 0), (2, 0), (1, 0)], start_xy=(-1, 0), seed=0).tolist()
    [0, 2, 1]
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

CHRISTOFIDES_MAX_POINTS = 60  # above this the strip seed replaces Christofides (see module doc)
N_NEIGHBOURS = 8  # candidate list size of 2-opt / Or-opt
N_KICKS = 20  # double-bridge kicks of the iterated local search
KICK_SPAN = 30  # a kick permutes three segments within this many consecutive tour positions
_EPS = 1e-9  # minimal accepted improvement, metres
_MATCHING_GAP_M = 1e-6  # a matching is certified unique only if every other is this much longer
_MATCHING_DP_MAX_NODES = 12  # above this many odd-degree nodes the blossom matching is faster


def path_length_m(points_xy: np.ndarray, start_xy: Sequence[float], order: np.ndarray) -> float:
    """Length of the open path start -> points[order[0]] -> ... -> points[order[-1]]."""
    if len(order) == 0:
        return 0.0
    return path_lengths_m(points_xy, start_xy, [order])[0]


def path_lengths_m(points_xy: np.ndarray, start_xy: Sequence[float], orders: Sequence[np.ndarray]) -> list[float]:
    """:func:`path_length_m` of each of several orders of the same (nonzero) length, in one pass:
    the same numpy operations on the same values (hypot of the coordinate differences, strided
    as in a single path's, then each path's own sum), so the same floats."""
    pts = np.asarray(points_xy, dtype=float)
    seq = np.empty((len(orders), len(orders[0]) + 1, 2))
    seq[:, 0] = np.asarray(start_xy, dtype=float)
    seq[:, 1:] = pts[np.stack(orders)]
    steps = seq[:, 1:] - seq[:, :-1]
    return [float(np.sum(row)) for row in np.hypot(steps[..., 0], steps[..., 1])]


def order_tour(points_xy, start_xy: Sequence[float], seed: int,
               initial_order: Sequence[int] | None = None) -> np.ndarray:
    """Visiting order (indices into ``points_xy``) of an open path from ``start_xy``.

    Args:
        points_xy: (n, 2) waypoints, metres.
        start_xy: the robot's start (not a waypoint, not revisited).
        seed: seeds the double-bridge kicks; the result is deterministic given it.
        initial_order: optional permutation of range(n) used as an extra construction
            (e.g. a lawnmower order the caller knows).
    Returns:
        int array, a permutation of range(n).
    Raises:
        ValueError: on bad shapes, non-finite coordinates or a bad ``initial_order``.
    """
    pts = np.asarray(points_xy, dtype=float)
    if pts.size == 0:
        return np.empty(0, dtype=int)
    start = np.asarray(start_xy, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or start.shape != (2,):
        raise ValueError(f"points_xy must be (n, 2) and start_xy (2,), got {pts.shape} and {start.shape}")
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(start))):
        raise ValueError("coordinates must be finite")
    n = len(pts)
    if initial_order is not None:
        initial_order = np.asarray(initial_order, dtype=int)
        if initial_order.shape != (n,) or not np.array_equal(np.sort(initial_order), np.arange(n)):
            raise ValueError("initial_order must be a permutation of range(len(points_xy))")
    if n <= 2:
        orders = [np.arange(n), np.arange(n)[::-1]]
        return _shortest(pts, start, orders).copy()

    seeds = _strip_seeds(pts, start)
    if initial_order is not None:
        seeds.append(initial_order)
    best_seed = _shortest(pts, start, seeds)
    search = _LocalSearch(pts, start)
    # Strip seeds suit grid-like waypoints; on scattered points 2-opt from them stalls in a
    # poor optimum, where a nearest-neighbour construction does better: improve both.
    candidates = [search.improve(best_seed), search.improve(_nearest_neighbour_path(pts, start))]
    if n <= CHRISTOFIDES_MAX_POINTS:
        candidates.append(search.improve(_christofides_path(pts, start)))
    best = _shortest(pts, start, candidates)
    return search.kick(best, np.random.default_rng(seed))


def _shortest(pts: np.ndarray, start: np.ndarray, orders: list[np.ndarray]) -> np.ndarray:
    """The first of the shortest of ``orders`` (as ``min`` by :func:`path_length_m`)."""
    lengths = path_lengths_m(pts, start, orders)
    return orders[lengths.index(min(lengths))]


def _christofides_path(pts: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Christofides tour over start + points, rotated to the start, closing edge dropped."""
    n = len(pts)
    nodes = np.vstack([pts, start[None, :]])  # node n is the start
    dist = cdist(nodes, nodes)
    cycle = christofides_cycle(dist)[:-1]
    k = cycle.index(n)
    path = cycle[k + 1:] + cycle[:k]  # the waypoints after the start, around the cycle
    # Keep the direction whose dropped closing edge (last waypoint -> start) is the longer.
    if dist[path[0], n] > dist[path[-1], n]:
        path = path[::-1]
    return np.asarray(path, dtype=int)


def christofides_cycle(dist: np.ndarray) -> list[int]:
    """The closed tour ``networkx.approximation.christofides`` returns on the complete graph of
    the symmetric distance matrix ``dist`` (nodes 0..m-1 added in index order), computed
    without building that graph: the same tour, node for node.

    Each step reproduces networkx's (3.x) choices: Kruskal's minimum spanning tree over the edges
    stably sorted by weight in (u < v) row order (networkx's edge order; the compiled
    :func:`simulation.kernels.tour.spanning_tree`), the odd-degree nodes' minimum-weight perfect
    matching, the Eulerian circuit of tree + matching that networkx's ``eulerian_circuit`` walks
    on the multigraph christofides builds (:func:`_euler_circuit_nodes`; it depends on the
    matching's edges, not on their order) and the shortcut to first visits. The matching is
    :func:`_unique_min_matching` when that certifies it as the only optimum (then networkx's exact
    blossom algorithm returns it too); otherwise networkx's blossom algorithm decides, on the graph
    min_weight_matching would give it (near-ties, which grid-like cell centres make common, are
    settled by its floating-point path), as reproduced step for step by
    :func:`_networkx_min_matching`. O(m^2 log m) plus the matching; the tests compare it with networkx.
    """
    from simulation.kernels.tour import spanning_tree  # numba: loaded only when planning

    iu, ju = np.triu_indices(len(dist), k=1)  # networkx's edge order; the stable sort stays numpy's (see _strip_seeds)
    tree, odd = spanning_tree(iu, ju, np.argsort(dist[iu, ju], kind="stable"), len(dist))
    tree_edges = [tuple(e) for e in tree.tolist()]
    odd = odd.tolist()
    matching = _unique_min_matching(dist, odd)
    if matching is None:
        matching = _networkx_min_matching(dist, odd)
    cycle, seen = [], set()
    for node in _euler_circuit_nodes(tree_edges + [tuple(e) for e in matching]):
        if node not in seen:  # shortcut: each node at its first visit
            cycle.append(node)
            seen.add(node)
    cycle.append(cycle[0])
    return cycle


def _euler_circuit_nodes(edges: list[tuple[int, int]]) -> list[int]:
    """The nodes, in order, of the Eulerian circuit ``networkx.eulerian_circuit`` walks on the
    MultiGraph built by adding ``edges`` in order (each node's degree even, the graph connected).

    networkx's circuit takes, at each step, the current node's first neighbour in adjacency
    order, in the copy it walks: ``MultiGraph.copy`` re-adds the edges node by node, so a node's
    neighbours become those earlier in node order (in that order) and then its own later
    neighbours in their original order. Parallel edges are a count (which key goes first does
    not change the nodes). Hierholzer's stack walk as networkx does it, O(edges).
    """
    original: dict[int, dict[int, list[int]]] = {}
    for u, v in edges:
        for a in (u, v):
            original.setdefault(a, {})
        if v in original[u]:
            original[u][v][0] += 1
        else:
            original[u][v] = original[v][u] = [1]  # shared, as networkx shares the key dict
    adjacency: dict[int, dict[int, list[int]]] = {a: {} for a in original}
    for u, neighbours in original.items():
        for v, count in neighbours.items():
            if v not in adjacency[u]:
                adjacency[u][v] = adjacency[v][u] = [count[0]]
    stack, walk = [next(iter(adjacency))], []
    while stack:
        here = stack[-1]
        neighbours = adjacency[here]
        if not neighbours:
            walk.append(here)
            stack.pop()
            continue
        there = next(iter(neighbours))
        stack.append(there)
        count = neighbours[there]
        count[0] -= 1
        if not count[0]:
            del neighbours[there]
            del adjacency[there][here]
    return walk


def _unique_min_matching(dist: np.ndarray, odd: list[int]) -> list[tuple[int, int]] | None:
    """The minimum-weight perfect matching of the nodes ``odd`` (an even count k) under ``dist``
    when it is certified to be the only matching within ``_MATCHING_GAP_M`` of the optimum;
    None for a tie or near-tie, or above ``_MATCHING_DP_MAX_NODES`` nodes.

    Exact dynamic programme over node subsets: the best and second-best weight of a perfect
    matching of subset S pair S's lowest node i with each j in S, over the best and second-best
    of S - {i, j} (distinct j or distinct rest give distinct matchings), O(k 2^k): the compiled
    :func:`simulation.kernels.matching.unique_min_matching`. When the second-best weight exceeds
    the best by more than the gap the optimum is unique, so any exact algorithm (networkx's
    blossom one included) returns it.
    """
    from simulation.kernels.matching import unique_min_matching  # numba: loaded only when planning

    if len(odd) > _MATCHING_DP_MAX_NODES:
        return None
    unique, mate_of = unique_min_matching(np.ascontiguousarray(dist[np.ix_(odd, odd)]), _MATCHING_GAP_M)
    if not unique:
        return None
    return [(odd[i], odd[j]) for i, j in enumerate(mate_of.tolist()) if i < j]


def _networkx_min_matching(dist: np.ndarray, odd: list[int]) -> list[tuple[int, int]]:
    """networkx's minimum-weight perfect matching of the complete graph on ``odd``, built as
    christofides builds it (the odd nodes' subgraph of the complete graph, in index order):
    min_weight_matching's own transformation (weights ``1 + max - w``) and its max-weight
    matching, by the compiled :func:`simulation.kernels.matching.max_weight_matching`, which makes
    networkx's choices step for step (the tests compare it with networkx)."""
    from simulation.kernels.matching import max_weight_matching  # numba: loaded only when planning

    w = dist[np.ix_(odd, odd)]
    top = 1 + float(w[np.triu_indices(len(odd), k=1)].max())  # min_weight_matching's 1 + max(weights)
    mate = max_weight_matching(top - w)
    return [(odd[a], odd[b]) for a, b in enumerate(mate.tolist()) if a < b]


def _nearest_neighbour_path(pts: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Greedy nearest-neighbour order from the start (first minimum of the squared distances on
    ties), O(n^2): the compiled :func:`simulation.kernels.tour.nearest_neighbour_path`."""
    from simulation.kernels.tour import nearest_neighbour_path  # numba: loaded only when planning

    return nearest_neighbour_path(pts[:, 0].copy(), pts[:, 1].copy(), float(start[0]), float(start[1]))


def _strip_seeds(pts: np.ndarray, start: np.ndarray) -> list[np.ndarray]:
    """Serpentine strip orders along x and y for a few strip widths and both sweep senses."""
    n = len(pts)
    nn_dist = cKDTree(pts).query(pts, k=2)[0][:, 1]
    spacing = float(np.median(nn_dist))
    extent = np.ptp(pts, axis=0)
    widths = [spacing] if spacing > 0 else []
    if extent[0] * extent[1] > 0:  # classic strip width for scattered points, sqrt(3 A / n)
        widths.append(math.sqrt(3.0 * extent[0] * extent[1] / n))
    if not widths:  # all points coincide
        return [np.arange(n)]
    # numpy's sorts, not a kernel: compiling a stable sort costs far more than it saves per tour
    # (docs/performance.md, compiled simulation)
    seeds = []
    for axis in (0, 1):
        across, along = pts[:, axis], pts[:, 1 - axis]
        for width in widths:
            strip = np.floor((across - across.min()) / width + 0.5).astype(int)
            # Renumber occupied strips consecutively so that the serpentine alternates.
            strip = np.unique(strip, return_inverse=True)[1]
            for flip in (1.0, -1.0):
                key_along = np.where(strip % 2 == 0, along, -along) * flip
                order = np.lexsort((key_along, strip))
                seeds.append(order)
                seeds.append(order[::-1].copy())
    return seeds


class _LocalSearch:
    """2-opt + Or-opt on an open path with a fixed start, using neighbour lists.

    Tour layout: t[0] is the start node (id n), t[-1] the dummy end node (id n + 1) at distance
    0 from every node; waypoint ids are 0..n-1. Moves never cut the dummy-start edge, so both
    stay pinned. The search itself is the compiled :func:`simulation.kernels.tour.local_search`
    (distances by CPython's own hypot algorithm, so the tours are those of the former Python
    search, node for node).
    """

    def __init__(self, pts: np.ndarray, start: np.ndarray):
        self.n = len(pts)
        nodes = np.vstack([pts, start[None, :]])
        self.x_array, self.y_array = nodes[:, 0].copy(), nodes[:, 1].copy()
        k = min(N_NEIGHBOURS, self.n)
        idx = cKDTree(nodes).query(nodes, k=k + 1)[1]
        # Drop each node itself explicitly (with coincident points it need not come first), or
        # the farthest of the k + 1 where it is missing: the k nearest others, in query order.
        keep = idx != np.arange(len(nodes))[:, None]
        keep[keep.all(axis=1), -1] = False
        self.neigh = np.zeros((self.n + 2, k), dtype=np.int64)  # the dummy end node (last row) has none
        self.neigh[:-1] = idx[keep].reshape(len(nodes), k)
        self.n_neigh = np.full(self.n + 2, k, dtype=np.int64)
        self.n_neigh[-1] = 0

    def improve(self, order: np.ndarray, queue_nodes=None) -> np.ndarray:
        """Local optimum reached from ``order`` (indices of waypoints); ``queue_nodes``: examine
        only these nodes (and those moves touch), without the closing full sweeps."""
        from simulation.kernels.tour import local_search  # numba: loaded only when planning

        t = np.concatenate([[self.n], np.asarray(order, dtype=np.int64), [self.n + 1]])
        first = t[:-1] if queue_nodes is None else np.asarray(queue_nodes, dtype=np.int64)
        local_search(t, self.x_array, self.y_array, self.neigh, self.n_neigh, first, queue_nodes is None, _EPS)
        return t[1:-1].astype(int)

    def kick(self, order: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Iterated local search: ``N_KICKS`` local double-bridge moves, each kept if shorter.

        The kicks' positions do not depend on the search, so all are drawn first (the same draws
        in the same order); the compiled :func:`simulation.kernels.tour.kick_search` runs kicks
        until one ends in a different path, whose length numpy compares here."""
        from simulation.kernels.tour import kick_search  # numba: loaded only when planning

        n = len(order)
        if n < 8:
            return order
        span = min(KICK_SPAN, n)
        cuts = np.empty((N_KICKS, 3), dtype=np.int64)
        for m in range(N_KICKS):
            lo = int(rng.integers(0, n - span + 1))
            # choice(k) draws what choice(arange(lo + 1, lo + 1 + k)) draws, as indices into it
            cuts[m] = lo + 1 + rng.choice(span - 1, size=3, replace=False)
        best = order
        best_len = self._length(best)
        m = 0
        while True:
            m, trial = kick_search(np.asarray(best, dtype=np.int64), cuts, m, self.x_array, self.y_array,
                                   self.neigh, self.n_neigh, _EPS)
            if m == N_KICKS:
                return best
            trial_len = self._length(trial)
            if trial_len < best_len - _EPS:
                best, best_len = trial, trial_len
            m += 1

    def _length(self, order: np.ndarray) -> float:
        seq = np.concatenate([[self.n], order])
        return float(np.sum(np.hypot(np.diff(self.x_array[seq]), np.diff(self.y_array[seq]))))
