"""AGD's compiled kernels against the Python code they replace (kept here as the reference):
networkx's blossom matching and the subset programme (Christofides' matching step), Kruskal's
tree, the tour's kick loop, nearest-neighbour path, strip seeds, neighbour lists and path
lengths, the partition's cut search and boundary parameters, and the cells' band extents must
give the very same matchings, paths and floats, on random, grid-like and tie-heavy inputs."""
from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
import shapely
from scipy.spatial.distance import cdist

from simulation.kernels.matching import max_weight_matching
from simulation.planners import partition, tour


def _points(case: int, rng: np.random.Generator) -> np.ndarray:
    """Scattered, grid (shuffled, half-offset, rotated, hexagonal), coincident or collinear points:
    the grid-like ones make many equal or nearly equal slacks."""
    m = int(rng.integers(3, 62))
    side = int(np.ceil(np.sqrt(m)))
    spacing = float(rng.choice([1.0, 10.0, 16.97, 7.3, 0.1]))
    grid = spacing * np.array([(i, j) for i in range(side + 1) for j in range(side + 1)], dtype=float)
    kind = case % 7
    if kind == 0:
        return rng.uniform(0.0, 100.0, size=(m, 2))
    if kind == 1:
        return grid[rng.permutation(len(grid))[:m]]
    if kind == 2:
        return grid[:m] + rng.integers(0, 2, size=(m, 2)) * spacing / 2
    if kind == 3:
        angle = rng.uniform(0.0, np.pi)
        return grid[:m] @ np.array([[np.cos(angle), np.sin(angle)], [-np.sin(angle), np.cos(angle)]])
    if kind == 4:
        return grid[rng.integers(0, max(2, m // 3), size=m)]
    if kind == 5:
        return np.column_stack([rng.integers(0, m, size=m) * spacing, np.zeros(m)])
    return spacing * np.array([(i + 0.5 * (j % 2), 0.866 * j) for i in range(side) for j in range(side)])[:m]


def _networkx_matching(dist: np.ndarray, odd: list[int]) -> set[frozenset]:
    """networkx's min_weight_matching as christofides calls it (the reference)."""
    graph = nx.Graph()
    graph.add_weighted_edges_from((u, v, float(dist[u, v])) for a, u in enumerate(odd) for v in odd[a + 1:])
    return {frozenset(e) for e in nx.min_weight_matching(graph, weight="weight")}


@pytest.mark.parametrize("case", range(280))
def test_matching_is_networkx_matching(case):
    rng = np.random.default_rng(500 + case)
    pts = _points(case, rng)
    dist = cdist(pts, pts)
    m = len(pts)
    odd = sorted(rng.choice(m, size=2 * int(rng.integers(1, m // 2 + 1)), replace=False).tolist())
    got = {frozenset(e) for e in tour._networkx_min_matching(dist, odd)}
    assert got == _networkx_matching(dist, odd)


@pytest.mark.parametrize("case", range(60))
def test_matching_kernel_is_networkx_on_integer_ties(case):
    """Small integer weights on complete graphs (ties at every step, blossoms nested and
    expanded): the kernel's mates are networkx's max_weight_matching(maxcardinality=True) pairs."""
    rng = np.random.default_rng(700 + case)
    k = int(rng.integers(2, 31))
    w = rng.integers(0, int(rng.choice([2, 3, 6])), size=(k, k)).astype(float)
    w = w + w.T
    graph = nx.Graph()
    graph.add_weighted_edges_from((u, v, float(w[u, v])) for u in range(k) for v in range(u + 1, k))
    mate = max_weight_matching(w)
    got = {frozenset((a, int(b))) for a, b in enumerate(mate) if b >= 0}
    assert got == {frozenset(e) for e in nx.max_weight_matching(graph, maxcardinality=True)}


def test_matching_kernel_small_and_tied():
    assert max_weight_matching(np.zeros((1, 1))).tolist() == [-1]
    assert max_weight_matching(np.array([[0.0, 2.0], [2.0, 0.0]])).tolist() == [1, 0]
    square = np.array([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)])  # two optimal matchings
    assert {frozenset(e) for e in tour._networkx_min_matching(cdist(square, square), [0, 1, 2, 3])} == \
        _networkx_matching(cdist(square, square), [0, 1, 2, 3])
    same = np.zeros((6, 6))  # six coincident points: every matching ties
    assert {frozenset(e) for e in tour._networkx_min_matching(same, list(range(6)))} == \
        _networkx_matching(same, list(range(6)))


def _reference_kick(search: tour._LocalSearch, order: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The Python kick loop the kernel replaces, draw for draw."""
    n = len(order)
    if n < 8:
        return order
    best = order
    best_len = search._length(best)
    for _ in range(tour.N_KICKS):
        span = min(tour.KICK_SPAN, n)
        lo = int(rng.integers(0, n - span + 1))
        c1, c2, c3 = np.sort(rng.choice(np.arange(lo + 1, lo + span), size=3, replace=False))
        trial = np.concatenate([best[:c1], best[c2:c3], best[c1:c2], best[c3:]])
        touched = {int(best[k]) for k in (c1 - 1, c1, c2 - 1, c2, c3 - 1, min(c3, n - 1))}
        trial = search.improve(trial, queue_nodes=sorted(touched))
        trial_len = search._length(trial)
        if trial_len < best_len - tour._EPS:
            best, best_len = trial, trial_len
    return best


@pytest.mark.parametrize("case", range(60))
def test_kick_is_the_python_kick_loop(case):
    rng = np.random.default_rng(900 + case)
    pts = _points(case, rng)
    if case % 4 == 0:  # longer paths than the span, as AGD's robots have
        pts = np.vstack([pts, pts + [0.0, 200.0], rng.uniform(0.0, 300.0, size=(150, 2))])
    start = rng.uniform(-10.0, 50.0, size=2)
    search = tour._LocalSearch(pts, start)
    order = search.improve(rng.permutation(len(pts)))
    got = search.kick(order, np.random.default_rng(case))
    want = _reference_kick(search, order, np.random.default_rng(case))
    assert got.tolist() == want.tolist()


class _ReferenceBoundary(partition._ConvexBoundary):
    """The Python sweeps the partition kernel replaces."""

    def arc_area(self, a, b):
        return partition._shoelace(self.arc_polygon(a, b))

    def solve_forward(self, a, area_m2):
        n = len(self.xy)
        k_a, off_a = self._edge_at(a)
        origin = self.point(a)
        walked = self.edge_len[k_a] - off_a
        k = (k_a + 1) % n
        done = 0.0
        for _ in range(n - 1):
            k_next = (k + 1) % n
            tri = abs(_tri(origin, self.xy[k], self.xy[k_next]))
            if done + tri >= area_m2 and tri > 0.0:
                return a + walked + (area_m2 - done) / tri * self.edge_len[k]
            done += tri
            walked += self.edge_len[k]
            k = k_next
        return a + self.perimeter

    def solve_backward(self, b, area_m2):
        n = len(self.xy)
        k_b, off_b = self._edge_at(b)
        origin = self.point(b)
        walked = off_b
        k = k_b
        done = 0.0
        for _ in range(n - 1):
            k_prev = (k - 1) % n
            tri = abs(_tri(origin, self.xy[k], self.xy[k_prev]))
            if done + tri >= area_m2 and tri > 0.0:
                return b - walked - (area_m2 - done) / tri * self.edge_len[k_prev]
            done += tri
            walked += self.edge_len[k_prev]
            k = k_prev
        return b - self.perimeter


def _tri(p, q, r):
    return 0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1]))


def _reference_best_cut(boundary, s_sites, areas):
    k = len(s_sites)
    per = boundary.perimeter
    best = None
    for i in range(k):
        unwrapped = [s_sites[(i + m) % k] + per * ((i + m) // k) for m in range(-1, k)]
        for g in range(1, k):
            alpha0, alpha1 = unwrapped[0], unwrapped[1]
            beta0, beta1 = unwrapped[g], unwrapped[g + 1]
            need = sum(areas[(i + m) % k] for m in range(g))
            if not boundary.arc_area(alpha1, beta0) <= need <= boundary.arc_area(alpha0, beta1) + 1e-12 * boundary.area:
                continue
            a_lo = alpha0 if boundary.solve_forward(alpha0, need) >= beta0 else boundary.solve_backward(beta0, need)
            a_hi = alpha1 if boundary.solve_forward(alpha1, need) <= beta1 else boundary.solve_backward(beta1, need)
            a_lo, a_hi = min(a_lo, a_hi), max(a_lo, a_hi)
            smaller = min(need, boundary.area - need)

            def score(a, need=need, beta0=beta0, beta1=beta1, smaller=smaller):
                b = min(max(boundary.solve_forward(a, need), beta0), beta1)
                return math.dist(boundary.point(a), boundary.point(b)) / math.sqrt(smaller)

            grid = np.linspace(a_lo, a_hi, 9)
            scores = [score(a) for a in grid]
            m_best = int(np.argmin(scores))
            if best is None or scores[m_best] < best[0] - 1e-12:
                bracket = (grid[max(m_best - 1, 0)], grid[min(m_best + 1, 8)])
                best = (scores[m_best], i, g, float(grid[m_best]), bracket, need, beta0, beta1, score)
    _, i, g, a, (lo, hi), need, beta0, beta1, score = best
    ratio = (math.sqrt(5.0) - 1.0) / 2.0  # golden-section refinement, never worse than the incumbent
    x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    f1, f2 = score(x1), score(x2)
    for _ in range(40):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - ratio * (hi - lo)
            f1 = score(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + ratio * (hi - lo)
            f2 = score(x2)
    x = x1 if f1 <= f2 else x2
    a = x if score(x) <= score(a) else a
    b = min(max(boundary.solve_forward(a, need), beta0), beta1)
    return i, g, a, b


def _convex_polygon(case: int, rng: np.random.Generator) -> list[tuple[float, float]]:
    """Rectangles (AGD's maps and their pieces), random hulls, and thin or tiny ones."""
    if case % 3 == 0:
        w, h = (float(v) for v in rng.choice([1.0, 96.0, 400.0, 800.0, 1234.5], size=2))
        return [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
    pts = rng.uniform(0.0, 100.0, size=(int(rng.integers(3, 30)), 2)) * ([1.0, 0.01] if case % 7 == 1 else 1.0)
    return partition._ccw_vertices(shapely.MultiPoint([tuple(p) for p in pts]).convex_hull)


@pytest.mark.parametrize("case", range(150))
def test_best_cut_is_the_python_cut(case):
    rng = np.random.default_rng(1300 + case)
    vertices = _convex_polygon(case, rng)
    boundary = _ReferenceBoundary(vertices)
    k = int(rng.integers(2, 10))
    if case % 5 == 4:  # sites at vertices and coincident sites: ties in the sweep
        s_sites = sorted(rng.choice(boundary.s_vertex + [boundary.s_vertex[0]] * 2, size=k).tolist())
    else:
        s_sites = sorted(rng.uniform(0.0, boundary.perimeter, size=k).tolist())
    shares = rng.uniform(0.2, 1.0, size=k) if case % 2 else np.ones(k)
    areas = (shares * boundary.area / shares.sum()).tolist()
    assert partition._best_cut(boundary, s_sites, areas) == _reference_best_cut(boundary, s_sites, areas)


def _reference_nearest_neighbour_path(pts, start):
    left = np.ones(len(pts), dtype=bool)
    order = np.empty(len(pts), dtype=int)
    here = start
    for k in range(len(pts)):
        d2 = np.where(left, np.sum((pts - here) ** 2, axis=1), np.inf)
        order[k] = int(np.argmin(d2))
        left[order[k]] = False
        here = pts[order[k]]
    return order


@pytest.mark.parametrize("case", range(60))
def test_nearest_neighbour_path_is_the_numpy_path(case):
    rng = np.random.default_rng(1700 + case)
    pts = _points(case, rng)  # grids and coincident points: equal distances everywhere
    start = pts[0] if case % 5 == 0 else rng.uniform(-10.0, 50.0, size=2)
    got = tour._nearest_neighbour_path(pts, start)
    assert got.tolist() == _reference_nearest_neighbour_path(pts, start).tolist()


@pytest.mark.parametrize("case", range(20))
def test_path_lengths_are_single_path_lengths(case):
    rng = np.random.default_rng(2100 + case)
    pts = _points(case, rng) * (1.0 if case % 2 else 1e4)
    start = rng.uniform(-10.0, 50.0, size=2)
    orders = [rng.permutation(len(pts)) for _ in range(int(rng.integers(1, 20)))]
    want = [float(np.sum(np.hypot(*np.diff(np.vstack([start[None, :], pts[o]]), axis=0).T))) for o in orders]
    assert tour.path_lengths_m(pts, start, orders) == want


@pytest.mark.parametrize("case", range(30))
def test_neighbour_lists_drop_each_node_itself(case):
    rng = np.random.default_rng(2300 + case)
    pts = _points(case, rng)  # coincident points: a node need not be its own first neighbour
    start = pts[1] if case % 3 == 0 else rng.uniform(-10.0, 50.0, size=2)
    search = tour._LocalSearch(pts, start)
    nodes = np.vstack([pts, start[None, :]])
    k = min(tour.N_NEIGHBOURS, len(pts))
    idx = tour.cKDTree(nodes).query(nodes, k=k + 1)[1]
    for a, row in enumerate(idx.tolist()):
        assert search.neigh[a].tolist() == [c for c in row if c != a][:k]
        assert search.n_neigh[a] == k
    assert search.n_neigh[-1] == 0 and not search.neigh[-1].any()


@pytest.mark.parametrize("case", range(42))
def test_christofides_cycle_is_networkx_tour_on_tie_heavy_points(case):
    dist = cdist(*[_points(case, np.random.default_rng(2500 + case))] * 2)
    graph = nx.Graph()
    iu, ju = np.triu_indices(len(dist), k=1)
    graph.add_weighted_edges_from(zip(iu.tolist(), ju.tolist(), dist[iu, ju].tolist()))
    assert tour.christofides_cycle(dist) == nx.approximation.christofides(graph, weight="weight")


@pytest.mark.parametrize("case", range(80))
def test_channel_extents_are_numpys(case):
    from simulation.kernels.agd import channel_extents
    from simulation.planners import agd

    rng = np.random.default_rng(2700 + case)
    vertices = np.array(_convex_polygon(case, rng))
    if case % 4 == 1:  # vertices and crossings at u = 0 and v on band lines: zeros and ties
        vertices = vertices - vertices[0]
    angle = [0.0, np.pi / 2, rng.uniform(0.0, np.pi)][case % 3]
    uv = vertices @ np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    m = int(rng.integers(1, 12))
    v_edges = uv[:, 1].min() + (uv[:, 1].max() - uv[:, 1].min()) * np.arange(m + 1) / m
    want = agd._channel_extents_numpy(uv, v_edges)
    lo, hi, ok = channel_extents(uv[:, 0].copy(), uv[:, 1].copy(), v_edges)
    got = agd._channel_extents(uv, v_edges)
    for a, b in zip(got, want):
        assert a.tobytes() == b.tobytes()  # bit for bit, the sign of zero included
    if ok:
        assert lo.tobytes() == want[0].tobytes() and hi.tobytes() == want[1].tobytes()


def test_channel_extents_defer_signed_zero_ties_to_numpy():
    from simulation.kernels.agd import channel_extents

    u = np.array([0.0, 2.0, 2.0, -0.0])  # a unit square whose left side is at u = +0 and -0
    v = np.array([0.0, 0.0, 1.0, 1.0])
    assert not channel_extents(u, v, np.array([0.0, 1.0]))[2]
    assert channel_extents(np.abs(u), v, np.array([0.0, 1.0]))[2]


def test_boundary_params_are_shapely_projections():
    rng = np.random.default_rng(3100)
    for case in range(20):
        boundary = partition._ConvexBoundary(_convex_polygon(case, rng))
        ring = shapely.Polygon(boundary.xy).exterior
        anchors = [tuple(p) for p in rng.uniform(-20.0, 120.0, size=(5, 2))] + [boundary.xy[0]]
        want = [float(ring.project(shapely.Point(xy))) % boundary.perimeter for xy in anchors]
        assert partition._boundary_params(boundary, anchors) == want


def _reference_unique_min_matching(dist, odd):
    """The numpy dynamic programme the kernel replaces."""
    k = len(odd)
    w = dist[np.ix_(odd, odd)]
    best = np.full(1 << k, np.inf)
    second = np.full(1 << k, np.inf)
    best[0] = 0.0
    for i in range(k - 2, -1, -1):
        rest = np.arange(1 << (k - 1 - i)) << (i + 1)
        j = np.arange(i + 1, k)[:, None]
        has = (rest[None, :] >> j) & 1 == 1
        without = np.where(has, rest[None, :] ^ (1 << j), 0)
        first = np.where(has, w[i, i + 1:, None] + best[without], np.inf)
        other = np.where(has, w[i, i + 1:, None] + second[without], np.inf)
        lowest = np.argmin(first, axis=0)
        columns = np.arange(len(rest))
        runner_up = np.partition(first, 1, axis=0)[1] if k - 1 - i > 1 else np.full(len(rest), np.inf)
        best[rest | (1 << i)] = first[lowest, columns]
        second[rest | (1 << i)] = np.minimum(runner_up, other[lowest, columns])
    full = (1 << k) - 1
    if not second[full] > best[full] + tour._MATCHING_GAP_M:
        return None
    pairs, mask = [], full
    while mask:
        i = (mask & -mask).bit_length() - 1
        j = min((j for j in range(i + 1, k) if mask >> j & 1), key=lambda j: w[i, j] + best[mask ^ (1 << i) ^ (1 << j)])
        pairs.append((odd[i], odd[j]))
        mask ^= (1 << i) | (1 << j)
    return pairs


@pytest.mark.parametrize("case", range(140))
def test_unique_min_matching_is_the_numpy_programme(case):
    rng = np.random.default_rng(3300 + case)
    pts = _points(case, rng)
    dist = cdist(pts, pts)
    m = len(pts)
    odd = sorted(rng.choice(m, size=min(2 * int(rng.integers(1, 7)), m - m % 2), replace=False).tolist())
    assert tour._unique_min_matching(dist, odd) == _reference_unique_min_matching(dist, odd)
