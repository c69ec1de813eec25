"""Spanning Tree Coverage: Hamiltonian sub-cell loops, tree shape, compression."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from simulation.planners import stc


def _random_blob(rng: np.random.Generator, n_cells: int, size: int = 12) -> np.ndarray:
    """A random 4-connected set of cells grown from the centre."""
    cells = {(size // 2, size // 2)}
    while len(cells) < n_cells:
        r, c = list(cells)[rng.integers(len(cells))]
        dr, dc = [(0, 1), (1, 0), (0, -1), (-1, 0)][rng.integers(4)]
        if 0 <= r + dr < size and 0 <= c + dc < size:
            cells.add((r + dr, c + dc))
    return np.array(sorted(cells))


def _subcells_of(cells_rc: np.ndarray) -> set:
    return {(2 * r + a, 2 * c + b) for r, c in cells_rc for a in (0, 1) for b in (0, 1)}


def _assert_hamiltonian_loop(cells_rc: np.ndarray, loop_rc: np.ndarray) -> None:
    assert len(loop_rc) == 4 * len(cells_rc)
    assert {tuple(p) for p in loop_rc.tolist()} == _subcells_of(cells_rc)  # each sub-cell exactly once
    closed = np.vstack([loop_rc, loop_rc[:1]])
    steps = np.abs(np.diff(closed, axis=0)).sum(axis=1)
    assert np.all(steps == 1)  # 4-adjacent moves, including the closing one


def test_single_cell_is_its_four_subcells():
    loop = stc.circumnavigation_loop(np.array([[3, 5]]), np.empty((0, 2), int))
    _assert_hamiltonian_loop(np.array([[3, 5]]), loop)


@pytest.mark.parametrize("seed", range(8))
def test_loop_visits_every_subcell_once_with_adjacent_steps(seed):
    rng = np.random.default_rng(seed)
    cells = _random_blob(rng, int(rng.integers(2, 60)))
    tree = stc.spanning_tree_edges(cells, rng)
    assert len(tree) == len(cells) - 1
    _assert_hamiltonian_loop(cells, stc.circumnavigation_loop(cells, tree))


def test_rectangle_tree_prefers_long_axis():
    # 2 rows x 8 columns: both rows become straight spines, joined by one vertical edge.
    cells = np.array([(r, c) for r in range(2) for c in range(8)])
    tree = stc.spanning_tree_edges(cells, np.random.default_rng(0))
    vertical = [e for e in tree if cells[e[0], 1] == cells[e[1], 1]]
    assert len(tree) == 15 and len(vertical) == 1
    # Long straight lanes: the compressed loop of a 2 x 8 block has few corners.
    loop = stc.circumnavigation_loop(cells, tree)
    assert len(stc.compress_collinear(loop)) <= 14  # 12 corners of the closed loop, +2 open ends


def test_disconnected_region_raises():
    with pytest.raises(ValueError, match="4-connected"):
        stc.spanning_tree_edges(np.array([[0, 0], [1, 1]]), np.random.default_rng(0))


def test_non_tree_edges_raise():
    cells = np.array([[0, 0], [0, 1], [0, 2]])
    with pytest.raises(ValueError):
        stc.circumnavigation_loop(cells, np.array([[0, 1]]))
    with pytest.raises(ValueError, match="4-adjacent"):
        stc.circumnavigation_loop(cells, np.array([[0, 2], [0, 1]]))


def test_compress_keeps_every_dropped_point_on_a_segment():
    rng = np.random.default_rng(3)
    cells = _random_blob(rng, 40)
    loop = stc.circumnavigation_loop(cells, stc.spanning_tree_edges(cells, rng))
    compressed = stc.compress_collinear(loop)
    assert len(compressed) < len(loop)
    assert np.array_equal(compressed[0], loop[0]) and np.array_equal(compressed[-1], loop[-1])
    # Walking the compressed polyline in unit steps reproduces the original loop exactly.
    walked = [compressed[0]]
    for a, b in itertools.pairwise(compressed):
        step = np.sign(b - a)
        assert np.count_nonzero(step) == 1  # axis-aligned segment
        for k in range(1, int(np.abs(b - a).sum()) + 1):
            walked.append(a + k * step)
    assert np.array_equal(np.array(walked), loop)


def test_compress_analytic():
    path = np.array([[0, 0], [0, 1], [0, 2], [1, 2], [2, 2], [2, 1]])
    assert stc.compress_collinear(path).tolist() == [[0, 0], [0, 2], [2, 2], [2, 1]]


def test_stc_path_starts_nearest_to_start_and_stays_in_region():
    cells = np.array([(r, c) for r in range(3) for c in range(4)])
    size_m = (10.0, 20.0)
    path = stc.stc_path(cells, size_m, (79.0, 119.0), np.random.default_rng(1))
    assert path[0].tolist() == [5, 7]  # top-right sub-cell, centre (75, 110)
    centres = stc.subcell_centres_xy(path, size_m)
    assert np.allclose(centres[0], [75.0, 110.0])
    assert len({tuple(p) for p in path.tolist()}) == 48


def test_tree_is_seed_deterministic():
    cells = _random_blob(np.random.default_rng(5), 30)
    a = stc.spanning_tree_edges(cells, np.random.default_rng(9))
    b = stc.spanning_tree_edges(cells, np.random.default_rng(9))
    assert np.array_equal(a, b)
