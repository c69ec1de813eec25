"""The compiled waypoint merge against the greedy loop it replaced: the same kept waypoints on
random, nearly collinear and on-the-tolerance inputs, where the kernel must defer to the numpy
sleeve test."""
from __future__ import annotations

import numpy as np
import pytest

from simulation import executor
from simulation.executor import _within_sleeve, merge_collinear


def reference_merge(start_xy, waypoints: np.ndarray, tolerance_m: float) -> np.ndarray:
    """The greedy sleeve loop as it was before the kernel."""
    if tolerance_m <= 0.0 or len(waypoints) < 2:
        return waypoints
    points = np.vstack([np.asarray(start_xy, dtype=float).reshape(1, 2), waypoints])
    step = np.diff(points, axis=0)
    sharp = np.zeros(len(points), dtype=bool)
    sharp[1:-1] = np.einsum("ij,ij->i", step[:-1], step[1:]) <= 0.0
    kept, anchor, n = [], 0, len(points)
    while anchor < n - 1:
        end = anchor + 1
        while end + 1 < n and not sharp[end] and _within_sleeve(points[anchor:end + 2], tolerance_m):
            end += 1
        kept.append(end)
        anchor = end
    return points[kept]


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
        got, ref = merge_collinear(start, waypoints, tolerance_m), reference_merge(start, waypoints, tolerance_m)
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
    assert got.tobytes() == reference_merge((0.0, 0.0), waypoints, 0.1).tobytes()
