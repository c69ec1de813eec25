"""Reference of simulation.kernels.matching (Edmonds' blossom matching with networkx's choices, and
the exact subset programme for few odd nodes): the readable statement of the algorithm, which the
kernels must equal: networkx's own matching, and the subset programme as numpy array code."""
from __future__ import annotations

import networkx as nx
import numpy as np

from simulation.planners import tour


def min_weight_matching(dist: np.ndarray, odd: list[int]) -> set[frozenset]:
    """networkx's min_weight_matching of the odd nodes ``odd`` under ``dist``, as christofides calls
    it: the matching ``tour._networkx_min_matching`` (the blossom kernel) must return."""
    graph = nx.Graph()
    graph.add_weighted_edges_from((u, v, float(dist[u, v])) for a, u in enumerate(odd) for v in odd[a + 1:])
    return {frozenset(e) for e in nx.min_weight_matching(graph, weight="weight")}


def max_weight_matching(weight: np.ndarray) -> set[frozenset]:
    """networkx's max_weight_matching(maxcardinality=True) of the complete graph on 0..k-1 with
    ``weight`` (edges (u, v), u < v, in row order): the pairs ``matching.max_weight_matching``
    must return."""
    k = len(weight)
    graph = nx.Graph()
    graph.add_weighted_edges_from((u, v, float(weight[u, v])) for u in range(k) for v in range(u + 1, k))
    return {frozenset(e) for e in nx.max_weight_matching(graph, maxcardinality=True)}


def unique_min_matching(dist, odd):
    """``tour._unique_min_matching`` as a numpy dynamic programme over node subsets (bit masks):
    the best and second-best weight of a perfect matching of subset S pair S's lowest node i
    with each j over the best and second-best of S - {i, j}; the pairs of the best matching if the
    second-best exceeds it by more than ``tour._MATCHING_GAP_M``, else None."""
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
