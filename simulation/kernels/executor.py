"""The executor's loops, compiled: the waypoint poses, the waypoint merge (greedy sleeve of
executor.merge_collinear), the default speed profile, and the timing and energy of the trajectory.

The sleeve test of the array program projects points with ``@``, which numpy hands to BLAS; how
BLAS rounds (fused multiply-add or not) depends on the CPU. So this kernel does not try to
reproduce those bits: it decides a window itself only when its own plain arithmetic is certain,
i.e. every point's squared distance is farther from tolerance^2 than a bound on the difference
any rounding of the same formula could make (a few hundred ulps of the coordinates, far above
what fused or unfused evaluation changes). Otherwise it stops and asks the caller for the array
program's verdict on that window, so the kept waypoints are the ones the array program keeps on
every CPU.

The speed-profile kernels spell numpy's minimum, maximum and clip as the comparisons numpy's
loops make (``a < b ? a : b``), not as Python's ``min``/``max``, which differ from them on signed
zeros and NaN.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulation.kernels import JIT
from simulation.kernels.reeds_shepp import insert_samples

_EPS = float(np.finfo(np.float64).eps)
_J_PER_WH = 3600.0
_SAME_POINT_M = 1e-9
INSIDE, OUTSIDE, UNSURE = 1, 0, -1


@njit(**JIT)
def _sleeve_verdict(points, first, last, tol_sq):
    """Whether every point strictly between ``first`` and ``last`` lies within the tolerance of the
    segment points[first] -> points[last]: INSIDE, OUTSIDE, or UNSURE (too close to call)."""
    a0, a1 = points[first, 0], points[first, 1]
    ab0, ab1 = points[last, 0] - a0, points[last, 1] - a1
    length_sq = ab0 * ab0 + ab1 * ab1
    if length_sq == 0.0:  # zero exactly iff the ends coincide, however the products are rounded
        return OUTSIDE
    verdict = INSIDE
    for k in range(first + 1, last):
        p0, p1 = points[k, 0], points[k, 1]
        d0, d1 = p0 - a0, p1 - a1
        s = min(max((d0 * ab0 + d1 * ab1) / length_sq, 0.0), 1.0)
        g0 = p0 - (a0 + s * ab0)
        g1 = p1 - (a1 + s * ab1)
        gap_sq = g0 * g0 + g1 * g1
        # Bound on how far another rounding of the same formula can move each gap component
        # (16 ulps of the magnitudes involved, taken 4 times over), then its effect on gap_sq.
        scale = abs(d0) + abs(d1) + max(abs(a0), abs(a1)) + max(abs(ab0), abs(ab1)) + max(abs(p0), abs(p1))
        delta = 64.0 * _EPS * scale
        margin = 4.0 * delta * (abs(g0) + abs(g1)) + 4.0 * delta * delta + 8.0 * _EPS * gap_sq
        if gap_sq > tol_sq + margin:
            return OUTSIDE
        if gap_sq > tol_sq - margin:
            verdict = UNSURE
    return verdict


@njit(**JIT)
def merge_collinear(points, sharp, tolerance_m, kept, n_kept, anchor, end, verdict):
    """Run the greedy sleeve over ``points`` (n, 2) from the state (``anchor``, ``end``; end -1 at a
    fresh anchor), writing kept indices into ``kept`` from ``n_kept``. ``verdict`` (-1 none, 0/1)
    is the caller's answer for the window anchor..end+1 it was asked about. Returns (n_kept,
    anchor, end, done); when not done, the caller must judge the window anchor..end+1 and call
    again with its verdict."""
    n = points.shape[0]
    tol_sq = tolerance_m * tolerance_m
    while anchor < n - 1:
        if end < 0:
            end = anchor + 1
        while end + 1 < n and not sharp[end]:
            if verdict >= 0:
                inside = verdict == INSIDE
                verdict = -1
            else:
                answer = _sleeve_verdict(points, anchor, end + 1, tol_sq)
                if answer == UNSURE:
                    return n_kept, anchor, end, False
                inside = answer == INSIDE
            if not inside:
                break
            end += 1
        kept[n_kept] = end
        n_kept += 1
        anchor = end
        end = -1
    return n_kept, anchor, end, True


@njit(**JIT)
def _limit_sq(kappa_abs_per_m, v_max_sq, a_lat_max_mps2, turn_rate_max_radps):
    """speed_profile.speed_limit_sq of one curvature, operation for operation."""
    inverse = 1.0 / max(kappa_abs_per_m, 1e-300) if kappa_abs_per_m > 0.0 else np.inf
    lateral = a_lat_max_mps2 * inverse
    turn = turn_rate_max_radps * inverse
    turn = turn * turn
    inner = lateral if lateral < turn else turn
    return v_max_sq if v_max_sq < inner else inner


@njit(**JIT)
def max_speed_sq(kappa_abs_per_m, interval_m, stop, v_max_sq, a_lat_max_mps2, turn_rate_max_radps, a_lon_max_mps2):
    """The executor's default speed profile: b = v^2 at the samples from the curvature limits
    (0 at stops), by speed_profile.forward_backward's passes (its running sums and minima in the
    same order, np.clip's comparisons)."""
    n = kappa_abs_per_m.shape[0]
    b_max = np.empty(n)
    for i in range(n):
        b_max[i] = 0.0 if stop[i] else _limit_sq(kappa_abs_per_m[i], v_max_sq, a_lat_max_mps2, turn_rate_max_radps)
    two_a = 2.0 * a_lon_max_mps2
    forward_sum = np.empty(n)
    forward_sum[0] = 0.0
    for i in range(n - 1):
        reach = two_a * interval_m[i]
        forward_sum[i + 1] = reach if i == 0 else forward_sum[i] + reach
    forward = np.empty(n)
    running = np.inf
    for i in range(n):
        slack = b_max[i] - forward_sum[i]
        running = slack if i == 0 or slack < running else running
        forward[i] = forward_sum[i] + running
    b = np.empty(n)
    total = forward_sum[n - 1]
    for i in range(n - 1, -1, -1):
        backward_sum = total - forward_sum[i]
        slack = b_max[i] - backward_sum
        running = slack if i == n - 1 or slack < running else running
        value = backward_sum + running
        value = forward[i] if forward[i] < value else value
        value = value if value > 0.0 else 0.0
        b[i] = value if value < b_max[i] else b_max[i]
    return b


@njit(**JIT)
def timed_trajectory(x_m, y_m, heading_rad, kappa_abs_per_m, interval_m, curvature_per_m, gear, stop, b,
                     v_max_sq, a_lat_max_mps2, turn_rate_max_radps, a_lon_max_mps2, power_base_w, c_vel, c_acc):
    """The executor's trajectory from the samples and the optimal b = v^2 at them.

    Over interval i (length ds_i, the segment's own limit b_cap_i) the fastest motion is
    b(x) = min(b_cap_i, b_i + 2 a x, b_{i+1} + 2 a (ds_i - x)): accelerate, cruise, decelerate.
    Interpolating b linearly between samples would be feasible but slower wherever a switch falls
    inside an interval, so the switches are inserted as
    samples (skipping those within max(1e-6 ds_i, 1e-9 m) of an interval end), which makes the
    trajectory the exact optimum of the continuous problem on the sampled geometry (the
    forward-backward values at the samples are exact for it too, the limit at each join being the
    stricter of its two segments). Then times dt = 2 ds / (v_i + v_{i+1}), signed speeds,
    accelerations and the energy integral, with the expressions and running sums of the numpy
    pipeline (tests/references/executor.py). Returns (t_s, x_m, y_m, heading_rad, v_mps, a_mps2,
    energy_wh)."""
    n_int = interval_m.shape[0]
    two_a = 2.0 * a_lon_max_mps2
    kink_index = np.empty(2 * n_int, np.int64)
    kink_offset = np.empty(2 * n_int)
    kink_b = np.empty(2 * n_int)
    m = 0
    for i in range(n_int):
        length = interval_m[i]
        b_cap = _limit_sq(abs(curvature_per_m[i]), v_max_sq, a_lat_max_mps2, turn_rate_max_radps)
        rise = 0.5 * (b[i] + b[i + 1] + two_a * length)
        peak = b_cap if b_cap < rise else rise
        x_up = (peak - b[i]) / two_a
        x_down = length - (peak - b[i + 1]) / two_a
        margin = 1e-6 * length
        margin = margin if margin > 1e-9 else 1e-9
        up = (x_up > margin) and (x_up < length - margin)
        down = (x_down > margin) and (x_down < length - margin) and ((not up) or (x_down > x_up + margin))
        if up:  # an up-switch precedes a down-switch in the same interval (x_down > x_up + margin)
            kink_index[m], kink_offset[m], kink_b[m] = i, x_up, peak
            m += 1
        if down:
            kink_index[m], kink_offset[m], kink_b[m] = i, x_down, peak
            m += 1
    if m > 0:
        x_m, y_m, heading_rad, kappa_abs_per_m, interval_m, curvature_per_m, gear, stop = insert_samples(
            x_m, y_m, heading_rad, kappa_abs_per_m, interval_m, curvature_per_m, gear, stop,
            kink_index[:m], kink_offset[:m])
    n = x_m.shape[0]
    speed = np.empty(n)
    k = 0
    at = 0
    for i in range(b.shape[0]):
        speed[at] = math.sqrt(b[i])  # correctly rounded, as numpy's
        at += 1
        while k < m and kink_index[k] == i:
            speed[at] = math.sqrt(kink_b[k])
            at += 1
            k += 1
    t_s, v_mps, a_mps2, energy_wh = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    t_s[0] = 0.0
    energy_wh[0] = 0.0
    v_mps[0] = speed[0] * gear[0]
    a_mps2[n - 1] = 0.0
    time_s, energy_j = 0.0, 0.0
    for i in range(n - 1):
        v0, v1 = speed[i], speed[i + 1]
        dt = 2.0 * interval_m[i] / (v0 + v1)
        step_j = (power_base_w * dt + c_vel * dt * (v0 * v0 + v0 * v1 + v1 * v1) / 3.0
                  + c_acc * abs(v1 - v0))
        time_s = dt if i == 0 else time_s + dt
        energy_j = step_j if i == 0 else energy_j + step_j
        t_s[i + 1] = time_s
        energy_wh[i + 1] = energy_j
        v_mps[i + 1] = v1 * gear[min(i + 1, n - 2)]
        a_mps2[i] = (v_mps[i + 1] - v_mps[i]) / dt
    for i in range(n):
        energy_wh[i] = energy_wh[i] / _J_PER_WH
    return t_s, x_m, y_m, heading_rad, v_mps, a_mps2, energy_wh


@njit(**JIT)
def waypoint_poses(points, towards_next):
    """executor.waypoint_poses on the points (k, 2) (start first), element for element: consecutive
    points closer than 1e-9 m dropped, then the heading of each (bisector, or towards the next)."""
    n = points.shape[0]
    keep = np.zeros(n, np.bool_)
    keep[0] = True
    k = 1
    for i in range(1, n):
        keep[i] = math.hypot(points[i, 0] - points[i - 1, 0], points[i, 1] - points[i - 1, 1]) > _SAME_POINT_M
        k += keep[i]
    poses = np.empty((k, 3))  # the kept points copied by a loop (a mask gather and a slice
    j = 0                     # assignment would each compile numba's shape-error formatting)
    for i in range(n):
        if keep[i]:
            poses[j, 0], poses[j, 1] = points[i, 0], points[i, 1]
            j += 1
    if k == 1:
        poses[0, 2] = 0.0
        return poses
    dx, dy = np.empty(k - 1), np.empty(k - 1)
    for i in range(k - 1):
        sx, sy = poses[i + 1, 0] - poses[i, 0], poses[i + 1, 1] - poses[i, 1]
        length = math.hypot(sx, sy)
        dx[i], dy[i] = sx / length, sy / length
    for i in range(k):
        in_x, in_y = (dx[0], dy[0]) if i == 0 else (dx[i - 1], dy[i - 1])  # the start arrives along its first leg
        out_x, out_y = (dx[k - 2], dy[k - 2]) if i == k - 1 else (dx[i], dy[i])
        if towards_next:
            cx, cy = out_x, out_y
        else:
            cx, cy = in_x + out_x, in_y + out_y
            if math.hypot(cx, cy) < 1e-9:  # exact reversal: keep the incoming direction
                cx, cy = in_x, in_y
        poses[i, 2] = math.atan2(cy, cx)
    return poses
