"""The compiled Reeds-Shepp search, chain sampling and sample insertion against their reference
(tests/references/reeds_shepp.py): the same bits on random, grid-aligned and degenerate pose
pairs, chains and kinks."""
from __future__ import annotations

import numpy as np
import pytest

from simulation.reeds_shepp import PathSamples, _mod2pi, insert_samples, sample_chain, shortest_paths
from tests.references import reeds_shepp as reference


def same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def assert_same_samples(got: PathSamples, ref: PathSamples) -> None:
    for field in ("x_m", "y_m", "heading_rad", "kappa_abs_per_m", "interval_m", "curvature_per_m", "gear", "stop"):
        assert same_bits(getattr(got, field), getattr(ref, field)), field


def adversarial_pairs(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Pose pairs where words tie or sit on their validity boundaries: grid points, headings at
    multiples of pi/4 (incl. +-pi and -0.0), coincident points, straight and pure-arc goals,
    goals at distance exactly 2 r and 4 r."""
    quarter = np.pi / 4.0 * np.arange(-4, 5)
    grid = np.array([(x, y, h) for x in (-2.0, -1.0, 0.0, 1.0, 2.0, 4.0) for y in (-2.0, -0.0, 0.0, 1.0, 2.0)
                     for h in quarter])
    ends = grid[rng.permutation(len(grid))]
    starts = np.zeros_like(grid)
    starts[::3] = grid[::3]  # some pairs coincide
    arcs = np.array([[np.sin(t), 1.0 - np.cos(t), t] for t in np.linspace(-np.pi, np.pi, 17)])
    straight = np.array([[d, 0.0, 0.0] for d in (-7.0, -1e-7, 1e-7, 0.5, 3.0)])
    return np.vstack([starts, np.zeros((len(arcs) + len(straight), 3))]), np.vstack([ends, arcs, straight])


@pytest.mark.parametrize("radius_m", [0.7, 1.0, 12.5])
def test_shortest_paths_match_the_array_program(radius_m):
    rng = np.random.default_rng(11)
    starts = np.column_stack([rng.uniform(-30, 30, (3000, 2)), rng.uniform(-4, 4, 3000)])
    ends = np.column_stack([starts[:, :2] + rng.normal(0, 3 * radius_m, (3000, 2)), rng.uniform(-4, 4, 3000)])
    a, b = adversarial_pairs(rng)
    starts, ends = np.vstack([starts, a * radius_m]), np.vstack([ends, b * radius_m])
    got, ref = shortest_paths(starts, ends, radius_m), reference.shortest_paths(starts, ends, radius_m)
    assert same_bits(got.steer, ref.steer)
    assert same_bits(got.length_m, ref.length_m)


def test_mod2pi_matches_numpy_remainder():
    from simulation.kernels.reeds_shepp import mod2pi
    rng = np.random.default_rng(12)
    angles = np.concatenate([rng.uniform(-50, 50, 20000), np.pi * np.arange(-9, 10), [0.0, -0.0, 1e-300, -1e-300],
                             np.nextafter(np.pi, 0) * np.array([1, -1, 3, -3])])
    got = np.array([mod2pi(a) for a in angles])
    assert same_bits(got, _mod2pi(angles))


def lawnmower(n_lanes: int, length_m: float, spacing_m: float) -> np.ndarray:
    points = []
    for k in range(n_lanes):
        xs = (0.0, length_m) if k % 2 == 0 else (length_m, 0.0)
        points += [(xs[0], k * spacing_m), (xs[1], k * spacing_m)]
    return np.array(points)


def chain_poses(points: np.ndarray) -> np.ndarray:
    from simulation.executor import waypoint_poses
    return waypoint_poses(tuple(points[0]), points[1:])


@pytest.mark.parametrize("ds_m", [0.3, 1.0, 7.0])
def test_sample_chain_matches_the_array_program(ds_m):
    rng = np.random.default_rng(13)
    chains = [chain_poses(lawnmower(6, 80.0, 5.0)), chain_poses(lawnmower(3, 30.0, 1.0)),
              chain_poses(rng.uniform(0, 100, (60, 2))),
              np.column_stack([rng.uniform(0, 20, (40, 2)), rng.uniform(-9, 9, 40)]),  # headings off [-pi, pi)
              np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [5.0, 0.0, np.pi], [0.0, 0.0, -np.pi]]),
              np.array([[0.0, 0.0, -0.0], [3.0, 0.0, -0.0], [3.0, 3.0, np.pi / 2]])]
    for poses in chains:
        for radius_m in (0.5, 2.0):
            assert_same_samples(sample_chain(poses, radius_m, ds_m), reference.sample_chain(poses, radius_m, ds_m))


def test_sample_chain_errors_as_before():
    with pytest.raises(ValueError, match="coincide"):
        sample_chain(np.array([[1.0, 2.0, 0.5], [1.0, 2.0, 0.5]]), 1.0, 1.0)
    with pytest.raises(ValueError, match="no Reeds-Shepp word"):
        sample_chain(np.array([[0.0, 0.0, 0.0], [np.nan, 1.0, 0.0]]), 1.0, 1.0)


def test_insert_samples_matches_the_array_program():
    rng = np.random.default_rng(14)
    path = sample_chain(chain_poses(rng.uniform(0, 60, (25, 2))), 1.5, 0.8)
    n = len(path.interval_m)
    for count in (1, 5, 200):
        index = np.sort(rng.choice(n, size=count, replace=True))
        # one or two kinks per interval, as interior_kinks gives (0 < offset < interval, sorted)
        offset = rng.uniform(0.05, 0.95, count) * path.interval_m[index]
        order = np.lexsort((offset, index))
        index, offset = index[order], offset[order]
        assert_same_samples(insert_samples(path, index, offset), reference.insert_samples(path, index, offset))
