"""Spectral multiscale coverage: basis, weights, feedback law, stop criterion, determinism."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from shapely.geometry import LineString, box

from simulation.planners.ergodic import (
    basis_counts,
    basis_norms,
    ergodic_metric,
    smc_coverage,
    sobolev_weights,
)


def _step_lengths(path_xy: np.ndarray) -> np.ndarray:
    return np.hypot(*np.diff(path_xy, axis=0).T)


def test_sobolev_weights_are_one_plus_k_squared_not_one_plus_k():
    weights = sobolev_weights(5, 6)
    assert weights[0, 0] == 1.0
    assert weights[1, 1] == pytest.approx(3.0**-1.5)
    assert weights[3, 4] == pytest.approx(26.0**-1.5)
    assert weights[3, 4] != pytest.approx((1.0 + 5.0) ** -1.5)


def test_cosine_basis_is_orthonormal_with_h_k():
    width_m, height_m, n = 30.0, 20.0, 400
    x = (np.arange(n) + 0.5) * width_m / n  # midpoint rule, exact for these trigonometric products
    y = (np.arange(n) + 0.5) * height_m / n
    norms = basis_norms(3, 3, width_m, height_m)
    gram = np.empty((9, 9))
    funcs = [np.outer(np.cos(a * np.pi * x / width_m), np.cos(b * np.pi * y / height_m)) / norms[a, b]
             for a in range(3) for b in range(3)]
    for i, f in enumerate(funcs):
        for j, g in enumerate(funcs):
            gram[i, j] = np.sum(f * g) * (width_m / n) * (height_m / n)
    np.testing.assert_allclose(gram, np.eye(9), atol=1e-9)


def test_basis_counts_follow_footprint_and_are_capped():
    assert basis_counts(120.0, 60.0, 12.0) == (10, 5)
    assert basis_counts(10.0, 4000.0, 12.0) == (4, 48)
    with pytest.raises(ValueError):
        basis_counts(10.0, 10.0, 0.0)


def test_metric_of_zero_statistics_is_zero_and_needs_positive_time():
    weights = sobolev_weights(4, 4)
    assert ergodic_metric(np.zeros((4, 4)), 1.0, 1, weights) == 0.0
    with pytest.raises(ValueError):
        ergodic_metric(np.zeros((4, 4)), 0.0, 1, weights)


def test_ergodic_metric_decreases_on_a_single_robot_run():
    run = smc_coverage((0.0, 0.0, 200.0, 300.0), [(0.0, 0.0)], [10.0], [12.0], seed=3, check_every_steps=50)
    assert run.reached_target
    metric = run.metric
    assert len(metric) >= 8
    # Mathew & Mezic: S_k stays bounded under the feedback, so phi ~ 1/t^2; demand a clear drop.
    assert metric[-1] < 0.05 * metric[0]
    quarters = np.array_split(metric, 4)
    assert all(q1.mean() > q2.mean() for q1, q2 in itertools.pairwise(quarters))


def test_feedback_speed_equals_u_max_and_paths_stay_in_region():
    bounds = (50.0, 20.0, 250.0, 180.0)
    speed_mps, radius_m = 7.0, 30.0
    run = smc_coverage(bounds, [(0.0, 0.0)], [speed_mps], [radius_m], seed=1)
    path = run.paths_xy[0]
    inset_m = 0.5 * radius_m
    assert np.all(path[:, 0] >= bounds[0] + inset_m - 1e-9) and np.all(path[:, 0] <= bounds[2] - inset_m + 1e-9)
    assert np.all(path[:, 1] >= bounds[1] + inset_m - 1e-9) and np.all(path[:, 1] <= bounds[3] - inset_m + 1e-9)
    step_m = min(0.5 * radius_m, (160.0 - 2 * inset_m) / 8.0)
    lengths = _step_lengths(path)
    assert np.all(lengths <= step_m + 1e-9)
    # Only steps reflected at the boundary come out shorter: u = u_max everywhere else.
    assert np.mean(np.isclose(lengths, step_m, rtol=1e-9)) > 0.9
    assert run.time_s == pytest.approx((len(path) - 1) * step_m / speed_mps)


def test_team_members_move_at_their_own_speeds_with_one_time_step():
    run = smc_coverage((0.0, 0.0, 300.0, 300.0), [(0.0, 0.0), (300.0, 0.0)], [10.0, 20.0], [12.0, 40.0], seed=0)
    assert run.reached_target
    fast = np.median(_step_lengths(run.paths_xy[1]))
    slow = np.median(_step_lengths(run.paths_xy[0]))
    assert fast / slow == pytest.approx(2.0)
    assert len(run.paths_xy[0]) == len(run.paths_xy[1])


def test_stop_criterion_raster_agrees_with_swept_disks():
    bounds = (0.0, 0.0, 240.0, 160.0)
    run = smc_coverage(bounds, [(10.0, 10.0)], [10.0], [12.0], seed=5, coverage_target=0.9)
    assert run.reached_target and run.coverage_fraction >= 0.9
    region = box(*bounds)
    swept = LineString(run.paths_xy[0]).buffer(12.0, quad_segs=16).intersection(region).area / region.area
    # The raster scores sampled disks (a subset of the swept capsule) at cell centres.
    assert swept == pytest.approx(run.coverage_fraction, abs=0.02)


def test_horizon_cap_stops_short_runs():
    run = smc_coverage((0.0, 0.0, 400.0, 400.0), [(0.0, 0.0)], [10.0], [12.0], seed=0, max_path_factor=0.5)
    assert not run.reached_target
    path_m = _step_lengths(run.paths_xy[0]).sum()
    assert path_m <= 0.5 * 400.0 * 400.0 / 24.0 + 6.0 + 1e-6


def test_deterministic_for_a_seed_and_seed_sensitive():
    args = ((0.0, 0.0, 150.0, 100.0), [(0.0, 0.0)], [5.0], [12.0])
    first = smc_coverage(*args, seed=11).paths_xy[0]
    again = smc_coverage(*args, seed=11).paths_xy[0]
    other = smc_coverage(*args, seed=12).paths_xy[0]
    np.testing.assert_array_equal(first, again)
    assert len(first) != len(other) or not np.array_equal(first, other)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(bounds_m=(0.0, 0.0, 0.0, 10.0), starts_xy=[(0.0, 0.0)], speeds_mps=[1.0], sensing_radii_m=[1.0]),
        dict(bounds_m=(0.0, 0.0, 10.0, 10.0), starts_xy=[], speeds_mps=[], sensing_radii_m=[]),
        dict(bounds_m=(0.0, 0.0, 10.0, 10.0), starts_xy=[(0.0, 0.0)], speeds_mps=[1.0, 2.0], sensing_radii_m=[1.0]),
        dict(bounds_m=(0.0, 0.0, 10.0, 10.0), starts_xy=[(0.0, 0.0)], speeds_mps=[-1.0], sensing_radii_m=[1.0]),
        dict(bounds_m=(0.0, 0.0, 10.0, 10.0), starts_xy=[(0.0, 0.0)], speeds_mps=[1.0], sensing_radii_m=[1.0],
             coverage_target=1.5),
    ],
)
def test_bad_input_raises_value_error(kwargs):
    with pytest.raises(ValueError):
        smc_coverage(seed=0, **kwargs)
