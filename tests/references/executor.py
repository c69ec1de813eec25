"""Reference of simulation.kernels.executor (the executor's waypoint merge, waypoint poses, speed
profile, kinks, times and energy): the readable statement of the algorithm, as numpy array
programs, which the kernels must equal bit for bit."""
from __future__ import annotations

import numpy as np

from simulation import executor
from simulation.executor import _within_sleeve
from simulation.model import Trajectory
from simulation.reeds_shepp import insert_samples, sample_chain
from simulation.speed_profile import interval_times_s, max_speed_sq_profile, speed_limit_sq
from tests.references import libm


def merge_collinear(start_xy, waypoints: np.ndarray, tolerance_m: float) -> np.ndarray:
    """The waypoints kept by the greedy sleeve merge: from each anchor, extend the window while
    the next point is not a sharp turn (step directions at most 90 degrees apart) and every point
    of the window stays within ``tolerance_m`` of the chord (``executor._within_sleeve``)."""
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


def execute(robot, start_xy, waypoints: np.ndarray, ds_m: float) -> Trajectory:
    """``executor.execute`` (default merge tolerance, bisector headings) as a numpy pipeline."""
    tolerance_m = executor.MERGE_TOLERANCE_FRACTION * robot.sensing_radius_m
    poses = waypoint_poses(start_xy, merge_collinear(start_xy, waypoints, tolerance_m))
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
    energy_j = ((robot.p_idle_w + robot.p_req_w) * dt
                + robot.c_vel_ws2_per_m2 * dt * (v0 * v0 + v0 * v1 + v1 * v1) / 3.0
                + robot.c_acc_ws2_per_m * np.abs(v1 - v0))
    signed = speed * np.append(path.gear, path.gear[-1])
    return Trajectory(t_s=np.concatenate([[0.0], np.cumsum(dt)]), x_m=path.x_m, y_m=path.y_m,
                      heading_rad=path.heading_rad, v_mps=signed, a_mps2=np.append(np.diff(signed) / dt, 0.0),
                      energy_wh=np.concatenate([[0.0], np.cumsum(energy_j)]) / 3600.0)



def waypoint_poses(start_xy, waypoints: np.ndarray, heading_rule: str = "bisector") -> np.ndarray:
    """``executor.waypoint_poses`` as an array program."""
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
