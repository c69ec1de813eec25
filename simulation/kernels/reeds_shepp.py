"""Shortest Reeds-Shepp words and chain sampling, one pose pair at a time (the executor's geometry).

Same arithmetic as the reference's array program (tests/references/reeds_shepp.py): every word
formula does the operations of Reeds-Shepp 8.1-8.11 in the order its numpy expressions do;
``sin``/``cos``/``atan2``/``asin``/``acos``/``sqrt`` and ``hypot`` are the libm functions numpy's
float64 ufuncs call (``np.hypot`` is libm ``hypot``, not CPython's ``math.hypot``); the wrap to
[-pi, pi) is numpy's float remainder (``fmod`` plus its sign fix); ``sinc`` is numpy's
(``sin(pi t) / (pi t)``, ``eps`` at 0); the five-slot sums run left to right from 0.0 as numpy's
row sums of (n, 5) arrays do; ``rint`` rounds half to even as ``np.round`` does. Ties between
words go to the first candidate in the reference's order.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulation.kernels import JIT

MAX_SEGMENTS = 5
_PI = np.pi
_TWO_PI = 2.0 * np.pi
_HALF_PI = 0.5 * np.pi
_SINC_EPS = float(np.finfo(np.float64).eps)
# Sign tolerance of the word formulas (in units of r): keeps words whose degenerate
# segment came out as -1e-15 instead of 0.
_SIGN_TOL = 1e-10
# Segments shorter than this (in metres) are dropped when sampling: they are round-off of a
# zero-length segment (seen up to ~5e-8 m near degenerate words), and keeping them would put
# near-duplicate samples and spurious cusps at joins. Dropping one leaves a gap <= 1 um.
ZERO_LENGTH_M = 1e-6
# Base words in candidate order: steering of each slot (+1 left, 0 straight, -1 right), number of
# segments, and whether the reversed reading is a distinct family.
_BASE_STEER = np.array([[1, 0, 1, 0, 0], [1, 0, -1, 0, 0], [1, -1, 1, 0, 0], [1, -1, 1, -1, 0],
                        [1, -1, 1, -1, 0], [1, -1, 0, 1, 0], [1, -1, 0, -1, 0], [1, -1, 0, 1, -1]], dtype=np.int8)
_BASE_SEGMENTS = np.array([3, 3, 3, 4, 4, 4, 4, 5], dtype=np.int64)
_BASE_BACKWARDS = np.array([False, False, True, False, False, True, True, False])


@njit(**JIT)
def mod2pi(angle):
    """``(angle + pi) % (2 pi) - pi`` with numpy's float remainder (result has the divisor's sign)."""
    a = angle + _PI
    m = np.fmod(a, _TWO_PI)
    if m != 0.0:
        if m < 0.0:
            m += _TWO_PI
    else:
        m = 0.0
    return m - _PI


@njit(**JIT)
def _tau_omega(u, v, xi, eta, phi):
    """Auxiliary angles of the C C|C C words (Reeds-Shepp 8.7, 8.8)."""
    delta = mod2pi(u - v)
    sin_u, cos_u, cos_delta = math.sin(u), math.cos(u), math.cos(delta)
    a = sin_u - math.sin(delta)
    b = cos_u - cos_delta - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (cos_delta - math.cos(v) - cos_u) + 3.0
    tau = mod2pi(t1 + _PI) if t2 < 0.0 else mod2pi(t1)
    omega = mod2pi(tau - u + v - phi)
    return tau, omega


@njit(**JIT)
def _base_word(base, phi, ax, ay, rho_a, theta_a, bx, by, rho_b, best, out):
    """Signed slot lengths of base word ``base`` (units of r) into ``out`` (5,) and whether it is
    valid, for the goal (x, y, phi) given by its two circle-centre offsets: A = (x - sin phi,
    y - 1 + cos phi) with its polar form (rho_a, theta_a), and B = (x + sin phi, y - 1 - cos phi)
    with its length rho_b (NaN where no word of this reading needs it). A word returns early,
    leaving ``out`` unset, when its first validity condition fails or when it cannot be shorter
    than ``best``: its total (a float sum of non-negative slots, monotone in each) is at least the
    same sum with the slots not yet computed set to 0."""
    tol = _SIGN_TOL
    out[3] = 0.0
    out[4] = 0.0
    if base == 0:  # 8.1 L+ S+ L+
        u, t = rho_a, theta_a
        v = mod2pi(phi - t)
        out[0], out[1], out[2] = t, u, v
        return (t >= -tol) and (v >= -tol)
    if base == 1:  # 8.2 L+ S+ R+
        rho_sq = rho_b * rho_b
        if not rho_sq >= 4.0:
            return False
        u = math.sqrt(max(rho_sq - 4.0, 0.0))
        if u >= best:
            return False
        t = mod2pi(math.atan2(by, bx) + math.atan2(2.0, u))
        v = mod2pi(t - phi)
        out[0], out[1], out[2] = t, u, v
        return (t >= -tol) and (v >= -tol)
    if base == 2:  # 8.3 L+ R- L
        if not rho_a <= 4.0:
            return False
        u = -2.0 * math.asin(min(rho_a / 4.0, 1.0))
        t = mod2pi(theta_a + 0.5 * u + _PI)
        v = mod2pi(phi - t + u)
        out[0], out[1], out[2] = t, u, v
        return (t >= -tol) and (u <= tol)
    if base == 3:  # 8.7 L+ R+ L- R-
        rho = 0.25 * (2.0 + rho_b)
        if not rho <= 1.0:
            return False
        u = math.acos(min(rho, 1.0))
        t, v = _tau_omega(u, -u, bx, by, phi)
        out[0], out[1], out[2], out[3] = t, u, -u, v
        return (t >= -tol) and (v <= tol)
    if base == 4:  # 8.8 L+ R- L- R+
        rho = (20.0 - bx * bx - by * by) / 16.0
        if not ((rho >= 0.0) and (rho <= 1.0)):
            return False
        u = -math.acos(min(max(rho, -1.0), 1.0))
        t, v = _tau_omega(u, u, bx, by, phi)
        out[0], out[1], out[2], out[3] = t, u, u, v
        return (u >= -_HALF_PI) and (t >= -tol) and (v >= -tol)
    if base == 5:  # 8.9 L+ R-(pi/2) S- L-
        if not rho_a >= 2.0:
            return False
        r = math.sqrt(max(rho_a * rho_a - 4.0, 0.0))
        u = 2.0 - r
        if _HALF_PI + abs(u) >= best:
            return False
        t = mod2pi(theta_a + math.atan2(r, -2.0))
        v = mod2pi(phi - _HALF_PI - t)
        out[0], out[1], out[2], out[3] = t, -_HALF_PI, u, v
        return (t >= -tol) and (u <= tol) and (v <= tol)
    if base == 6:  # 8.10 L+ R-(pi/2) S- R-
        gx, gy = -by, bx
        rho = math.hypot(gx, gy)
        if not rho >= 2.0:
            return False
        u = 2.0 - rho
        if _HALF_PI + abs(u) >= best:
            return False
        t = math.atan2(gy, gx)
        v = mod2pi(t + _HALF_PI - phi)
        out[0], out[1], out[2], out[3] = t, -_HALF_PI, u, v
        return (t >= -tol) and (u <= tol) and (v <= tol)
    # 8.11 L+ R-(pi/2) S- L-(pi/2) R+
    if not rho_b >= 2.0:
        return False
    u = 4.0 - math.sqrt(max(rho_b * rho_b - 4.0, 0.0))
    if _HALF_PI + abs(u) + _HALF_PI >= best:
        return False
    t = mod2pi(math.atan2((4.0 - u) * bx - 2.0 * by, -2.0 * bx + (u - 4.0) * by))
    v = mod2pi(t - phi)
    out[0], out[1], out[2], out[3], out[4] = t, -_HALF_PI, u, -_HALF_PI, v
    return (u <= tol) and (t >= -tol) and (v >= -tol)


@njit(**JIT)
def _shortest_word(x, y, phi, steer_out, length_out):
    """Shortest of the 44 candidate words for the relative goal (x, y, phi) (units of r) into the
    (5,) rows ``steer_out`` / ``length_out``; False when no word is valid.

    The goal of each of the 8 symmetry transforms (reading, timeflip, reflect) and its circle-centre
    offsets are computed once and shared by the words (the reference recomputed them per word
    from the same inputs, so the values are the same)."""
    sin_phi, cos_phi = math.sin(phi), math.cos(phi)
    sin_neg, cos_neg = math.sin(-phi), math.cos(-phi)
    x_back = x * cos_phi + y * sin_phi
    y_back = x * sin_phi - y * cos_phi
    # per transform k = 4 reading + 2 timeflip + reflect
    t_phi, t_ax, t_ay, t_rho_a, t_theta_a = np.empty(8), np.empty(8), np.empty(8), np.empty(8), np.empty(8)
    t_bx, t_by, t_rho_b = np.empty(8), np.empty(8), np.empty(8)
    for k in range(8):
        gx, gy = (x_back, y_back) if k >= 4 else (x, y)
        timeflip, reflect = (k >> 1) & 1 == 1, k & 1 == 1
        sx = -gx if timeflip else gx
        sy = -gy if reflect else gy
        same = timeflip == reflect
        sphi = phi if same else -phi
        s, c = (sin_phi, cos_phi) if same else (sin_neg, cos_neg)
        ax, ay = sx - s, sy - 1.0 + c
        t_phi[k], t_ax[k], t_ay[k] = sphi, ax, ay
        t_rho_a[k], t_theta_a[k] = math.hypot(ax, ay), math.atan2(ay, ax)
        bx, by = sx + s, sy - 1.0 - c
        t_bx[k], t_by[k] = bx, by
        t_rho_b[k] = math.hypot(bx, by) if k < 4 else np.nan  # words read backwards never use it
    raw = np.empty(MAX_SEGMENTS)
    slot = np.empty(MAX_SEGMENTS)
    best = np.inf
    found = False
    for base in range(8):
        n_seg = _BASE_SEGMENTS[base]
        for reading in range(2 if _BASE_BACKWARDS[base] else 1):
            backwards = reading == 1
            for timeflip in (False, True):
                for reflect in (False, True):
                    k = 4 * reading + 2 * timeflip + reflect
                    if not _base_word(base, t_phi[k], t_ax[k], t_ay[k], t_rho_a[k], t_theta_a[k], t_bx[k], t_by[k],
                                      t_rho_b[k], best, raw):
                        continue
                    for q in range(MAX_SEGMENTS):
                        slot[q] = 0.0
                    for q in range(n_seg):
                        value = -raw[q] if timeflip else raw[q]
                        slot[n_seg - 1 - q if backwards else q] = value
                    total = 0.0
                    for q in range(MAX_SEGMENTS):
                        total += abs(slot[q])
                    if total < best:
                        best = total
                        found = True
                        for q in range(MAX_SEGMENTS):
                            length_out[q] = slot[q]
                            steer_out[q] = 0
                        for q in range(n_seg):
                            steer = -_BASE_STEER[base, q] if reflect else _BASE_STEER[base, q]
                            steer_out[n_seg - 1 - q if backwards else q] = steer
    return found


@njit(**JIT)
def shortest_paths(start_poses, end_poses, radius_m):
    """Steering (n, 5) int8 and signed lengths (n, 5) in metres of the shortest path of each pose
    pair; ``ok`` False when some pair matched no word (non-finite pose)."""
    n = start_poses.shape[0]
    steer = np.zeros((n, MAX_SEGMENTS), dtype=np.int8)
    length_m = np.zeros((n, MAX_SEGMENTS))
    ok = True
    for i in range(n):
        dx = end_poses[i, 0] - start_poses[i, 0]
        dy = end_poses[i, 1] - start_poses[i, 1]
        c, s = math.cos(start_poses[i, 2]), math.sin(start_poses[i, 2])
        rel_x = c * dx + s * dy
        rel_y = -s * dx + c * dy
        phi = mod2pi(end_poses[i, 2] - start_poses[i, 2])
        if not _shortest_word(rel_x / radius_m, rel_y / radius_m, phi, steer[i], length_m[i]):
            ok = False
        for k in range(MAX_SEGMENTS):
            length_m[i, k] = length_m[i, k] * radius_m
    return steer, length_m, ok


@njit(**JIT)
def _advance(x, y, heading, curvature, signed_length):
    """Pose after driving ``signed_length`` at constant curvature (chord form, numpy's sinc)."""
    dtheta = curvature * signed_length
    t = _PI * (dtheta / _TWO_PI)
    if t == 0.0:
        t = _SINC_EPS
    chord = signed_length * (math.sin(t) / t)
    mid = heading + 0.5 * dtheta
    return x + chord * math.cos(mid), y + chord * math.sin(mid), heading + dtheta


@njit(**JIT)
def sample_chain(poses, radius_m, ds_m):
    """Samples of the chain of shortest paths through ``poses`` (K, 3), as reeds_shepp.sample_chain
    documents: (x, y, heading, kappa_abs, interval, curvature, gear, stop, status) with status 0
    ok, 1 no word matched a pair, 2 every segment shorter than ZERO_LENGTH_M."""
    n_pairs = poses.shape[0] - 1
    steer, length_m, ok = shortest_paths(poses[:-1], poses[1:], radius_m)
    empty_f = np.empty(0)
    if not ok:
        return empty_f, empty_f, empty_f, empty_f, empty_f, empty_f, np.empty(0, np.int8), np.empty(0, np.bool_), 1
    curvature = np.empty((n_pairs, MAX_SEGMENTS))
    for i in range(n_pairs):
        for k in range(MAX_SEGMENTS):
            curvature[i, k] = steer[i, k] / radius_m

    # Start pose of every kept segment, headings made continuous across waypoints.
    n_seg = 0
    for i in range(n_pairs):
        for k in range(MAX_SEGMENTS):
            if abs(length_m[i, k]) > ZERO_LENGTH_M:
                n_seg += 1
    if n_seg == 0:
        return empty_f, empty_f, empty_f, empty_f, empty_f, empty_f, np.empty(0, np.int8), np.empty(0, np.bool_), 2
    seg_x, seg_y, seg_h = np.empty(n_seg), np.empty(n_seg), np.empty(n_seg)
    seg_len, seg_curv = np.empty(n_seg), np.empty(n_seg)
    seg_n = np.empty(n_seg, np.int64)
    turns_before = 0.0  # whole turns of the pairs before this one (the reference's cumsum, shifted)
    turns_sum = 0.0
    j = 0
    total_samples = 1
    for i in range(n_pairs):
        turn = 0.0
        for k in range(MAX_SEGMENTS):
            turn += curvature[i, k] * length_m[i, k]
        whole_turns = np.rint((poses[i, 2] + turn - poses[i + 1, 2]) / _TWO_PI)
        x, y, h = poses[i, 0], poses[i, 1], poses[i, 2] + _TWO_PI * turns_before
        turns_sum = whole_turns if i == 0 else turns_sum + whole_turns  # cumsum starts at its first term
        turns_before = turns_sum
        for k in range(MAX_SEGMENTS):
            if abs(length_m[i, k]) > ZERO_LENGTH_M:
                length = length_m[i, k]
                curv = curvature[i, k]
                seg_x[j], seg_y[j], seg_h[j] = x, y, h
                seg_len[j], seg_curv[j] = length, curv
                n_int = max(math.ceil(abs(length) / ds_m - 1e-12), math.ceil(abs(length * curv) / _HALF_PI - 1e-12))
                seg_n[j] = max(2, n_int)
                total_samples += seg_n[j]
                j += 1
            x, y, h = _advance(x, y, h, curvature[i, k], length_m[i, k])

    x_out, y_out, h_out = np.empty(total_samples), np.empty(total_samples), np.empty(total_samples)
    kappa = np.empty(total_samples)
    interval = np.empty(total_samples - 1)
    curv_out = np.empty(total_samples - 1)
    gear = np.empty(total_samples - 1, np.int8)
    stop = np.zeros(total_samples, np.bool_)
    stop[0] = True
    stop[total_samples - 1] = True
    at = 0
    for j in range(n_seg):
        n_int = seg_n[j]
        length, curv = seg_len[j], seg_curv[j]
        step_m = abs(length) / n_int
        g = 1 if length > 0.0 else -1
        kappa_abs = abs(curv)
        straight = curv == 0.0 and seg_h[j] != 0.0
        if straight:  # dtheta is +-0, so mid = heading exactly and sinc = sin(eps) / eps: one cos, sin
            cos_h, sin_h = math.cos(seg_h[j]), math.sin(seg_h[j])
            sinc_zero = math.sin(_SINC_EPS) / _SINC_EPS
        for q in range(n_int):
            d = (q / n_int) * length
            if straight:
                chord = d * sinc_zero
                x_out[at + q], y_out[at + q], h_out[at + q] = (seg_x[j] + chord * cos_h, seg_y[j] + chord * sin_h,
                                                               seg_h[j] + curv * d)
            else:
                x_out[at + q], y_out[at + q], h_out[at + q] = _advance(seg_x[j], seg_y[j], seg_h[j], curv, d)
            kappa[at + q] = kappa_abs
            interval[at + q] = step_m
            curv_out[at + q] = curv
            gear[at + q] = g
        if j > 0:
            kappa[at] = max(kappa_abs, abs(seg_curv[j - 1]))
            if (seg_len[j - 1] > 0.0) != (length > 0.0):
                stop[at] = True
        at += n_int
    last = n_seg - 1
    x_out[at], y_out[at], h_out[at] = _advance(seg_x[last], seg_y[last], seg_h[last], seg_curv[last], seg_len[last])
    kappa[at] = abs(seg_curv[last])
    return x_out, y_out, h_out, kappa, interval, curv_out, gear, stop, 0


@njit(**JIT)
def insert_samples(x_m, y_m, heading_rad, kappa_abs_per_m, interval_m, curvature_per_m, gear, stop,
                   interval_index, offset_m):
    """The sample arrays with extra samples at ``offset_m`` into the intervals ``interval_index``
    (sorted along the path), as reeds_shepp.insert_samples documents; the new intervals are the
    differences of the local offsets, as the reference computed them."""
    n, m = x_m.shape[0], interval_index.shape[0]
    total = n + m
    x_out, y_out, h_out, kappa_out = np.empty(total), np.empty(total), np.empty(total), np.empty(total)
    interval_out, curv_out = np.empty(total - 1), np.empty(total - 1)
    gear_out = np.empty(total - 1, np.int8)
    stop_out = np.zeros(total, np.bool_)
    j = 0
    at = 0
    for i in range(n):
        x_out[at], y_out[at], h_out[at] = x_m[i], y_m[i], heading_rad[i]
        kappa_out[at] = kappa_abs_per_m[i]
        stop_out[at] = stop[i]
        if i == n - 1:
            break
        curv, g = curvature_per_m[i], gear[i]
        local_m = 0.0
        while j < m and interval_index[j] == i:
            interval_out[at], curv_out[at], gear_out[at] = offset_m[j] - local_m, curv, g
            at += 1
            x_out[at], y_out[at], h_out[at] = _advance(x_m[i], y_m[i], heading_rad[i], curv, g * offset_m[j])
            kappa_out[at] = abs(curv)
            local_m = offset_m[j]
            j += 1
        interval_out[at], curv_out[at], gear_out[at] = interval_m[i] - local_m, curv, g
        at += 1
    return x_out, y_out, h_out, kappa_out, interval_out, curv_out, gear_out, stop_out
