"""The coverage raster's kernels (simulation.kernels.raster, via first_visit_times_s) against their
reference (tests/references/raster.py): the same first-visit raster, bit for bit, on random fleets
and adversarial paths (stationary robots, zero-length chords, equal times, paths on cell
boundaries, radii below a cell, robots leaving the raster), and the same resampled paths, also
next to every threshold the cheap tests of the resampling decide without ``hypot``."""
from __future__ import annotations

import math

import numpy as np
import pytest

from simulation.evaluator import first_visit_times_s, raster_shape
from simulation.kernels.raster import resample_path
from simulation.model import MapSpec, Trajectory
from tests.references import raster as reference


def traj(t, x, y) -> Trajectory:
    t, x, y = (np.asarray(a, float) for a in (t, x, y))
    z = np.zeros_like(t)
    return Trajectory(t, x, y, z, z, z, z)


def assert_same_bits(a, b):
    assert a.shape == b.shape
    np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64))


# --------------------------------------------------------------------- paths
def random_walk(rng, n, x0, y0, step_m, turn_rad=0.6):
    heading = np.cumsum(rng.normal(0.0, turn_rad, n))
    step = rng.uniform(0.0, step_m, n)
    step[rng.random(n) < 0.1] *= -1.0  # reversing
    step[rng.random(n) < 0.05] = 0.0  # stops: zero-length chords
    x = x0 + np.cumsum(np.concatenate([[0.0], step[:-1] * np.cos(heading[:-1])]))
    y = y0 + np.cumsum(np.concatenate([[0.0], step[:-1] * np.sin(heading[:-1])]))
    dt = rng.uniform(0.02, 1.0, n - 1)
    dt[rng.random(n - 1) < 0.05] = 0.0  # equal times
    return traj(np.cumsum(np.concatenate([[0.0], dt])), x, y)


def adversarial_paths(world, cw, ch):
    w, h = world.width_m, world.height_m
    n = 40
    t = np.linspace(0.0, 20.0, n)
    yield traj(t, np.full(n, 0.5 * w), np.full(n, 0.5 * h))  # stationary
    yield traj(t[:1], [0.3 * w], [0.6 * h])  # one sample
    yield traj(np.zeros(n), np.linspace(0.0, w, n), np.full(n, 0.5 * h))  # all at time 0
    yield traj(t, np.linspace(0.0, w, n), np.full(n, 3 * ch))  # along a row boundary
    yield traj(t, np.full(n, 4 * cw), np.linspace(0.0, h, n))  # along a column boundary
    yield traj(t, np.linspace(0.5 * cw, w - 0.5 * cw, n), np.full(n, 2.5 * ch))  # through cell centres
    yield traj(t, np.repeat(np.linspace(0.2 * w, 0.8 * w, n // 4), 4),  # repeated samples
               np.repeat(np.linspace(0.2 * h, 0.7 * h, n // 4), 4))
    yield traj(t, np.linspace(-3 * w, 4 * w, n), np.linspace(-2 * h, 3 * h, n))  # in, across, out
    yield traj(t, np.linspace(-50.0, -20.0, n), np.linspace(0.0, h, n))  # beside the raster
    yield traj(t, np.linspace(0.0, w, n), np.full(n, h + 30.0))  # above it
    yield traj(t, np.full(n, 1e6), np.full(n, -1e6))  # far away
    yield traj(t, 0.5 * w + 5.0 * np.cos(np.linspace(0, 12, n)), 0.5 * h + 5.0 * np.sin(np.linspace(0, 12, n)))
    yield traj(np.repeat(t[: n // 2], 2), np.linspace(0.0, w, n), np.linspace(0.0, h, n))  # time steps in pairs


WORLDS = [(MapSpec("square", 60.0, 40.0), 2.0), (MapSpec("odd", 61.3, 37.9), 1.7), (MapSpec("thin", 9.0, 70.0), 1.0)]


@pytest.mark.parametrize("world, cell_m", WORLDS, ids=[w.name for w, _ in WORLDS])
def test_first_visit_equals_reference_on_adversarial_paths(world, cell_m):
    _, _, ch, cw = raster_shape(world, cell_m)
    paths = list(adversarial_paths(world, cw, ch))
    for radius_m in (0.3 * min(ch, cw), min(ch, cw), 2.5 * cell_m, 7.0, 0.5 * max(world.width_m, world.height_m) + 5):
        for p in paths:
            assert_same_bits(first_visit_times_s(world, [p], [radius_m], cell_m),
                             reference.first_visit_times_s(world, [p], [radius_m], cell_m))
    radii = [(i % 5) * 1.3 for i in range(len(paths))]  # radius 0 among them
    assert_same_bits(first_visit_times_s(world, paths, radii, cell_m),
                     reference.first_visit_times_s(world, paths, radii, cell_m))


@pytest.mark.parametrize("seed", range(8))
def test_first_visit_equals_reference_on_random_fleets(seed):
    rng = np.random.default_rng(seed)
    world, cell_m = WORLDS[seed % len(WORLDS)]
    n_robots = [1, 2, 5, 9][seed % 4]
    fleet = [random_walk(rng, int(rng.integers(2, 300)), rng.uniform(-10, world.width_m + 10),
                         rng.uniform(-10, world.height_m + 10), [0.3, 1.5, 6.0][r % 3]) for r in range(n_robots)]
    radii = rng.uniform(0.2, 15.0, n_robots)
    assert_same_bits(first_visit_times_s(world, fleet, radii, cell_m),
                     reference.first_visit_times_s(world, fleet, radii, cell_m))


def _near(value, rng, n):
    """Values within a few units in the last place to 1e-7 relative of ``value``, both sides."""
    rel = np.concatenate([[0.0, 1e-16, -1e-16, 3e-16, -3e-16, 2e-10, -2e-10, 1e-9, -1e-9, 1e-7, -1e-7],
                          rng.uniform(-1e-9, 1e-9, n)])
    return value * (1.0 + rel)


def test_resampling_equals_reference_next_to_its_thresholds():
    rng = np.random.default_rng(7)
    max_step_m, tol_m, time_tol_s = 1.7, 0.02, 1e-3
    cases = []
    for seg_m in _near(max_step_m, rng, 40).tolist() + _near(2 * max_step_m, rng, 20).tolist():  # piece counts
        a = rng.uniform(0, 2 * math.pi)
        cases.append(([0.0, 1.0], [3.0, 3.0 + seg_m * math.cos(a)], [1.0, 1.0 + seg_m * math.sin(a)]))
    for chord_m in _near(max_step_m, rng, 30):  # thinning: chord length, deviation, timing
        for deviation_m in (0.0, *_near(tol_m, rng, 4)):
            for lag_s in (0.0, *_near(time_tol_s, rng, 4)):
                a = rng.uniform(0, 2 * math.pi)
                ux, uy = math.cos(a), math.sin(a)
                mx = 0.5 * chord_m * ux - deviation_m * uy
                my = 0.5 * chord_m * uy + deviation_m * ux
                along = math.hypot(mx, my) / chord_m
                cases.append(([0.0, along * 2.0 + lag_s, 2.0], [0.0, mx, chord_m * ux], [0.0, my, chord_m * uy]))
    cases.append(([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]))  # zero-length chords
    cases.append(([0.0, 1.0, 2.0], [0.0, 1e-170, 2e-170], [0.0, 0.0, 1e-170]))  # squares underflow
    cases.append(([0.0, 1.0, 2.0], [0.0, 1e160, 2e160], [0.0, 0.0, 0.0]))  # squares overflow
    for t, x, y in cases:
        t, x, y = (np.asarray(v, float) for v in (t, x, y))
        for step_m, tol in ((max_step_m, tol_m), (1e-160, 1e-170), (1e160, 1e150)):
            ours = resample_path(t, x, y, step_m, tol, time_tol_s)
            ref = reference.resample_path(t, x, y, step_m, tol, time_tol_s)
            for a, b in zip(ours, ref):
                assert_same_bits(a, b)


def test_resampling_equals_reference_on_dense_random_paths():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(1, 200))
        p = random_walk(rng, n, 0.0, 0.0, float(rng.choice([0.05, 0.5, 2.0, 8.0])), float(rng.choice([0.0, 0.01, 0.5])))
        max_step_m = float(rng.uniform(0.3, 3.0))
        tol_m = float(rng.choice([1e-3, 0.02, 0.2]))
        for a, b in zip(resample_path(p.t_s, p.x_m, p.y_m, max_step_m, tol_m, 1e-3),
                        reference.resample_path(p.t_s, p.x_m, p.y_m, max_step_m, tol_m, 1e-3)):
            assert_same_bits(a, b)


def test_invalid_trajectories_name_the_first_invalid_one():
    world = MapSpec("m", 20.0, 20.0)
    good = traj([0.0, 1.0], [1.0, 2.0], [1.0, 2.0])
    bad_time = traj([1.0, 0.0], [1.0, 2.0], [1.0, 2.0])
    bad_position = traj([0.0, 1.0], [1.0, np.nan], [1.0, 2.0])
    short = Trajectory(np.zeros(2), np.zeros(1), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="trajectory 1: t_s is not non-decreasing"):
        first_visit_times_s(world, [good, bad_time, bad_position], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="trajectory 1 has non-finite"):
        first_visit_times_s(world, [good, bad_position, short], [1.0, 0.0, 1.0])  # a point sensor is checked too
    with pytest.raises(ValueError, match="trajectory 0: x_m has length 1"):
        first_visit_times_s(world, [short, bad_time], [1.0, 1.0])
    with pytest.raises(ValueError, match="trajectory 0 has no samples"):
        first_visit_times_s(world, [traj([], [], [])], [1.0])
    assert np.isinf(first_visit_times_s(world, [], [], 2.0)).all()
