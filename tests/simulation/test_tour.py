"""Tour ordering: valid permutations, optimal on tiny cases, never much worse than a lawnmower
on grids, no worse than its own constructions, deterministic."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from simulation.planners import tour
from simulation.planners.tour import order_tour, path_length_m


def _lawnmower(nx: int, ny: int, spacing_m: float = 10.0) -> np.ndarray:
    rows = []
    for j in range(ny):
        xs = range(nx) if j % 2 == 0 else range(nx - 1, -1, -1)
        rows += [((i + 0.5) * spacing_m, (j + 0.5) * spacing_m) for i in xs]
    return np.array(rows)


def _brute_force_m(pts: np.ndarray, start) -> float:
    return min(path_length_m(pts, start, np.array(p)) for p in itertools.permutations(range(len(pts))))


def test_small_cases():
    assert order_tour(np.empty((0, 2)), (0, 0), 0).tolist() == []
    assert order_tour([(5, 5)], (0, 0), 0).tolist() == [0]
    assert order_tour([(9, 0), (1, 0)], (0, 0), 0).tolist() == [1, 0]
    assert order_tour([(3, 0), (1, 0), (2, 0), (4, 0)], (0, 0), 0).tolist() == [1, 2, 0, 3]


@pytest.mark.parametrize("case", range(6))
def test_optimal_or_nearly_on_tiny_random_instances(case):
    rng = np.random.default_rng(case)
    pts = rng.uniform(0, 100, size=(7, 2))
    start = rng.uniform(0, 100, size=2)
    order = order_tour(pts, start, seed=0)
    assert sorted(order.tolist()) == list(range(7))
    assert path_length_m(pts, start, order) <= 1.02 * _brute_force_m(pts, start)


@pytest.mark.parametrize("nx, ny", [(6, 5), (10, 10), (20, 20), (25, 40)])
@pytest.mark.parametrize("angle_rad", [0.0, 0.4])
def test_within_a_few_percent_of_the_lawnmower_on_grids(nx, ny, angle_rad):
    """Shuffled grid waypoints, no hint: the tour must not be much worse than a boustrophedon
    (rotated grids defeat the axis-aligned strip seed, so only local search helps there)."""
    grid = _lawnmower(nx, ny)
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    grid = grid @ np.array([[c, s], [-s, c]])
    lawn = path_length_m(grid, (0, 0), np.arange(len(grid)))
    perm = np.random.default_rng(1).permutation(len(grid))
    order = order_tour(grid[perm], (0, 0), seed=0)
    assert path_length_m(grid[perm], (0, 0), order) <= 1.03 * lawn


def test_never_longer_than_a_given_initial_order():
    grid = _lawnmower(30, 34, spacing_m=7.0)  # 1020 points, above the Christofides limit
    start = (0.0, 0.0)
    rng = np.random.default_rng(2)
    perm = rng.permutation(len(grid))
    hint = np.argsort(perm)  # the lawnmower order expressed in shuffled indices
    order = order_tour(grid[perm], start, seed=0, initial_order=hint)
    assert path_length_m(grid[perm], start, order) <= path_length_m(grid[perm], start, hint) + 1e-9


@pytest.mark.parametrize("n", [40, 300])
def test_no_worse_than_christofides_or_nearest_neighbour(n):
    rng = np.random.default_rng(n)
    pts = rng.uniform(0, 1000, size=(n, 2))
    start = np.array([0.0, 0.0])
    length = path_length_m(pts, start, order_tour(pts, start, seed=0))
    assert length <= path_length_m(pts, start, tour._nearest_neighbour_path(pts, start)) + 1e-9
    if n <= tour.CHRISTOFIDES_MAX_POINTS:
        assert length <= path_length_m(pts, start, tour._christofides_path(pts, start)) + 1e-9
    # Random uniform points: a good open tour is ~0.7-0.8 sqrt(n A).
    assert length <= 0.85 * math.sqrt(n * 1000.0**2)


def test_christofides_path_starts_at_start_and_keeps_better_direction():
    pts = np.array([(1.0, 0.0), (2.0, 0.0), (3.0, 0.0), (10.0, 0.0)])
    path = tour._christofides_path(pts, np.array([0.0, 0.0]))
    assert path.tolist() == [0, 1, 2, 3]


def test_coincident_points_and_start():
    pts = np.array([(0.0, 0.0)] * 3 + [(5.0, 0.0), (5.0, 0.0), (10.0, 0.0)] * 5)
    order = order_tour(pts, (0.0, 0.0), seed=0)
    assert sorted(order.tolist()) == list(range(len(pts)))
    assert path_length_m(pts, (0.0, 0.0), order) == pytest.approx(10.0)


def test_deterministic_for_a_seed():
    pts = np.random.default_rng(5).uniform(0, 500, size=(200, 2))
    a = order_tour(pts, (0, 0), seed=11)
    b = order_tour(pts, (0, 0), seed=11)
    assert np.array_equal(a, b)


@pytest.mark.parametrize("points, start, hint", [
    (np.zeros((3, 3)), (0, 0), None),
    (np.zeros((3, 2)), (0, 0, 0), None),
    (np.array([(0.0, np.nan), (1.0, 1.0)]), (0, 0), None),
    (np.zeros((3, 2)), (0, 0), [0, 0, 1]),
])
def test_bad_input_raises(points, start, hint):
    with pytest.raises(ValueError):
        order_tour(points, start, seed=0, initial_order=hint)
