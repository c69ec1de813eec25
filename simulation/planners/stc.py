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

import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import minimum_spanning_tree

# Weight of a tree edge across the preferred axis relative to one along it: Kruskal then takes
# every edge along the long axis before any across it, which gives long straight lanes (few
# turns for the executor); the seeded jitter only breaks ties.
_CROSS_AXIS_WEIGHT = 2.0
_JITTER = 0.01


def spanning_tree_edges(cells_rc: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Minimum spanning tree over 4-adjacent cells, edges along the region's long axis preferred.

    ``cells_rc`` is an (m, 2) int array of distinct (row, col) cells forming one 4-connected
    region. Returns an (m - 1, 2) array of indices into ``cells_rc``, one row per tree edge.
    Edge weight 1 along the longer side of the region's bounding box, 2 across it, plus a
    uniform jitter in [0, 0.01) drawn from ``rng``. O(m log m) (scipy's Kruskal).

    >>> spanning_tree_edges(np.array([[0, 0], [0, 1]]), np.random.default_rng(0)).tolist()
    [[0, 1]]
    """
    cells_rc = np.asarray(cells_rc, dtype=np.int64)
    m = len(cells_rc)
    if m == 0:
        raise ValueError("a region needs at least one cell")
    lo = cells_rc.min(axis=0)
    rows, cols = (cells_rc - lo).T
    n_rows, n_cols = rows.max() + 1, cols.max() + 1
    index = np.full((n_rows, n_cols), -1, dtype=np.int64)
    index[rows, cols] = np.arange(m)
    if np.count_nonzero(index >= 0) != m:
        raise ValueError("cells must be distinct")
    if m == 1:
        return np.empty((0, 2), dtype=np.int64)
    # Horizontal (along x) and vertical (along y) neighbour pairs inside the region.
    h_u, h_v = index[:, :-1].ravel(), index[:, 1:].ravel()
    keep = (h_u >= 0) & (h_v >= 0)
    h_u, h_v = h_u[keep], h_v[keep]
    v_u, v_v = index[:-1, :].ravel(), index[1:, :].ravel()
    keep = (v_u >= 0) & (v_v >= 0)
    v_u, v_v = v_u[keep], v_v[keep]
    horizontal_preferred = n_cols >= n_rows
    h_w = 1.0 if horizontal_preferred else _CROSS_AXIS_WEIGHT
    v_w = _CROSS_AXIS_WEIGHT if horizontal_preferred else 1.0
    u = np.concatenate([h_u, v_u])
    v = np.concatenate([h_v, v_v])
    w = np.concatenate([np.full(len(h_u), h_w), np.full(len(v_u), v_w)])
    w = w + _JITTER * rng.random(len(w))
    from simulation.kernels.darp import kruskal_tree  # numba: loaded only when planning
    tree, tied = kruskal_tree(m, u, v, w)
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
    cells_rc = np.asarray(cells_rc, dtype=np.int64)
    m = len(cells_rc)
    tree_edges = np.asarray(tree_edges, dtype=np.int64).reshape(-1, 2)
    if len(tree_edges) != m - 1:
        raise ValueError(f"a spanning tree of {m} cells has {m - 1} edges, got {len(tree_edges)}")
    from simulation.kernels.darp import walk_cycle  # numba: loaded only when planning
    # Sub-cell ids: 4 * cell + corner, corners 0=(0,0) 1=(0,1) 2=(1,1) 3=(1,0) counter-clockwise.
    # Sides of a cell as corner pairs: bottom (0,1), right (1,2), top (2,3), left (3,0).
    a, b = tree_edges.T
    step = cells_rc[b] - cells_rc[a]
    if np.any(np.abs(step).sum(axis=1) != 1):
        raise ValueError("tree edge joins cells that are not 4-adjacent")
    flip = (step < 0).any(axis=1)  # orient every edge from the lower-left cell to its neighbour
    a, b = np.where(flip, b, a), np.where(flip, a, b)
    east = np.abs(step[:, 1]) == 1
    # b east of a: drop a's right side and b's left side, join across; b north of a: drop a's
    # top and b's bottom. Columns: the two dropped sides, the two joins, as (p, q) pairs.
    moves = np.where(east[:, None],
                     np.column_stack([4 * a + 1, 4 * a + 2, 4 * b + 3, 4 * b + 0,
                                      4 * a + 1, 4 * b + 0, 4 * a + 2, 4 * b + 3]),
                     np.column_stack([4 * a + 2, 4 * a + 3, 4 * b + 0, 4 * b + 1,
                                      4 * a + 3, 4 * b + 0, 4 * a + 2, 4 * b + 1])).tolist()
    # The walk's direction is node 0's first neighbour in the iteration order of this set of
    # sides, which CPython's hash table fixes: the set is built as it always was.
    side_corners = ((0, 1), (1, 2), (2, 3), (3, 0))
    present = {(4 * c + p, 4 * c + q) for c in range(m) for p, q in side_corners}
    edges = set(present)
    for p1, q1, p2, q2, p3, q3, p4, q4 in moves:
        edges.discard((p1, q1))
        edges.discard((p2, q2))
        edges.update(((p3, q3), (p4, q4)))
    ids = walk_cycle(4 * m, np.fromiter(itertools.chain.from_iterable(edges), np.int64, 2 * len(edges)).reshape(-1, 2))
    if len(ids) != 4 * m or len(np.unique(ids)) != 4 * m:
        raise ValueError("tree edges do not form a spanning tree of the cells")
    corner_offsets = np.array([[0, 0], [0, 1], [1, 1], [1, 0]], dtype=np.int64)
    return 2 * cells_rc[ids // 4] + corner_offsets[ids % 4]


def rotate_to_nearest(loop_rc: np.ndarray, subcell_size_m: tuple[float, float],
                      start_xy: tuple[float, float]) -> np.ndarray:
    """Rotate a closed sub-cell loop so it begins at the sub-cell whose centre is nearest to
    ``start_xy``. ``subcell_size_m`` is (width along x, height along y). O(len(loop))."""
    centres = subcell_centres_xy(loop_rc, subcell_size_m)
    first = int(np.argmin(np.hypot(centres[:, 0] - start_xy[0], centres[:, 1] - start_xy[1])))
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
    path_rc = np.asarray(path_rc)
    if len(path_rc) < 3:
        return path_rc.copy()
    steps = np.diff(path_rc, axis=0)
    turns = np.any(steps[1:] != steps[:-1], axis=1)
    keep = np.concatenate([[True], turns, [True]])
    return path_rc[keep]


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
