"""The compiled DARP iteration, STC tree and walk, and the region geometry against the code they
replaced (kept here as the reference): same assignments, same random stream left behind, same
trees, loops and polygons, bit for bit, on random and adversarial inputs."""
from __future__ import annotations

import numpy as np
import pytest

from tests import libm
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
from shapely import box, union_all

from simulation.kernels.darp import darp_gap, darp_iterate, darp_regions, squared_distances
from simulation.model import MapSpec
from simulation.planners import darp, stc
from tests.cpu_repro import MAPS


def _reference_iterate(log_eval, allowed, start_flat, free, link_h, link_v, restricted, n_cols, polygon, targets,
                       max_iter, relax_every, max_threshold, balance_gain, cc, rl, rng):
    """The array program darp_iterate replaced (darp_partition's loop before the kernel)."""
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


def _darp_inputs(case: int):
    """A random grid (some cells blocked for some robots on odd cases), crowded or spread starts,
    random shares, and the arguments darp_partition passes the iteration."""
    rng = np.random.default_rng(900 + case)
    n_rows, n_cols = (int(v) for v in rng.integers(3, 16, size=2))
    n_cells = n_rows * n_cols
    n_robots = int(rng.integers(2, min(8, n_cells // 3) + 1))
    polygon = case % 2 == 1
    allowed = np.ones((n_robots, n_cells), bool)
    if polygon:
        allowed[:, rng.random(n_cells) < 0.15] = False  # obstacle cells
        allowed[rng.integers(n_robots), rng.random(n_cells) < 0.2] = False  # a zone one robot may not enter
    free = allowed.any(axis=0)
    if case % 3 == 0:  # crowded: starts side by side along the bottom row
        start = np.flatnonzero(free)[:n_robots]
    else:
        start = rng.choice(np.flatnonzero(free), size=n_robots, replace=False)
    for robot, cell in enumerate(start):
        allowed[robot, cell] = True
    shares = rng.uniform(0.5, 2.0, n_robots) if case % 4 == 1 else np.ones(n_robots)
    targets = shares / shares.sum() * free.sum()
    rows, cols = np.divmod(np.arange(n_cells), n_cols)
    distance = np.hypot(rows[None, :] - rows[start][:, None], cols[None, :] - cols[start][:, None])
    log_eval = libm.log(np.maximum(distance, 1e-3))
    log_eval[~allowed] = np.inf
    grid = free.reshape(n_rows, n_cols)
    links = np.ascontiguousarray(grid[:, :-1] & grid[:, 1:]), np.ascontiguousarray(grid[:-1, :] & grid[1:, :])
    restricted = (free & ~allowed.all(axis=0)).astype(float)
    max_threshold = max(2.0, 0.25 * float(targets.min()))
    relax_every = int(rng.integers(5, 50))
    max_iter = int(rng.integers(0, 400))
    return (log_eval, allowed, start, free, *links, restricted, n_cols, polygon, targets, max_iter, relax_every,
            max_threshold, 0.02, 0.01, 1e-4), int(rng.integers(1 << 30))


@pytest.mark.parametrize("case", range(60))
def test_darp_iterate_is_the_array_program(case):
    args, seed = _darp_inputs(case)
    rng_a, rng_b = np.random.default_rng(seed), np.random.default_rng(seed)
    log_a, log_b = args[0].copy(), args[0].copy()
    converged, iteration, threshold, assignment = darp_iterate(log_a, *args[1:], rng_a)
    ref = _reference_iterate(log_b, *args[1:], rng_b)
    assert (converged, iteration, threshold) == ref[:3]
    if converged:
        assert np.array_equal(assignment, ref[3])
    assert rng_a.bit_generator.state == rng_b.bit_generator.state  # the STC draws that follow agree
    assert np.array_equal(log_a, log_b)  # every evaluation, to the bit


def _random_blob(rng: np.random.Generator, n_cells: int, size: int) -> np.ndarray:
    cells = {(size // 2, size // 2)}
    while len(cells) < n_cells:
        r, c = list(cells)[rng.integers(len(cells))]
        dr, dc = [(0, 1), (1, 0), (0, -1), (-1, 0)][rng.integers(4)]
        if 0 <= r + dr < size and 0 <= c + dc < size:
            cells.add((r + dr, c + dc))
    return np.array(sorted(cells))


def _reference_tree(cells_rc, rng):
    """spanning_tree_edges before the kernel: scipy's Kruskal."""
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
    w = np.concatenate([np.full(len(h_u), 1.0 if horizontal else 2.0), np.full(len(v_u), 2.0 if horizontal else 1.0)])
    w = w + 0.01 * rng.random(len(w))
    graph = coo_matrix((w, (np.concatenate([h_u, v_u]), np.concatenate([h_v, v_v]))), shape=(m, m)).tocsr()
    assert connected_components(graph, directed=False)[0] == 1
    tree = minimum_spanning_tree(graph).tocoo()
    return np.column_stack([tree.row, tree.col]).astype(np.int64)


def _reference_loop(cells_rc, tree_edges):
    """circumnavigation_loop before the kernel."""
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


@pytest.mark.parametrize("case", range(40))
def test_stc_tree_and_loop_are_scipys_and_the_set_walks(case):
    rng = np.random.default_rng(700 + case)
    size = int(rng.integers(2, 30))
    cells = _random_blob(rng, int(rng.integers(1, size * size // 2 + 2)), size)
    if case % 2:  # any cell order, not only row-major
        cells = cells[rng.permutation(len(cells))]
    seed = int(rng.integers(1 << 30))
    tree = stc.spanning_tree_edges(cells, np.random.default_rng(seed))
    assert tree.dtype == np.int64
    if len(cells) > 1:
        assert np.array_equal(tree, _reference_tree(cells, np.random.default_rng(seed)))
    assert np.array_equal(stc.circumnavigation_loop(cells, tree), _reference_loop(cells, tree))
    other = _reference_tree(cells, np.random.default_rng(seed + 1)) if len(cells) > 1 else tree  # any tree
    assert np.array_equal(stc.circumnavigation_loop(cells, other), _reference_loop(cells, other))


class _TiedRng:
    """A generator whose jitter is all zeros: every weight of a class ties."""

    def random(self, n):
        return np.zeros(n)


@pytest.mark.parametrize("shape", [(3, 4), (5, 5), (2, 9), (6, 3)])
def test_tied_weights_take_scipys_tree(shape):
    cells = np.argwhere(np.ones(shape, bool))
    assert np.array_equal(stc.spanning_tree_edges(cells, _TiedRng()), _reference_tree(cells, _TiedRng()))


def test_invalid_trees_raise():
    cells = np.argwhere(np.ones((2, 3), bool))  # 0 1 2 / 3 4 5
    for tree in ([[0, 1], [1, 4], [4, 3], [3, 0], [1, 2]],  # a cycle, cell 5 left out
                 [[0, 1], [0, 1], [1, 2], [2, 5], [5, 4]],  # an edge twice, cell 3 left out
                 [[0, 1], [1, 2], [2, 5], [5, 4], [4, 0]]):  # cells 4 and 0 not adjacent
        with pytest.raises(ValueError):
            stc.circumnavigation_loop(cells, np.array(tree))


def _reference_geometry(grid, cells_rc, world):
    """_region_geometry before the vectorised boxes."""
    boxes = []
    for row in np.unique(cells_rc[:, 0]):
        cols = np.sort(cells_rc[cells_rc[:, 0] == row, 1])
        breaks = np.flatnonzero(np.diff(cols) != 1)
        for lo, hi in zip(np.r_[cols[0], cols[breaks + 1]], np.r_[cols[breaks], cols[-1]]):
            boxes.append(box(lo * grid.cell_width_m, row * grid.cell_height_m,
                             (hi + 1) * grid.cell_width_m, (row + 1) * grid.cell_height_m))
    area = box(0.0, 0.0, world.width_m, world.height_m) if world.is_rectangle else darp.free_area(world)
    return union_all(boxes).intersection(area)


@pytest.mark.parametrize("case", range(30))
def test_region_geometry_is_the_union_of_row_runs(case):
    rng = np.random.default_rng(800 + case)
    world = MAPS[case % 2] if case % 3 else MapSpec("odd", 333.0, 517.0)
    n_rows, n_cols = (int(v) for v in rng.integers(1, 20, size=2))
    grid = darp.DarpGrid(n_rows, n_cols, world.width_m / n_cols, world.height_m / n_rows)
    mask = rng.random((grid.n_rows, grid.n_cols)) < rng.uniform(0.05, 1.0)
    mask.flat[rng.integers(mask.size)] = True
    cells = np.argwhere(mask)
    if case % 2:
        cells = cells[rng.permutation(len(cells))]
    got = darp._region_geometry(grid, cells, world)
    assert shapely.to_wkb(got) == shapely.to_wkb(_reference_geometry(grid, cells, world))


@pytest.mark.parametrize("shape", [(3, 4), (7, 9), (15, 18), (24, 12), (40, 33)])
def test_allowed_cells_are_the_measured_shares(shape):
    world = MAPS[1]
    grid = darp.DarpGrid(*shape, world.width_m / shape[1], world.height_m / shape[0])
    boxes = darp.cell_boxes(grid)
    for kind in ("aerial", "ground"):
        share = shapely.area(shapely.intersection(darp.coverable_area(world, kind), boxes))
        expected = share >= darp.MIN_CELL_SHARE * grid.cell_width_m * grid.cell_height_m
        assert np.array_equal(darp._allowed_for_kind(grid, world, kind), expected)


def _reference_components(cells_rc):
    """darp._components before the kernel: scipy's labels over a sparse adjacency graph."""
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


@pytest.mark.parametrize("case", range(30))
def test_components_are_scipys_in_its_order(case):
    rng = np.random.default_rng(600 + case)
    mask = rng.random(tuple(int(v) for v in rng.integers(1, 25, size=2))) < rng.uniform(0.1, 0.7)
    mask.flat[rng.integers(mask.size)] = True
    cells = np.argwhere(mask) + rng.integers(0, 5, size=2)
    if case % 2:
        cells = cells[rng.permutation(len(cells))]
    got, expected = darp._components(cells), _reference_components(cells)
    assert len(got) == len(expected) and all(np.array_equal(a, b) for a, b in zip(got, expected))


@pytest.mark.parametrize("case", range(20))
def test_rotation_and_compression_are_the_array_versions(case):
    rng = np.random.default_rng(500 + case)
    path = rng.integers(0, 6, size=(int(rng.integers(1, 80)), 2))  # repeats, ties, zero steps
    if case % 3 == 0:
        path = np.cumsum(rng.integers(-1, 2, size=(len(path), 2)), axis=0)
    size = (float(rng.uniform(1, 40)), float(rng.uniform(1, 40)))
    start = (float(rng.integers(0, 6)) * size[0], float(rng.integers(0, 6)) * size[1])  # on cell corners: ties
    centres = np.asarray(path, float)
    first = int(np.argmin(np.hypot((centres[:, 1] + 0.5) * size[0] - start[0], (centres[:, 0] + 0.5) * size[1] - start[1])))
    assert np.array_equal(stc.rotate_to_nearest(path, size, start), np.roll(path, -first, axis=0))
    if len(path) >= 3:
        steps = np.diff(path, axis=0)
        keep = np.concatenate([[True], np.any(steps[1:] != steps[:-1], axis=1), [True]])
        expected = path[keep]
    else:
        expected = path
    got = stc.compress_collinear(path)
    assert got.dtype == expected.dtype and np.array_equal(got, expected)


@pytest.mark.parametrize("case", range(40))
def test_squared_distances_are_the_brute_force_minimum(case):
    rng = np.random.default_rng(300 + case)
    n_rows, n_cols = (int(v) for v in rng.integers(1, 30, size=2))
    mask = rng.random(n_rows * n_cols) < [0.003, 0.03, 0.3, 0.97][case % 4]  # empty columns and rows, dense
    mask[rng.integers(mask.size)] = True
    rows, cols = np.divmod(np.arange(mask.size), n_cols)
    expected = ((rows[:, None] - rows[mask]) ** 2 + (cols[:, None] - cols[mask]) ** 2).min(axis=1)
    assert np.array_equal(squared_distances(mask, n_cols), expected)
