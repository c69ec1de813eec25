"""Reeds-Shepp geometry: end poses, optimality, symmetry, known lengths, sampling invariants."""
from __future__ import annotations

import numpy as np
import pytest
import rsplan

from simulation.reeds_shepp import insert_samples, path_end_poses, relative_poses, sample_chain, shortest_paths


def random_poses(rng: np.random.Generator, n: int, extent_m: float = 6.0) -> np.ndarray:
    return np.column_stack([rng.uniform(-extent_m, extent_m, (n, 2)), rng.uniform(-np.pi, np.pi, n)])


def wrapped(angle):
    return np.angle(np.exp(1j * np.asarray(angle)))


@pytest.mark.parametrize("radius_m", [0.5, 1.0, 3.0])
def test_end_pose_is_reached(radius_m):
    rng = np.random.default_rng(1)
    start, end = random_poses(rng, 500), random_poses(rng, 500)
    reached = path_end_poses(start, shortest_paths(start, end, radius_m), radius_m)
    assert np.abs(reached[:, :2] - end[:, :2]).max() < 1e-9
    assert np.abs(wrapped(reached[:, 2] - end[:, 2])).max() < 1e-9


def test_length_is_symmetric_under_reversal():
    rng = np.random.default_rng(2)
    a, b = random_poses(rng, 500), random_poses(rng, 500)
    forth = shortest_paths(a, b, 1.3).total_length_m
    back = shortest_paths(b, a, 1.3).total_length_m
    np.testing.assert_allclose(forth, back, rtol=0, atol=1e-9)


def test_matches_rsplan_shortest_length():
    """rsplan (independent code) with length_tolerance=0 returns the true shortest word."""
    rng = np.random.default_rng(3)
    a, b = random_poses(rng, 150, 4.0), random_poses(rng, 150, 4.0)
    ours = shortest_paths(a, b, 1.0).total_length_m
    ref = np.array([rsplan.path(tuple(p), tuple(q), 1.0, 0.0, 0.5, length_tolerance=0).total_length
                    for p, q in zip(a, b)])
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)


def test_no_detour_through_a_sampled_pose_is_shorter():
    """Triangle inequality: a missing or wrong word would let some A -> C -> B beat A -> B."""
    rng = np.random.default_rng(4)
    a, b = random_poses(rng, 300, 3.0), random_poses(rng, 300, 3.0)
    direct = shortest_paths(a, b, 1.0).total_length_m
    for _ in range(20):
        c = random_poses(rng, 300, 3.0)
        detour = shortest_paths(a, c, 1.0).total_length_m + shortest_paths(c, b, 1.0).total_length_m
        assert (detour >= direct - 1e-9).all()


@pytest.mark.parametrize("length_m", [0.1, 5.0, 123.4])
def test_straight_forward_and_reverse(length_m):
    start = np.zeros((2, 3))
    end = np.array([[length_m, 0.0, 0.0], [-length_m, 0.0, 0.0]])
    paths = shortest_paths(start, end, 2.0)
    np.testing.assert_allclose(paths.total_length_m, length_m, atol=1e-12)
    assert (paths.steer[np.abs(paths.length_m) > 0] == 0).all()
    assert paths.length_m.sum(axis=1) == pytest.approx([length_m, -length_m])


@pytest.mark.parametrize("angle_rad", [0.3, 1.0, np.pi / 2, 2.0])
def test_pure_arc_length(angle_rad):
    radius_m = 2.5
    end = np.array([[radius_m * np.sin(angle_rad), radius_m * (1 - np.cos(angle_rad)), angle_rad]])
    paths = shortest_paths(np.zeros((1, 3)), end, radius_m)
    assert paths.total_length_m[0] == pytest.approx(radius_m * angle_rad, abs=1e-12)
    mirrored = end * np.array([1.0, -1.0, -1.0])  # right turn
    assert shortest_paths(np.zeros((1, 3)), mirrored, radius_m).total_length_m[0] == pytest.approx(
        radius_m * angle_rad, abs=1e-12)


def test_relative_pose_is_frame_invariant():
    rng = np.random.default_rng(5)
    a, b = random_poses(rng, 50), random_poses(rng, 50)
    shift = np.array([3.0, -7.0, 0.0])
    np.testing.assert_allclose(relative_poses(a + shift, b + shift), relative_poses(a, b), atol=1e-12)
    np.testing.assert_allclose(shortest_paths(a + shift, b + shift, 1.0).total_length_m,
                               shortest_paths(a, b, 1.0).total_length_m, atol=1e-9)


@pytest.mark.parametrize("ds_m", [0.3, 1.0, 4.0])
def test_sampling_invariants(ds_m):
    rng = np.random.default_rng(6)
    poses = random_poses(rng, 40, 20.0)
    radius_m = 1.5
    path = sample_chain(poses, radius_m, ds_m)
    steps = np.hypot(np.diff(path.x_m), np.diff(path.y_m))
    assert (path.interval_m <= ds_m + 1e-12).all() and (path.interval_m > 0).all()
    assert (steps <= path.interval_m + 1e-9).all()  # a chord is never longer than its arc
    # heading is continuous and turns at the interval's curvature
    np.testing.assert_allclose(np.diff(path.heading_rad), path.curvature_per_m * path.gear * path.interval_m,
                               atol=1e-9)
    assert set(np.unique(np.abs(path.curvature_per_m))) <= {0.0, 1.0 / radius_m}
    # chain passes through every pose and ends at the last
    total = shortest_paths(poses[:-1], poses[1:], radius_m).total_length_m
    assert path.length_m == pytest.approx(total.sum(), abs=1e-5)
    xy = np.column_stack([path.x_m, path.y_m])
    for pose in poses:
        assert np.hypot(*(xy - pose[:2]).T).min() < 1e-6
    assert np.hypot(path.x_m[-1] - poses[-1, 0], path.y_m[-1] - poses[-1, 1]) < 1e-9
    # stops are exactly the ends and the gear changes
    cusps = np.flatnonzero(np.diff(path.gear) != 0) + 1
    assert set(np.flatnonzero(path.stop)) == {0, len(path.x_m) - 1} | set(cusps)


def test_sideways_shift_has_cusps_and_join_curvature():
    """Parallel parking by one radius needs reversing; joins take the stricter curvature."""
    poses = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    path = sample_chain(poses, 1.0, 0.5)
    assert path.stop[1:-1].any()
    assert (path.gear == -1).any() and (path.gear == 1).any()
    assert (path.kappa_abs_per_m >= np.append(np.abs(path.curvature_per_m), 0.0) - 1e-15).all()


def test_inserted_samples_lie_on_the_path():
    rng = np.random.default_rng(7)
    path = sample_chain(random_poses(rng, 10, 15.0), 1.0, 1.0)
    every = np.arange(len(path.interval_m))
    fraction = rng.uniform(0.05, 0.95, len(every))
    refined = insert_samples(path, every, fraction * path.interval_m)
    new = 2 * every + 1
    np.testing.assert_allclose(refined.interval_m[new - 1], fraction * path.interval_m, atol=1e-12)
    np.testing.assert_allclose(refined.interval_m[new], (1 - fraction) * path.interval_m, atol=1e-12)
    kappa, gear = path.curvature_per_m, path.gear
    np.testing.assert_allclose(refined.heading_rad[new] - path.heading_rad[:-1],
                               kappa * gear * fraction * path.interval_m, atol=1e-12)
    heading = path.heading_rad[:-1]
    offset = np.column_stack([refined.x_m[new] - path.x_m[:-1], refined.y_m[new] - path.y_m[:-1]])
    arc = kappa != 0
    centre = np.column_stack([-np.sin(heading), np.cos(heading)]) / np.where(arc, kappa, np.inf)[:, None]
    np.testing.assert_allclose(np.hypot(*(offset - centre)[arc].T), 1.0, atol=1e-12)  # radius 1
    local = np.column_stack([np.cos(heading), np.sin(heading)])[~arc]
    np.testing.assert_allclose((offset[~arc] * local).sum(axis=1),
                               gear[~arc] * fraction[~arc] * path.interval_m[~arc], atol=1e-12)
    cross = local[:, 0] * offset[~arc][:, 1] - local[:, 1] * offset[~arc][:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-12)
    assert not refined.stop[new].any()


def test_bad_inputs():
    with pytest.raises(ValueError):
        shortest_paths(np.zeros((2, 3)), np.zeros((3, 3)), 1.0)
    with pytest.raises(ValueError):
        shortest_paths(np.zeros((1, 3)), np.ones((1, 3)), 0.0)
    with pytest.raises(ValueError):
        sample_chain(np.zeros((1, 3)), 1.0, 1.0)
    with pytest.raises(ValueError):
        sample_chain(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), 1.0, 0.0)
