"""AGD's compiled kernels against their references (tests/references/matching.py, tour.py,
partition.py): networkx's blossom matching and the subset programme (Christofides' matching step), Kruskal's
tree, the tour's kick loop, nearest-neighbour path, strip seeds, neighbour lists and path
lengths, the partition's cut search and boundary parameters, and the cells' band extents must
give the very same matchings, paths and floats, on random, grid-like and tie-heavy inputs."""
from __future__ import annotations

import numpy as np
import pytest
import shapely
from scipy.spatial.distance import cdist

from simulation.kernels.matching import max_weight_matching
from simulation.planners import partition, tour
from tests.references import matching as matching_reference, partition as partition_reference, tour as tour_reference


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




@pytest.mark.parametrize("case", range(280))
def test_matching_is_networkx_matching(case):
    rng = np.random.default_rng(500 + case)
    pts = _points(case, rng)
    dist = cdist(pts, pts)
    m = len(pts)
    odd = sorted(rng.choice(m, size=2 * int(rng.integers(1, m // 2 + 1)), replace=False).tolist())
    got = {frozenset(e) for e in tour._networkx_min_matching(dist, odd)}
    assert got == matching_reference.min_weight_matching(dist, odd)


@pytest.mark.parametrize("case", range(60))
def test_matching_kernel_is_networkx_on_integer_ties(case):
    """Small integer weights on complete graphs (ties at every step, blossoms nested and
    expanded): the kernel's mates are networkx's max_weight_matching(maxcardinality=True) pairs."""
    rng = np.random.default_rng(700 + case)
    k = int(rng.integers(2, 31))
    w = rng.integers(0, int(rng.choice([2, 3, 6])), size=(k, k)).astype(float)
    w = w + w.T
    mate = max_weight_matching(w)
    got = {frozenset((a, int(b))) for a, b in enumerate(mate) if b >= 0}
    assert got == matching_reference.max_weight_matching(w)


def test_matching_kernel_small_and_tied():
    assert max_weight_matching(np.zeros((1, 1))).tolist() == [-1]
    assert max_weight_matching(np.array([[0.0, 2.0], [2.0, 0.0]])).tolist() == [1, 0]
    square = np.array([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)])  # two optimal matchings
    assert {frozenset(e) for e in tour._networkx_min_matching(cdist(square, square), [0, 1, 2, 3])} == \
        matching_reference.min_weight_matching(cdist(square, square), [0, 1, 2, 3])
    same = np.zeros((6, 6))  # six coincident points: every matching ties
    assert {frozenset(e) for e in tour._networkx_min_matching(same, list(range(6)))} == \
        matching_reference.min_weight_matching(same, list(range(6)))




@pytest.mark.parametrize("case", range(60))
def test_kick_is_the_python_kick_loop(case):
    rng = np.random.default_rng(900 + case)
    pts = _points(case, rng)
    if case % 4 == 0:  # longer paths than the span, as AGD's robots have
        shifted = pts + np.array([0.0, 200.0])  # every point moved 200 m up (numpy broadcasting)
        pts = np.vstack([pts, shifted, rng.uniform(0.0, 300.0, size=(150, 2))])
    start = rng.uniform(-10.0, 50.0, size=2)
    search = tour._LocalSearch(pts, start)
    order = search.improve(rng.permutation(len(pts)))
    got = search.kick(order, np.random.default_rng(case))
    want = tour_reference.kick(search, order, np.random.default_rng(case))
    assert got.tolist() == want.tolist()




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
    boundary = partition_reference.Boundary(vertices)
    k = int(rng.integers(2, 10))
    if case % 5 == 4:  # sites at vertices and coincident sites: ties in the sweep
        s_sites = sorted(rng.choice(boundary.s_vertex + [boundary.s_vertex[0]] * 2, size=k).tolist())
    else:
        s_sites = sorted(rng.uniform(0.0, boundary.perimeter, size=k).tolist())
    shares = rng.uniform(0.2, 1.0, size=k) if case % 2 else np.ones(k)
    areas = (shares * boundary.area / shares.sum()).tolist()
    assert partition._best_cut(boundary, s_sites, areas) == partition_reference.best_cut(boundary, s_sites, areas)




@pytest.mark.parametrize("case", range(60))
def test_nearest_neighbour_path_is_the_numpy_path(case):
    rng = np.random.default_rng(1700 + case)
    pts = _points(case, rng)  # grids and coincident points: equal distances everywhere
    start = pts[0] if case % 5 == 0 else rng.uniform(-10.0, 50.0, size=2)
    got = tour._nearest_neighbour_path(pts, start)
    assert got.tolist() == tour_reference.nearest_neighbour_path(pts, start).tolist()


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
    assert tour.christofides_cycle(dist) == tour_reference.christofides(dist)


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




@pytest.mark.parametrize("case", range(140))
def test_unique_min_matching_is_the_numpy_programme(case):
    rng = np.random.default_rng(3300 + case)
    pts = _points(case, rng)
    dist = cdist(pts, pts)
    m = len(pts)
    odd = sorted(rng.choice(m, size=min(2 * int(rng.integers(1, 7)), m - m % 2), replace=False).tolist())
    assert tour._unique_min_matching(dist, odd) == matching_reference.unique_min_matching(dist, odd)
