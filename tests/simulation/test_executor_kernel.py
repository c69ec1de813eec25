"""The executor's kernels against their reference (tests/references/executor.py): the waypoint
merge (the same kept waypoints on random, nearly collinear and on-the-tolerance inputs, where the
kernel must defer to the numpy sleeve test) and the speed profile, kinks, times and energy (the
same bits as the numpy pipeline, for every catalog robot)."""
from __future__ import annotations

import numpy as np
import pytest

from simulation import executor
from simulation.executor import _within_sleeve, execute, merge_collinear, waypoint_poses
from tests.references import executor as reference


def nearly_straight(rng, n: int, noise_m: float, offset_m: float = 0.0) -> np.ndarray:
    x = np.cumsum(rng.uniform(0.5, 3.0, n)) + offset_m
    return np.column_stack([x, offset_m + rng.normal(0.0, noise_m, n)])


def on_the_tolerance(tolerance_m: float, offset_m: float) -> np.ndarray:
    """A lane along y = offset from x = offset + 1, every other point off it by exactly the
    tolerance, so windows between on-lane points have a gap equal to the tolerance (in floating
    point, too: the projection falls on the midpoint)."""
    x = offset_m + np.arange(1.0, 30.0)
    y = offset_m + np.where(np.arange(len(x)) % 2 == 0, tolerance_m, 0.0)
    return np.column_stack([x, y])


@pytest.mark.parametrize("tolerance_m", [0.05, 0.1, 0.25, 1.0])
def test_merge_matches_the_greedy_loop(tolerance_m):
    rng = np.random.default_rng(21)
    cases = [nearly_straight(rng, 200, tolerance_m * s, o) for s in (0.1, 0.5, 1.0, 3.0) for o in (0.0, 731.5)]
    cases += [rng.uniform(0, 50, (100, 2)), np.repeat(rng.uniform(0, 9, (30, 2)), 2, axis=0),
              np.array([[30.0, 0.0], [20.0, 0.0], [40.0, 0.0]]), np.array([[1.0, 1.0], [1.0, 1.0]]),
              on_the_tolerance(tolerance_m, 0.0), on_the_tolerance(tolerance_m, 1234.5)]
    for waypoints in cases:
        start = (float(waypoints[0, 0]) - 1.0, float(waypoints[1, 1]))
        got = merge_collinear(start, waypoints, tolerance_m)
        ref = reference.merge_collinear(start, waypoints, tolerance_m)
        assert got.shape == ref.shape and got.tobytes() == ref.tobytes()


def test_windows_too_close_to_call_go_to_the_numpy_test(monkeypatch):
    calls = []

    def counting(points, tolerance_m):
        calls.append(len(points))
        return _within_sleeve(points, tolerance_m)

    monkeypatch.setattr(executor, "_within_sleeve", counting)
    waypoints = on_the_tolerance(0.1, 0.0)
    got = merge_collinear((0.0, 0.0), waypoints, 0.1)
    assert calls, "a point at exactly the tolerance must be left to the numpy sleeve test"
    assert got.tobytes() == reference.merge_collinear((0.0, 0.0), waypoints, 0.1).tobytes()



def test_trajectory_matches_the_numpy_pipeline():
    from milpdesign.model.catalog import load_catalog
    catalog = load_catalog()
    rng = np.random.default_rng(22)
    lanes = np.array([(x, 6.0 * k) for k in range(8) for x in ((0.0, 150.0) if k % 2 == 0 else (150.0, 0.0))])
    routes = [lanes, rng.uniform(0, 200, (40, 2)), np.array([[10.0, 0.0], [0.0, 0.0], [3.0, 0.5], [3.0, 0.6]]),
              np.array([[0.4, 0.0], [0.8, 0.1], [0.0, 0.0]]), nearly_straight(rng, 80, 0.05, 10.0)]
    specs = [catalog.robot_spec(t, v) for t in catalog.robot_types for v in catalog.variants(t)]
    for spec in specs:
        for waypoints in routes:
            for ds_m in (0.5, 1.0, 4.0):
                got = execute(spec, (0.0, 0.0), waypoints, ds_m=ds_m)
                ref = reference.execute(spec, (0.0, 0.0), waypoints, ds_m)
                for field in ("t_s", "x_m", "y_m", "heading_rad", "v_mps", "a_mps2", "energy_wh"):
                    a, b = np.asarray(getattr(got, field)), np.asarray(getattr(ref, field))
                    assert a.shape == b.shape and a.tobytes() == np.ascontiguousarray(b).tobytes(), (spec.label, field)



@pytest.mark.parametrize("heading_rule", ["bisector", "towards_next"])
def test_waypoint_poses_match_the_array_program(heading_rule):
    rng = np.random.default_rng(23)
    cases = [rng.uniform(-50, 50, (200, 2)), np.repeat(rng.integers(0, 4, (40, 2)).astype(float), 3, axis=0),
             np.array([[5.0, 0.0], [0.0, 0.0], [5.0, 0.0]]),  # exact reversals, back through the start
             np.array([[0.0, 0.0], [1e-10, 0.0], [0.0, 1.0]]), np.zeros((3, 2)), np.empty((0, 2)),
             np.array([[3.0, 4.0]]), lawnmower_points()]
    for waypoints in cases:
        got = waypoint_poses((0.0, 0.0), waypoints, heading_rule)
        ref = reference.waypoint_poses((0.0, 0.0), waypoints, heading_rule)
        assert got.shape == ref.shape and got.tobytes() == ref.tobytes()


def lawnmower_points() -> np.ndarray:
    return np.array([(x, 2.5 * k) for k in range(6) for x in ((0.0, 40.0) if k % 2 == 0 else (40.0, 0.0))])
