"""The executor's kernels against the array programs they replaced (kept here as references): the
waypoint merge (the same kept waypoints on random, nearly collinear and on-the-tolerance inputs,
where the kernel must defer to the numpy sleeve test) and the speed profile, kinks, times and
energy (the same bits as the numpy pipeline, for every catalog robot)."""
from __future__ import annotations

import numpy as np
import pytest

from tests import libm

from simulation import executor
from simulation.executor import _within_sleeve, execute, merge_collinear, waypoint_poses
from simulation.model import Trajectory
from simulation.reeds_shepp import insert_samples, sample_chain
from simulation.speed_profile import interval_times_s, max_speed_sq_profile, speed_limit_sq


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


def interior_kinks(interval_m: np.ndarray, b: np.ndarray, b_cap: np.ndarray,
                   a_lon_max_mps2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the exact continuous profile changes acceleration strictly inside an interval.

    Given the optimal values at the samples, the fastest motion over interval i (length ds_i,
    interior limit ``b_cap`` (n-1,), the segment's own limit) is
    b(x) = min(b_cap_i, b_i + 2 a x, b_{i+1} + 2 a (ds_i - x)): accelerate, cruise, decelerate.
    The sampled solution alone interpolates b linearly between samples, which is feasible but
    slower wherever a switch falls between samples (~0.01 % on a straight line at ds = 1 m).
    Inserting these kinks as samples makes the trajectory the exact optimum of the continuous
    problem on the sampled geometry. Returns (interval index, offset_m, b there), in path order.
    The forward-backward sample values are exact for the continuous problem too, because the
    limit at each join is the stricter of its two segments.
    """
    b0, b1 = b[:-1], b[1:]
    two_a = 2.0 * a_lon_max_mps2
    peak = np.minimum(b_cap, 0.5 * (b0 + b1 + two_a * interval_m))
    x_up = (peak - b0) / two_a
    x_down = interval_m - (peak - b1) / two_a
    margin = np.maximum(1e-6 * interval_m, 1e-9)  # skip kinks that would leave near-empty intervals
    up = (x_up > margin) & (x_up < interval_m - margin)
    down = (x_down > margin) & (x_down < interval_m - margin) & (~up | (x_down > x_up + margin))
    index = np.concatenate([np.flatnonzero(up), np.flatnonzero(down)])
    offset = np.concatenate([x_up[up], x_down[down]])
    value = np.concatenate([peak[up], peak[down]])
    order = np.lexsort((offset, index))
    return index[order], offset[order], value[order]


def reference_execute(robot, start_xy, waypoints: np.ndarray, ds_m: float) -> Trajectory:
    """executor.execute's numpy pipeline before the kernels (default tolerance, bisector rule)."""
    tolerance_m = executor.MERGE_TOLERANCE_FRACTION * robot.sensing_radius_m
    poses = waypoint_poses(start_xy, reference_merge(start_xy, waypoints, tolerance_m))
    path = sample_chain(poses, robot.r_turn_m, ds_m)
    limits = (robot.v_max_mps, robot.a_lat_max_mps2, robot.turn_rate_max_radps)
    b_max = speed_limit_sq(path.kappa_abs_per_m, *limits)
    b_max[path.stop] = 0.0
    b = max_speed_sq_profile(path.interval_m, b_max, robot.a_lon_max_mps2)
    b_cap = speed_limit_sq(np.abs(path.curvature_per_m), *limits)
    index, offset_m, b_kink = interior_kinks(path.interval_m, b, b_cap, robot.a_lon_max_mps2)
    path = insert_samples(path, index, offset_m)
    speed = np.sqrt(np.insert(b, index + 1, b_kink))
    dt = interval_times_s(path.interval_m, speed)
    v0, v1 = speed[:-1], speed[1:]
    energy_j = ((robot.p_idle_w + robot.p_req_w) * dt + robot.c_vel_ws2_per_m2 * dt * (v0 * v0 + v0 * v1 + v1 * v1) / 3.0
                + robot.c_acc_ws2_per_m * np.abs(v1 - v0))
    signed = speed * np.append(path.gear, path.gear[-1])
    return Trajectory(t_s=np.concatenate([[0.0], np.cumsum(dt)]), x_m=path.x_m, y_m=path.y_m,
                      heading_rad=path.heading_rad, v_mps=signed, a_mps2=np.append(np.diff(signed) / dt, 0.0),
                      energy_wh=np.concatenate([[0.0], np.cumsum(energy_j)]) / 3600.0)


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
                ref = reference_execute(spec, (0.0, 0.0), waypoints, ds_m)
                for field in ("t_s", "x_m", "y_m", "heading_rad", "v_mps", "a_mps2", "energy_wh"):
                    a, b = np.asarray(getattr(got, field)), np.asarray(getattr(ref, field))
                    assert a.shape == b.shape and a.tobytes() == np.ascontiguousarray(b).tobytes(), (spec.label, field)


def reference_waypoint_poses(start_xy, waypoints: np.ndarray, heading_rule: str = "bisector") -> np.ndarray:
    """executor.waypoint_poses as an array program, before the kernel."""
    points = np.vstack([np.asarray(start_xy, dtype=float).reshape(1, 2), waypoints])
    step = np.diff(points, axis=0)
    step_len = np.hypot(step[:, 0], step[:, 1])
    points = points[np.concatenate([[True], step_len > 1e-9])]
    if len(points) == 1:
        return np.array([[points[0, 0], points[0, 1], 0.0]])
    step = np.diff(points, axis=0)
    direction = step / np.hypot(step[:, 0], step[:, 1])[:, None]
    incoming = np.vstack([direction[:1], direction])
    outgoing = np.vstack([direction, direction[-1:]])
    if heading_rule == "towards_next":
        chosen = outgoing
    else:
        chosen = incoming + outgoing
        reversal = np.hypot(chosen[:, 0], chosen[:, 1]) < 1e-9
        chosen[reversal] = incoming[reversal]
    return np.column_stack([points, libm.arctan2(chosen[:, 1], chosen[:, 0])])


@pytest.mark.parametrize("heading_rule", ["bisector", "towards_next"])
def test_waypoint_poses_match_the_array_program(heading_rule):
    rng = np.random.default_rng(23)
    cases = [rng.uniform(-50, 50, (200, 2)), np.repeat(rng.integers(0, 4, (40, 2)).astype(float), 3, axis=0),
             np.array([[5.0, 0.0], [0.0, 0.0], [5.0, 0.0]]),  # exact reversals, back through the start
             np.array([[0.0, 0.0], [1e-10, 0.0], [0.0, 1.0]]), np.zeros((3, 2)), np.empty((0, 2)),
             np.array([[3.0, 4.0]]), lawnmower_points()]
    for waypoints in cases:
        got = waypoint_poses((0.0, 0.0), waypoints, heading_rule)
        ref = reference_waypoint_poses((0.0, 0.0), waypoints, heading_rule)
        assert got.shape == ref.shape and got.tobytes() == ref.tobytes()


def lawnmower_points() -> np.ndarray:
    return np.array([(x, 2.5 * k) for k in range(6) for x in ((0.0, 40.0) if k % 2 == 0 else (40.0, 0.0))])
