"""Spanning Tree Coverage (STC) of one region of DARP cells.

Reference: Gabriely & Rimon 2001, "Spanning-tree based coverage of continuous areas by a mobile
robot" (Ann. Math. Artif. Intell.); used per region by Kapoutsis et al. 2017 (DARP). A DARP
cell is 2x2 sub-cells. A spanning tree over the region's cells is circumnavigated, which gives a
closed loop through every sub-cell exactly once, each step moving to a 4-adjacent sub-cell.

Construction of the circumnavigation (equivalent to walking around the tree with the tree on
one side): every cell starts as the 4-cycle of its own sub-cells; each tree edge merges the two
cycles of its cells by a 2-swap (drop the facing sides of both cells, join the sub-cells across
the edge). A tree merges m cycles into one, so the result is a Hamiltonian cycle of the
4m sub-cells.

Coordinates: a cell is (row, col) with row along y and col along x; its sub-cells are
(2 row + a, 2 col + b), a, b in {0, 1}.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import minimum_spanning_tree

# Tree edges weigh 1 along the region's long axis, kernels.darp.CROSS_AXIS_WEIGHT across it;
# the seeded jitter only breaks ties.
_JITTER = 0.01


def spanning_tree_edges(cells_rc: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Minimum spanning tree over 4-adjacent cells, edges along the region's long axis preferred.

    ``cells_rc`` is an (m, 2) int array of distinct (row, col) cells forming one 4-connected
    region. Returns an (m - 1, 2) array of indices into ``cells_rc``, one row per tree edge.
    Edge weight 1 along the longer side of the region's bounding box, 2 across it, plus a
    uniform jitter in [0, 0.01) drawn from ``rng``. O(m log m) (Kruskal, compiled).

    >>> spanning_tree_edges(np.array([[0, 0], [0, 1]]), np.random.default_rng(0)).tolist()
    [[0, 1]]
    """
    from simulation.kernels.darp import kruskal_tree, stc_tree_candidates  # numba: loaded only when planning
    cells_rc = np.ascontiguousarray(cells_rc, dtype=np.int64)  # one layout: the kernels compile once
    m = len(cells_rc)
    if m == 0:
        raise ValueError("a region needs at least one cell")
    u, v, w, distinct = stc_tree_candidates(cells_rc)
    if not distinct:
        raise ValueError("cells must be distinct")
    if m == 1:
        return np.empty((0, 2), dtype=np.int64)
    w = w + _JITTER * rng.random(len(w))
    chosen, tied = kruskal_tree(m, u, v, w, np.argsort(w))
    picked = np.flatnonzero(chosen)
    picked = picked[np.argsort(u[picked] * m + v[picked])]  # scipy's (row, col) order of the tree's edges
    tree = np.column_stack([u[picked], v[picked]]).astype(np.int64)
    if len(tree) != m - 1:
        raise ValueError("region cells are not 4-connected")
    if tied:  # equal weights (about 1e-10 per region): which tree scipy's sort order picks
        tree = minimum_spanning_tree(coo_matrix((w, (u, v)), shape=(m, m)).tocsr()).tocoo()
        tree = np.column_stack([tree.row, tree.col]).astype(np.int64)
    return tree


def circumnavigation_loop(cells_rc: np.ndarray, tree_edges: np.ndarray) -> np.ndarray:
    """Closed loop through all 4m sub-cells of the cells, going around the spanning tree.

    Returns a (4m, 2) int array of sub-cells (row, col) in loop order; the last sub-cell is
    4-adjacent to the first. O(m).

    >>> circumnavigation_loop(np.array([[0, 0]]), np.empty((0, 2), int)).tolist()
    [[0, 0], [0, 1], [1, 1], [1, 0]]
    """
    cells_rc = np.ascontiguousarray(cells_rc, dtype=np.int64)  # one layout: the kernels compile once
    m = len(cells_rc)
    tree_edges = np.asarray(tree_edges, dtype=np.int64).reshape(-1, 2)
    if len(tree_edges) != m - 1:
        raise ValueError(f"a spanning tree of {m} cells has {m - 1} edges, got {len(tree_edges)}")
    from simulation.kernels.darp import stc_moves, stc_walk  # numba: loaded only when planning
    # Sub-cell ids: 4 * cell + corner, corners 0=(0,0) 1=(0,1) 2=(1,1) 3=(1,0) counter-clockwise;
    # side s of a cell joins corners s and s + 1 (mod 4). Each tree edge drops the two facing
    # sides of its cells and links their corners across (stc_moves).
    moves, adjacent = stc_moves(cells_rc, tree_edges)
    if not adjacent:
        raise ValueError("tree edge joins cells that are not 4-adjacent")
    # Which way the loop runs is sub-cell 0's first neighbour in the iteration order of the set
    # of sides and links below, which CPython's hash table fixes: the set is built by the same
    # insertions and removals, in the same order, as always (the kernel does the rest).
    corners = np.arange(4 * m)
    sides = set(zip(corners.tolist(), (corners - corners % 4 + (corners + 1) % 4).tolist()))  # cell by cell
    edges = set(sides)  # a copy: re-hashed into a table sized for it
    discard, add = edges.discard, edges.add
    p1, q1, p2, q2, p3, q3, p4, q4 = moves.T.tolist()
    for drop_a, drop_b, link_a, link_b in zip(zip(p1, q1), zip(p2, q2), zip(p3, q3), zip(p4, q4)):
        discard(drop_a)
        discard(drop_b)
        add(link_a)
        add(link_b)
    first = next((q if p == 0 else p for p, q in edges if p == 0 or q == 0), -1)
    loop = stc_walk(cells_rc, moves, first)
    if len(loop) != 4 * m:
        raise ValueError("tree edges do not form a spanning tree of the cells")
    return loop


def rotate_to_nearest(loop_rc: np.ndarray, subcell_size_m: tuple[float, float],
                      start_xy: tuple[float, float]) -> np.ndarray:
    """Rotate a closed sub-cell loop so it begins at the sub-cell whose centre is nearest to
    ``start_xy``. ``subcell_size_m`` is (width along x, height along y). O(len(loop))."""
    from simulation.kernels.darp import nearest_subcell  # numba: loaded only when planning
    loop_rc = np.asarray(loop_rc)
    first = nearest_subcell(loop_rc, float(subcell_size_m[0]), float(subcell_size_m[1]),
                            float(start_xy[0]), float(start_xy[1]))
    return np.roll(loop_rc, -first, axis=0)


def subcell_centres_xy(subcells_rc: np.ndarray, subcell_size_m: tuple[float, float]) -> np.ndarray:
    """(k, 2) array of sub-cell centres (x_m, y_m) for (row, col) sub-cells on a grid anchored at
    the origin."""
    width_m, height_m = subcell_size_m
    subcells_rc = np.asarray(subcells_rc, dtype=float)
    return np.column_stack([(subcells_rc[:, 1] + 0.5) * width_m, (subcells_rc[:, 0] + 0.5) * height_m])


def compress_collinear(path_rc: np.ndarray) -> np.ndarray:
    """Drop the interior points of straight runs of a grid path, keeping run endpoints.

    A straight segment between the run's endpoints passes through every dropped sub-cell centre,
    so the swept coverage of the path is unchanged. Steps are compared exactly (integer
    sub-cells), so no tolerance is involved. O(k).

    >>> compress_collinear(np.array([[0, 0], [0, 1], [0, 2], [1, 2]])).tolist()
    [[0, 0], [0, 2], [1, 2]]
    """
    from simulation.kernels.darp import turn_mask  # numba: loaded only when planning
    path_rc = np.asarray(path_rc)
    if len(path_rc) < 3:
        return path_rc.copy()
    return path_rc[turn_mask(path_rc)]


def stc_path(cells_rc: np.ndarray, subcell_size_m: tuple[float, float], start_xy: tuple[float, float],
             rng: np.random.Generator) -> np.ndarray:
    """STC coverage loop of one region as sub-cell (row, col) indices, uncompressed.

    Builds the spanning tree (:func:`spanning_tree_edges`), circumnavigates it
    (:func:`circumnavigation_loop`) and starts at the sub-cell nearest ``start_xy``. The loop is
    returned open (the closing step back to the first sub-cell is not repeated): coverage is
    complete without it. O(m log m) for m cells.
    """
    tree = spanning_tree_edges(cells_rc, rng)
    loop = circumnavigation_loop(cells_rc, tree)
    return rotate_to_nearest(loop, subcell_size_m, start_xy)
