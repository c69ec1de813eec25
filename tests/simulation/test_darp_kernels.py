"""The compiled DARP iteration, STC tree and walk, and the region geometry against their reference
(tests/references/darp.py): same assignments, same random stream left behind, same trees, loops
and polygons, bit for bit, on random and adversarial inputs."""
from __future__ import annotations

import numpy as np
import pytest
import shapely

from simulation.kernels.darp import darp_iterate, squared_distances
from simulation.model import MapSpec
from simulation.planners import darp, stc
from tests.references import darp as reference, libm
from tests.support.cpu_repro import MAPS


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
    ref = reference.darp_iterate(log_b, *args[1:], rng_b)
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
        assert np.array_equal(tree, reference.spanning_tree_edges(cells, np.random.default_rng(seed)))
    assert np.array_equal(stc.circumnavigation_loop(cells, tree), reference.circumnavigation_loop(cells, tree))
    # the loop of any tree, not only of the kernel's own
    other = reference.spanning_tree_edges(cells, np.random.default_rng(seed + 1)) if len(cells) > 1 else tree
    assert np.array_equal(stc.circumnavigation_loop(cells, other), reference.circumnavigation_loop(cells, other))


class _TiedRng:
    """A generator whose jitter is all zeros: every weight of a class ties."""

    def random(self, n):
        return np.zeros(n)


@pytest.mark.parametrize("shape", [(3, 4), (5, 5), (2, 9), (6, 3)])
def test_tied_weights_take_scipys_tree(shape):
    cells = np.argwhere(np.ones(shape, bool))
    assert np.array_equal(stc.spanning_tree_edges(cells, _TiedRng()), reference.spanning_tree_edges(cells, _TiedRng()))


def test_invalid_trees_raise():
    cells = np.argwhere(np.ones((2, 3), bool))  # 0 1 2 / 3 4 5
    for tree in ([[0, 1], [1, 4], [4, 3], [3, 0], [1, 2]],  # a cycle, cell 5 left out
                 [[0, 1], [0, 1], [1, 2], [2, 5], [5, 4]],  # an edge twice, cell 3 left out
                 [[0, 1], [1, 2], [2, 5], [5, 4], [4, 0]]):  # cells 4 and 0 not adjacent
        with pytest.raises(ValueError):
            stc.circumnavigation_loop(cells, np.array(tree))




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
    assert shapely.to_wkb(got) == shapely.to_wkb(reference.region_geometry(grid, cells, world))


@pytest.mark.parametrize("shape", [(3, 4), (7, 9), (15, 18), (24, 12), (40, 33)])
def test_allowed_cells_are_the_measured_shares(shape):
    world = MAPS[1]
    grid = darp.DarpGrid(*shape, world.width_m / shape[1], world.height_m / shape[0])
    boxes = darp.cell_boxes(grid)
    for kind in ("aerial", "ground"):
        share = shapely.area(shapely.intersection(darp.coverable_area(world, kind), boxes))
        expected = share >= darp.MIN_CELL_SHARE * grid.cell_width_m * grid.cell_height_m
        assert np.array_equal(darp._allowed_for_kind(grid, world, kind), expected)




@pytest.mark.parametrize("case", range(30))
def test_components_are_scipys_in_its_order(case):
    rng = np.random.default_rng(600 + case)
    mask = rng.random(tuple(int(v) for v in rng.integers(1, 25, size=2))) < rng.uniform(0.1, 0.7)
    mask.flat[rng.integers(mask.size)] = True
    cells = np.argwhere(mask) + rng.integers(0, 5, size=2)
    if case % 2:
        cells = cells[rng.permutation(len(cells))]
    got, expected = darp._components(cells), reference.components(cells)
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
    dx, dy = (centres[:, 1] + 0.5) * size[0] - start[0], (centres[:, 0] + 0.5) * size[1] - start[1]
    first = int(np.argmin(np.hypot(dx, dy)))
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
