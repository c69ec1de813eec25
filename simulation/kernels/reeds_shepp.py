"""Shortest Reeds-Shepp words and chain sampling, one pose pair at a time (the executor's geometry).

Same arithmetic as the array program these loops replaced (kept as the reference in
tests/test_reeds_shepp_kernel.py): every word formula does the operations of Reeds-Shepp 8.1-8.11 in
the order the numpy expressions did; ``sin``/``cos``/``atan2``/``asin``/``acos``/``sqrt`` and
``hypot`` are the libm functions numpy's float64 ufuncs call (``np.hypot`` is libm ``hypot``, not
CPython's ``math.hypot``); the wrap to [-pi, pi) is numpy's float remainder (``fmod`` plus its sign
fix); ``sinc`` is numpy's (``sin(pi t) / (pi t)``, ``eps`` at 0); the five-slot sums run left to right
from 0.0 as numpy's row sums of (n, 5) arrays do; ``rint`` rounds half to even as ``np.round`` does.
Ties between words go to the first candidate in the reference's order.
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
    delta = mod2pi(u - v)
    a = math.sin(u) - math.sin(delta)
    b = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = mod2pi(t1 + _PI) if t2 < 0.0 else mod2pi(t1)
    omega = mod2pi(tau - u + v - phi)
    return tau, omega


@njit(**JIT)
def _base_word(base, x, y, phi, out):
    """Signed slot lengths of base word ``base`` (units of r) into ``out`` (5,); whether it is valid."""
    tol = _SIGN_TOL
    out[3] = 0.0
    out[4] = 0.0
    if base == 0:  # 8.1 L+ S+ L+
        gx, gy = x - math.sin(phi), y - 1.0 + math.cos(phi)
        u, t = math.hypot(gx, gy), math.atan2(gy, gx)
        v = mod2pi(phi - t)
        out[0], out[1], out[2] = t, u, v
        return (t >= -tol) and (v >= -tol)
    if base == 1:  # 8.2 L+ S+ R+
        gx, gy = x + math.sin(phi), y - 1.0 - math.cos(phi)
        rho, t1 = math.hypot(gx, gy), math.atan2(gy, gx)
        rho_sq = rho * rho
        u = math.sqrt(max(rho_sq - 4.0, 0.0))
        t = mod2pi(t1 + math.atan2(2.0, u))
        v = mod2pi(t - phi)
        out[0], out[1], out[2] = t, u, v
        return (rho_sq >= 4.0) and (t >= -tol) and (v >= -tol)
    if base == 2:  # 8.3 L+ R- L
        gx, gy = x - math.sin(phi), y - 1.0 + math.cos(phi)
        rho, theta = math.hypot(gx, gy), math.atan2(gy, gx)
        u = -2.0 * math.asin(min(rho / 4.0, 1.0))
        t = mod2pi(theta + 0.5 * u + _PI)
        v = mod2pi(phi - t + u)
        out[0], out[1], out[2] = t, u, v
        return (rho <= 4.0) and (t >= -tol) and (u <= tol)
    if base == 3:  # 8.7 L+ R+ L- R-
        xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
        rho = 0.25 * (2.0 + math.hypot(xi, eta))
        u = math.acos(min(rho, 1.0))
        t, v = _tau_omega(u, -u, xi, eta, phi)
        out[0], out[1], out[2], out[3] = t, u, -u, v
        return (rho <= 1.0) and (t >= -tol) and (v <= tol)
    if base == 4:  # 8.8 L+ R- L- R+
        xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
        rho = (20.0 - xi * xi - eta * eta) / 16.0
        u = -math.acos(min(max(rho, -1.0), 1.0))
        t, v = _tau_omega(u, u, xi, eta, phi)
        out[0], out[1], out[2], out[3] = t, u, u, v
        return (rho >= 0.0) and (rho <= 1.0) and (u >= -_HALF_PI) and (t >= -tol) and (v >= -tol)
    if base == 5:  # 8.9 L+ R-(pi/2) S- L-
        gx, gy = x - math.sin(phi), y - 1.0 + math.cos(phi)
        rho, theta = math.hypot(gx, gy), math.atan2(gy, gx)
        r = math.sqrt(max(rho * rho - 4.0, 0.0))
        u = 2.0 - r
        t = mod2pi(theta + math.atan2(r, -2.0))
        v = mod2pi(phi - _HALF_PI - t)
        out[0], out[1], out[2], out[3] = t, -_HALF_PI, u, v
        return (rho >= 2.0) and (t >= -tol) and (u <= tol) and (v <= tol)
    if base == 6:  # 8.10 L+ R-(pi/2) S- R-
        gx, gy = -(y - 1.0 - math.cos(phi)), x + math.sin(phi)
        rho, theta = math.hypot(gx, gy), math.atan2(gy, gx)
        t = theta
        u = 2.0 - rho
        v = mod2pi(t + _HALF_PI - phi)
        out[0], out[1], out[2], out[3] = t, -_HALF_PI, u, v
        return (rho >= 2.0) and (t >= -tol) and (u <= tol) and (v <= tol)
    # 8.11 L+ R-(pi/2) S- L-(pi/2) R+
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = math.hypot(xi, eta)
    u = 4.0 - math.sqrt(max(rho * rho - 4.0, 0.0))
    t = mod2pi(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
    v = mod2pi(t - phi)
    out[0], out[1], out[2], out[3], out[4] = t, -_HALF_PI, u, -_HALF_PI, v
    return (rho >= 2.0) and (u <= tol) and (t >= -tol) and (v >= -tol)


@njit(**JIT)
def _shortest_word(x, y, phi, steer_out, length_out):
    """Shortest of the 44 candidate words for the relative goal (x, y, phi) (units of r) into the
    (5,) rows ``steer_out`` / ``length_out``; False when no word is valid."""
    cos_phi, sin_phi = math.cos(phi), math.sin(phi)
    x_back = x * cos_phi + y * sin_phi
    y_back = x * sin_phi - y * cos_phi
    raw = np.empty(MAX_SEGMENTS)
    slot = np.empty(MAX_SEGMENTS)
    best = np.inf
    found = False
    for base in range(8):
        n_seg = _BASE_SEGMENTS[base]
        for reading in range(2 if _BASE_BACKWARDS[base] else 1):
            backwards = reading == 1
            gx, gy = (x_back, y_back) if backwards else (x, y)
            for timeflip in (False, True):
                for reflect in (False, True):
                    sx = -gx if timeflip else gx
                    sy = -gy if reflect else gy
                    sphi = phi if timeflip == reflect else -phi
                    valid = _base_word(base, sx, sy, sphi, raw)
                    for k in range(MAX_SEGMENTS):
                        slot[k] = 0.0
                    for k in range(n_seg):
                        value = -raw[k] if timeflip else raw[k]
                        slot[n_seg - 1 - k if backwards else k] = value
                    total = 0.0
                    for k in range(MAX_SEGMENTS):
                        total += abs(slot[k])
                    if valid and total < best:
                        best = total
                        found = True
                        for k in range(MAX_SEGMENTS):
                            length_out[k] = slot[k]
                            steer_out[k] = 0
                        for k in range(n_seg):
                            s = -_BASE_STEER[base, k] if reflect else _BASE_STEER[base, k]
                            steer_out[n_seg - 1 - k if backwards else k] = s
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
        for q in range(n_int):
            x_out[at + q], y_out[at + q], h_out[at + q] = _advance(seg_x[j], seg_y[j], seg_h[j], curv,
                                                                   (q / n_int) * length)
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
