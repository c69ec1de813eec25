"""The plain Dijkstra of the detours against scipy's, which it replaced: the same chain on random
graphs, and scipy's own answer wherever lengths tie (symmetric detours)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from simulation import avoidance
from simulation.avoidance import _plain_dijkstra_chain, _shortest_chain, _Tie, route_waypoints
from simulation.model import MapSpec, NoGoZone


def scipy_chain(n_nodes, u, v, weight, src, dst):
    """The chain as shortest_path computed it before the plain Dijkstra."""
    graph = csr_matrix((weight, (u, v)), shape=(n_nodes, n_nodes))
    dist, pred = dijkstra(graph, directed=False, indices=src, return_predecessors=True)
    if not np.isfinite(dist[dst]):
        return None
    chain, k = [], pred[dst]
    while k != src:
        chain.append(int(k))
        k = pred[k]
    return chain[::-1]


def random_graph(rng, n_nodes: int, density: float, integer_weights: bool):
    i, j = np.triu_indices(n_nodes, 1)
    keep = rng.random(len(i)) < density
    u, v = i[keep], j[keep]
    weight = rng.integers(1, 4, len(u)).astype(float) if integer_weights else rng.uniform(0.1, 100.0, len(u))
    return u, v, weight + 1e-12


@pytest.mark.parametrize("integer_weights", [False, True])
def test_chain_matches_scipy(integer_weights):
    rng = np.random.default_rng(31)
    ties = 0
    for _ in range(300):
        n_nodes = int(rng.integers(3, 15))
        u, v, weight = random_graph(rng, n_nodes, float(rng.uniform(0.15, 0.8)), integer_weights)
        for dst in range(1, n_nodes):
            assert _shortest_chain(n_nodes, u, v, weight, 0, dst) == scipy_chain(n_nodes, u, v, weight, 0, dst)
        try:
            _plain_dijkstra_chain(n_nodes, u.tolist(), v.tolist(), weight.tolist(), 0, n_nodes - 1)
        except _Tie:
            ties += 1
    assert (ties > 50) if integer_weights else (ties == 0)


def test_symmetric_detour_is_scipy_s(monkeypatch):
    """A link through the middle of a square zone: both ways round are equally long."""
    zone = NoGoZone(((250.0, 50.0), (350.0, 50.0), (350.0, 250.0), (250.0, 250.0)), ("ground",))
    world = MapSpec("z", 600.0, 300.0, (), ((0.0, 0.0), (600.0, 0.0), (600.0, 300.0), (0.0, 300.0)), (), (zone,))
    waypoints = np.array([[500.0, 150.0], [100.0, 150.0], [520.0, 149.0]])
    got = route_waypoints(world, "ground", (100.0, 150.0), waypoints, 5.0)

    def always_tie(*args):
        raise _Tie

    monkeypatch.setattr(avoidance, "_plain_dijkstra_chain", always_tie)
    avoidance._obstacles.cache_clear()
    assert got.tobytes() == route_waypoints(world, "ground", (100.0, 150.0), waypoints, 5.0).tobytes()
    with pytest.raises(_Tie):
        nodes = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, -1.0], [2.0, 0.0]])
        u, v = np.array([0, 0, 1, 2]), np.array([1, 2, 3, 3])
        _plain_dijkstra_chain(4, u.tolist(), v.tolist(), (np.hypot(*(nodes[u] - nodes[v]).T) + 1e-12).tolist(), 0, 3)
