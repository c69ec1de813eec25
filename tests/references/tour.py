"""Reference of simulation.kernels.tour (the tour's kick loop, nearest-neighbour path, Euler
circuit and Christofides' cycle): the readable statement of the algorithm, in Python, numpy and networkx,
which the kernels must equal bit for bit."""
from __future__ import annotations

import networkx as nx
import numpy as np

from simulation.planners import tour


def kick(search: tour._LocalSearch, order: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``tour._LocalSearch.kick``: ``tour.N_KICKS`` double-bridge kicks within a random span of
    ``tour.KICK_SPAN``, each followed by local search from the touched nodes, kept when shorter
    by more than ``tour._EPS``; the same draws from ``rng``."""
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


def nearest_neighbour_path(pts, start):
    """``tour._nearest_neighbour_path``: from ``start``, always to the nearest point left (the first
    of equal ones, as ``numpy.argmin``)."""
    left = np.ones(len(pts), dtype=bool)
    order = np.empty(len(pts), dtype=int)
    here = start
    for k in range(len(pts)):
        d2 = np.where(left, np.sum((pts - here) ** 2, axis=1), np.inf)
        order[k] = int(np.argmin(d2))
        left[order[k]] = False
        here = pts[order[k]]
    return order


def christofides(dist: np.ndarray) -> list[int]:
    """networkx's Christofides tour of the complete graph with weights ``dist`` (``tour.christofides_cycle``)."""
    graph = nx.Graph()
    iu, ju = np.triu_indices(len(dist), k=1)
    graph.add_weighted_edges_from(zip(iu.tolist(), ju.tolist(), dist[iu, ju].tolist()))
    return nx.approximation.christofides(graph, weight="weight")


def euler_circuit_nodes(edges: list[tuple[int, int]]) -> list[int]:
    """The nodes of networkx's Eulerian circuit of the multigraph ``edges``, in order, the first
    repeated at the end (``tour._euler_circuit_nodes``)."""
    graph = nx.MultiGraph()
    graph.add_edges_from(edges)
    circuit = list(nx.eulerian_circuit(graph))
    return [circuit[0][0]] + [v for _, v in circuit]
