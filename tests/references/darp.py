"""Reference of simulation.kernels.darp (DARP's iteration and regions, the spanning-tree coverage's
tree and loop) and of the region geometry and components built on them: the readable statement
of the algorithm, with numpy, scipy and shapely, which the kernels must equal bit for bit."""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
from shapely import box, union_all

from simulation.kernels.darp import CROSS_AXIS_WEIGHT, darp_gap, darp_regions
from simulation.planners import darp
from tests.references import libm


def darp_iterate(log_eval, allowed, start_flat, free, link_h, link_v, restricted, n_cols, polygon, targets,
                       max_iter, relax_every, max_threshold, balance_gain, cc, rl, rng):
    """DARP's iteration (``simulation.planners.darp.darp_partition``): analyse the regions the
    evaluations make; keep the best connected assignment; relax the threshold every
    ``relax_every`` iterations; else scale each robot's evaluations by its count error (a gain
    halved on a sign change), pull split robots' evaluations towards their anchored component
    and add the random jitter. Returns ``(converged, iteration, threshold, assignment)``; the
    evaluations ``log_eval`` are updated in place and ``rng`` advanced as the kernel does."""
    n_robots = len(start_flat)
    threshold = 1.0
    best_imbalance, best_assignment = np.inf, None
    gain = np.full(n_robots, balance_gain)
    previous_error = np.zeros(n_robots)
    for iteration in range(max_iter + 1):
        assignment, counts, component, n_components, anchored = darp_regions(
            log_eval, start_flat, free, link_h, link_v, restricted, n_cols, polygon)
        imbalance = float(np.max(np.abs(counts - targets)))
        if np.all(n_components == 1) and imbalance < best_imbalance:
            best_imbalance, best_assignment = imbalance, assignment
        if iteration > 0 and iteration % relax_every == 0:
            if threshold + 1.0 > max_threshold:
                break
            threshold += 1.0
        if best_imbalance <= threshold:
            return True, iteration, threshold, best_assignment
        if iteration == max_iter:
            break
        error = (counts - targets) / targets
        gain = np.where(error * previous_error < 0, 0.5 * gain, np.minimum(1.2 * gain, balance_gain))
        previous_error = error
        log_eval += libm.log1p(gain * error)[:, None]
        split = np.flatnonzero(n_components > 1)
        if len(split):
            gap = np.array([darp_gap(assignment, component, anchored, start_flat, robot, n_cols, polygon)
                            for robot in split])
            low = gap.min(axis=1)
            span = gap.max(axis=1) - low
            keep = span > 0
            log_eval[split[keep]] += libm.log1p(cc * (2.0 * (gap[keep] - low[keep, None]) / span[keep, None] - 1.0))
        log_eval += libm.log1p(rng.uniform(-rl, rl, size=log_eval.shape))
        log_eval -= log_eval[allowed].max()
    return False, iteration, threshold, None


def spanning_tree_edges(cells_rc, rng):
    """``stc.spanning_tree_edges``: scipy's minimum spanning tree of the cells' 4-neighbour graph,
    weights 1 along the long axis, ``CROSS_AXIS_WEIGHT`` across it, plus the seeded jitter."""
    m = len(cells_rc)
    lo = cells_rc.min(axis=0)
    rows, cols = (cells_rc - lo).T
    index = np.full((rows.max() + 1, cols.max() + 1), -1, dtype=np.int64)
    index[rows, cols] = np.arange(m)
    h_u, h_v = index[:, :-1].ravel(), index[:, 1:].ravel()
    keep = (h_u >= 0) & (h_v >= 0)
    h_u, h_v = h_u[keep], h_v[keep]
    v_u, v_v = index[:-1, :].ravel(), index[1:, :].ravel()
    keep = (v_u >= 0) & (v_v >= 0)
    v_u, v_v = v_u[keep], v_v[keep]
    horizontal = index.shape[1] >= index.shape[0]
    w = np.concatenate([np.full(len(h_u), 1.0 if horizontal else CROSS_AXIS_WEIGHT),
                        np.full(len(v_u), CROSS_AXIS_WEIGHT if horizontal else 1.0)])
    w = w + 0.01 * rng.random(len(w))
    graph = coo_matrix((w, (np.concatenate([h_u, v_u]), np.concatenate([h_v, v_v]))), shape=(m, m)).tocsr()
    assert connected_components(graph, directed=False)[0] == 1
    tree = minimum_spanning_tree(graph).tocoo()
    return np.column_stack([tree.row, tree.col]).astype(np.int64)



def circumnavigation_loop(cells_rc, tree_edges):
    """``stc.circumnavigation_loop``: the boundary of the cells' half-cell corners with every tree
    edge's two facing sides replaced by joins, walked from corner 0 as a set of edges."""
    m = len(cells_rc)
    side_corners = {"bottom": (0, 1), "right": (1, 2), "top": (2, 3), "left": (3, 0)}
    present = {(4 * c + a, 4 * c + b) for c in range(m) for a, b in side_corners.values()}
    edges = set(present)
    for a, b in tree_edges:
        dr, dc = cells_rc[b] - cells_rc[a]
        if dr < 0 or dc < 0:
            a, b, dr, dc = b, a, -dr, -dc
        if dc == 1:
            ra, rb = side_corners["right"], side_corners["left"]
            joins = ((4 * a + 1, 4 * b + 0), (4 * a + 2, 4 * b + 3))
        else:
            ra, rb = side_corners["top"], side_corners["bottom"]
            joins = ((4 * a + 3, 4 * b + 0), (4 * a + 2, 4 * b + 1))
        edges.discard((4 * a + ra[0], 4 * a + ra[1]))
        edges.discard((4 * b + rb[0], 4 * b + rb[1]))
        edges.update(joins)
    neighbours = [[] for _ in range(4 * m)]
    for p, q in edges:
        neighbours[p].append(q)
        neighbours[q].append(p)
    loop, previous, current = [0], -1, 0
    for _ in range(4 * m - 1):
        nxt = neighbours[current][0] if neighbours[current][0] != previous else neighbours[current][1]
        previous, current = current, nxt
        loop.append(current)
    ids = np.asarray(loop, dtype=np.int64)
    corner_offsets = np.array([[0, 0], [0, 1], [1, 1], [1, 0]], dtype=np.int64)
    return 2 * cells_rc[ids // 4] + corner_offsets[ids % 4]


def region_geometry(grid, cells_rc, world):
    """``darp._region_geometry``: the union of the row runs' boxes, clipped to the free area."""
    boxes = []
    for row in np.unique(cells_rc[:, 0]):
        cols = np.sort(cells_rc[cells_rc[:, 0] == row, 1])
        breaks = np.flatnonzero(np.diff(cols) != 1)
        for lo, hi in zip(np.r_[cols[0], cols[breaks + 1]], np.r_[cols[breaks], cols[-1]]):
            boxes.append(box(lo * grid.cell_width_m, row * grid.cell_height_m,
                             (hi + 1) * grid.cell_width_m, (row + 1) * grid.cell_height_m))
    area = box(0.0, 0.0, world.width_m, world.height_m) if world.is_rectangle else darp.free_area(world)
    return union_all(boxes).intersection(area)


def components(cells_rc):
    """``darp._components``: scipy's connected-component labels over the 4-neighbour graph."""
    index = {tuple(c): k for k, c in enumerate(cells_rc.tolist())}
    u, v = [], []
    for k, (r, c) in enumerate(cells_rc.tolist()):
        for nb in ((r + 1, c), (r, c + 1)):
            if nb in index:
                u.append(k)
                v.append(index[nb])
    graph = coo_matrix((np.ones(len(u)), (u, v)), shape=(len(cells_rc), len(cells_rc)))
    n, label = connected_components(graph, directed=False)
    return [cells_rc[label == k] for k in range(n)]
