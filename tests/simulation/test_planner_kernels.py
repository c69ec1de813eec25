"""The planners' fast kernels against the computations they replace: each must give the same
values bit for bit (the paper's planners keep their plans, hence the stored run keys)."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial.distance import cdist

from simulation.kernels import darp as darp_kernels
from simulation.kernels.numeric import python_hypot
from simulation.planners import partition, tour
from tests.references import matching as matching_reference, tour as tour_reference


def _points(case: int, rng: np.random.Generator) -> np.ndarray:
    """Scattered points, an axis-aligned grid (ties everywhere) or a rotated grid."""
    m = int(rng.integers(3, 62))
    side = int(np.ceil(np.sqrt(m)))
    grid = np.array([(10.0 * i, 7.0 * j) for i in range(side) for j in range(side)])[:m]
    if case % 3 == 0:
        return rng.uniform(0.0, 100.0, size=(m, 2))
    if case % 3 == 1:
        return grid
    angle = rng.uniform(0.0, np.pi)
    return grid @ np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])


@pytest.mark.parametrize("case", range(45))
def test_christofides_cycle_is_networkx_tour(case):
    dist = cdist(*[_points(case, np.random.default_rng(case))] * 2)
    assert tour.christofides_cycle(dist) == tour_reference.christofides(dist)


def _brute_force_matchings(w: np.ndarray) -> list[tuple[float, frozenset]]:
    def matchings(nodes):
        if not nodes:
            yield []
            return
        first, rest = nodes[0], nodes[1:]
        for k, other in enumerate(rest):
            for tail in matchings(rest[:k] + rest[k + 1:]):
                yield [(first, other), *tail]
    return sorted((sum(w[i, j] for i, j in m), frozenset(m)) for m in matchings(list(range(len(w)))))


@pytest.mark.parametrize("case", range(20))
def test_unique_min_matching_is_the_optimum_or_declines_a_tie(case):
    rng = np.random.default_rng(100 + case)
    k = 2 * int(rng.integers(1, 6))
    pts = rng.uniform(0, 50, size=(k, 2)) if case % 2 else rng.integers(0, 4, size=(k, 2)).astype(float)
    dist = cdist(pts, pts)
    found = tour._unique_min_matching(dist, list(range(k)))
    ranked = _brute_force_matchings(dist)
    unique = len(ranked) == 1 or ranked[1][0] > ranked[0][0] + tour._MATCHING_GAP_M
    if unique:
        assert found is not None and frozenset(found) == ranked[0][1]
    else:
        assert found is None


def test_unique_min_matching_declines_the_square():
    square = np.array([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)])  # two optimal matchings
    assert tour._unique_min_matching(cdist(square, square), [0, 1, 2, 3]) is None
    wide = square * [2.0, 1.0]  # now the short sides pair up, uniquely
    assert sorted(tour._unique_min_matching(cdist(wide, wide), [0, 1, 2, 3])) == [(0, 2), (1, 3)]


@pytest.mark.parametrize("case", range(6))
def test_min_matching_is_networkx_min_weight_matching(case):
    rng = np.random.default_rng(200 + case)
    pts = rng.uniform(0, 100, size=(40, 2))
    dist = cdist(pts, pts)
    odd = sorted(rng.choice(40, size=18, replace=False).tolist())
    got = {frozenset(e) for e in tour._networkx_min_matching(dist, odd)}
    assert got == matching_reference.min_weight_matching(dist, odd)


def test_python_hypot_is_cpythons():
    rng = np.random.default_rng(3)
    values = np.concatenate([rng.uniform(-1e4, 1e4, 20000), rng.uniform(-1.0, 1.0, 20000),
                             np.arange(-400.0, 400.0, 16.970562748477143), [0.0, 3.0, 4.0, 1e-300, 1e300]])
    pairs = rng.choice(values, size=(40000, 2))
    assert all(python_hypot(x, y) == math.hypot(x, y) for x, y in pairs.tolist())


@pytest.mark.parametrize("case", range(8))
def test_local_search_ends_in_a_two_opt_optimum(case):
    rng = np.random.default_rng(300 + case)
    pts = _points(case, rng)[:tour.N_NEIGHBOURS + 1]  # every node in every neighbour list
    start = rng.uniform(0, 50, size=2)
    search = tour._LocalSearch(pts, start)
    order = rng.permutation(len(pts))
    better = search.improve(order)
    assert sorted(better.tolist()) == list(range(len(pts)))
    length = tour.path_length_m(pts, start, better)
    assert length <= tour.path_length_m(pts, start, order) + 1e-9
    nodes = np.vstack([start[None, :], pts[better]])
    n = len(nodes)
    for i, j in itertools.combinations(range(n - 1), 2):  # reverse nodes[i + 1..j]: the start stays, the end is free
        if j == i + 1:
            continue
        tail = math.dist(nodes[j], nodes[j + 1]) if j + 1 < n else 0.0
        new_tail = math.dist(nodes[i + 1], nodes[j + 1]) if j + 1 < n else 0.0
        gain = math.dist(nodes[i], nodes[i + 1]) + tail - math.dist(nodes[i], nodes[j]) - new_tail
        assert gain < 1e-6, (i, j, gain)
    kicked = search.kick(better, np.random.default_rng(case))
    assert tour.path_length_m(pts, start, kicked) <= length + 1e-9


@pytest.mark.parametrize("case", range(40))
def test_darp_gap_is_the_distance_transforms_difference(case):
    rng = np.random.default_rng(400 + case)
    n_rows, n_cols = (int(v) for v in rng.integers(2, 40, size=2))
    n_cells = n_rows * n_cols
    assignment = rng.integers(0, 3, size=n_cells)
    polygon = case % 2 == 1
    free = np.ones(n_cells, bool)
    link = np.ones((n_rows, n_cols - 1), bool), np.ones((n_rows - 1, n_cols), bool)
    restricted = np.zeros(n_cells)
    if polygon:  # a few restricted cells anchor their components too
        restricted[rng.choice(n_cells, size=3, replace=False)] = 1.0
    start = rng.choice(n_cells, size=3, replace=False)
    assignment[start] = [0, 1, 2]
    log_eval = (assignment[None, :] != np.arange(3)[:, None]).astype(float)  # argmin: the assignment
    got_assignment, _, component, n_components, anchored = darp_kernels.darp_regions(
        log_eval, start, free, *link, restricted, n_cols, polygon)
    assert np.array_equal(got_assignment, assignment)
    own = assignment == 0
    if not n_components[0] > 1:
        pytest.skip("region 0 connected")
    home = own & anchored[component] if polygon else component == component[start[0]]
    stray = own & ~home
    expected = (distance_transform_edt(~home.reshape(n_rows, n_cols))
                - distance_transform_edt(~stray.reshape(n_rows, n_cols))).ravel()
    got = darp_kernels.darp_gap(assignment, component, anchored, start, 0, n_cols, polygon)
    assert np.array_equal(got, expected)


def _same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal up to renaming of the labels."""
    pairs = set(zip(a.tolist(), b.tolist()))
    return len(pairs) == len(set(a.tolist())) == len(set(b.tolist()))


@pytest.mark.parametrize("case", range(30))
def test_darp_regions_are_the_argmin_and_connected_components(case):
    rng = np.random.default_rng(500 + case)
    n_rows, n_cols = (int(v) for v in rng.integers(1, 25, size=2))
    n_robots = int(rng.integers(1, 5))
    log_eval = rng.integers(0, 4, size=(n_robots, n_rows * n_cols)).astype(float)  # ties: first minimum
    free = rng.random((n_rows, n_cols)) > (0.2 if case % 2 else 0.0)
    linkable = (free[:, :-1] & free[:, 1:], free[:-1, :] & free[1:, :])
    start = rng.choice(n_rows * n_cols, size=min(n_robots, n_rows * n_cols), replace=False)
    if len(start) < n_robots:
        pytest.skip("grid smaller than the fleet")
    assignment, counts, got, n_components, anchored = darp_kernels.darp_regions(
        log_eval, start, free.ravel(), *linkable, np.zeros(n_rows * n_cols), n_cols, bool(case % 2))
    expected_assignment = np.argmin(log_eval, axis=0)
    expected_assignment[start] = np.arange(n_robots)
    expected_assignment[~free.ravel()] = -1
    assert np.array_equal(assignment, expected_assignment)
    assert np.array_equal(counts, np.bincount(assignment[free.ravel()], minlength=n_robots))
    grid = np.arange(n_rows * n_cols).reshape(n_rows, n_cols)
    u = np.concatenate([grid[:, :-1].ravel(), grid[:-1, :].ravel()])
    v = np.concatenate([grid[:, 1:].ravel(), grid[1:, :].ravel()])
    flat, ok = assignment, np.concatenate([linkable[0].ravel(), linkable[1].ravel()])
    keep = ok & (flat[u] == flat[v])
    graph = coo_matrix((np.ones(keep.sum()), (u[keep], v[keep])), shape=(flat.size, flat.size))
    expected = connected_components(graph, directed=False)[1]
    assert got.min() == 0 and got.max() == expected.max()
    assert _same_partition(got, expected)
    owners = {int(c): int(a) for c, a in zip(got, assignment) if a >= 0}
    per_robot = np.bincount(list(owners.values()), minlength=n_robots)
    if case % 2 == 0:
        assert np.array_equal(n_components, per_robot)
    else:  # polygon: home counts once, components anchored by a start do not count as stray
        stray = [a for c, a in owners.items() if not anchored[c]]
        assert np.array_equal(n_components, 1 + np.bincount(stray, minlength=n_robots).astype(np.int64))


def test_boundary_edge_lookup_matches_searchsorted():
    rng = np.random.default_rng(7)
    vertices = [(0.0, 0.0), (400.0, 0.0), (400.0, 800.0), (130.0, 800.0), (0.0, 300.0)]
    boundary = partition._ConvexBoundary(vertices)
    probes = list(rng.uniform(-boundary.perimeter, 2 * boundary.perimeter, 200)) + boundary.s_vertex
    for s in probes:
        wrapped = s % boundary.perimeter
        k = int(np.searchsorted(boundary.s_vertex, wrapped, side="right")) - 1
        assert boundary._edge_at(s) == (k, min(wrapped - boundary.s_vertex[k], boundary.edge_len[k]))


@pytest.mark.parametrize("case", range(20))
def test_euler_circuit_nodes_are_networkx_circuit(case):
    rng = np.random.default_rng(600 + case)
    n = int(rng.integers(3, 30))
    edges = []
    for m in range(int(rng.integers(1, 6))):  # closed walks, the first through every node: even
        walk = rng.choice(n, size=n if m == 0 else int(rng.integers(3, n + 1)), replace=False).tolist()
        edges += list(zip(walk, walk[1:] + walk[:1]))  # degrees, connected
    edges += [edges[0], edges[0][::-1]]  # parallel edges too
    assert tour._euler_circuit_nodes(edges) == tour_reference.euler_circuit_nodes(edges)


@pytest.mark.parametrize("case", range(60))
def test_searchsorted_right_is_numpys(case):
    """The kernels' binary search against numpy's on sorted arrays with repeated entries, keys
    on, between and beyond the entries, signed zeros, infinities and NaN."""
    from simulation.kernels.numeric import searchsorted_right

    rng = np.random.default_rng(900 + case)
    a = np.sort(rng.integers(-3, 4, size=int(rng.integers(1, 12))).astype(float) * rng.choice([1.0, 0.5, 1e-300]))
    if case % 4 == 0:
        a[a == 0.0] = -0.0
    keys = np.concatenate([a, a + 0.25, a - 0.25, [0.0, -0.0, np.inf, -np.inf, np.nan], rng.uniform(-4, 4, 20)])
    for x in keys:
        assert searchsorted_right(a, float(x)) == np.searchsorted(a, x, side="right")
