"""Compiled inner loops of the simulation (numba, ahead of use, cached on disk).

Why compiled: the stages these serve (the coverage raster's first-visit times, the ergodic
planner's steps) are loops over a few cells or basis functions per sample, repeated 10^4-10^5
times per run; as numpy array programs they pay for temporaries and index arrays many times the
work itself. Each kernel here does the same floating-point operations as the array program it
replaces (documented per kernel), in a fixed order, so its results do not depend on the CPU.

Reproducibility rules kept by every kernel:

* ``fastmath`` is off: no reassociation, no fused multiply-add contraction (LLVM fuses only
  when asked), so every operation is the IEEE one the source names, on any x86-64 or ARM CPU.
* No ``parallel``: reductions run in source order, the same on every run.
* No libm transcendental call (``exp``, ``sin``, ``cos``, ...) whose last bit depends on the CPU's
  instruction set (glibc and numpy pick SIMD/FMA variants at run time): only ``+ - * /``,
  ``sqrt`` (correctly rounded by IEEE 754), ``floor``/``ceil``, comparisons; the ergodic kernel
  evaluates its cosines with :func:`cos_sin`, a fixed polynomial.

Numba compiles each kernel once per machine (``cache=True`` writes the machine code beside this
file, or under ``NUMBA_CACHE_DIR`` when that folder is read-only) and this module is imported only
by the functions that run a kernel, so commands that do not simulate never load numba.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


# --------------------------------------------------------------------------------------------
# Coverage raster: first sample whose disk contains each cell centre, then the entry time
# --------------------------------------------------------------------------------------------
@njit(**_JIT)
def resample_path(t_s, x_m, y_m, max_step_m, tol_m, time_tol_s):
    """The path as the coverage raster samples it: densified, then thinned (both O(n)).

    Densify: each chord of length ``seg`` is cut into ``max(1, ceil(seg / max_step_m - 1e-12))``
    equal pieces, time linear in distance along it. Thin: every odd sample i goes if it lies
    within ``tol_m`` of the chord (i-1, i+1), that chord is at most ``max_step_m`` long, and its
    time is within ``time_tol_s`` of linear-in-distance timing along the chord; only odd samples
    are candidates, so two neighbours are never both dropped and each dropped point's deviation
    is measured against the chord that replaces it. The operations are those of the array
    version this replaced (``hypot`` from the C library, as numpy's), results bit-identical.
    """
    n = len(t_s)
    pieces = np.empty(max(n - 1, 0), dtype=np.int64)
    total = 1
    for i in range(n - 1):
        seg_m = math.hypot(x_m[i + 1] - x_m[i], y_m[i + 1] - y_m[i])
        pieces[i] = max(1, math.ceil(seg_m / max_step_m - 1e-12))
        total += pieces[i]
    dt = np.empty(total)
    dx = np.empty(total)
    dy = np.empty(total)
    j = 0
    for i in range(n - 1):
        p = pieces[i]
        for f in range(p):
            frac = f / p
            dt[j] = t_s[i] + frac * (t_s[i + 1] - t_s[i])
            dx[j] = x_m[i] + frac * (x_m[i + 1] - x_m[i])
            dy[j] = y_m[i] + frac * (y_m[i + 1] - y_m[i])
            j += 1
    dt[j], dx[j], dy[j] = t_s[n - 1], x_m[n - 1], y_m[n - 1]
    if total < 3:
        return dt, dx, dy
    keep = np.ones(total, dtype=np.bool_)
    for m in range(1, total - 1, 2):
        cx, cy = dx[m + 1] - dx[m - 1], dy[m + 1] - dy[m - 1]
        px, py = dx[m] - dx[m - 1], dy[m] - dy[m - 1]
        chord_m = math.hypot(cx, cy)
        step_m = math.hypot(px, py)
        deviation_m = abs(cx * py - cy * px) / chord_m if chord_m > 0 else step_m
        along = step_m / (chord_m if chord_m > 0 else 1.0)
        lag_s = abs(dt[m] - dt[m - 1] - along * (dt[m + 1] - dt[m - 1]))
        if chord_m <= max_step_m and deviation_m <= tol_m and lag_s <= time_tol_s:
            keep[m] = False
    return dt[keep], dx[keep], dy[keep]


@njit(**_JIT)
def _sample_frame(x_m, y_m, k, reach_cw, radius_cw, ch, cw, n_rows, n_cols):
    """Sample k's base row (its clipped row index, as a float), its offset within that row and
    its centre, both in column units, clipped as in ``simulation.evaluator``'s array version."""
    base = min(max(math.floor(y_m[k] / ch), 0.0), n_rows - 1.0)
    sample_cw = min(max((y_m[k] - base * ch) / cw, -reach_cw), reach_cw)
    centre = min(max(x_m[k] / cw - 0.5, -radius_cw - 2.0), n_cols + radius_cw + 2.0)
    return base, sample_cw, centre


@njit(**_JIT)
def _row_interval(row_cw, sample_cw, centre, radius2_cw, n_cols):
    """Columns [lo, hi] of raster row ``row`` whose centres lie in a sample's disk (lo > hi: none).

    The same operations, in the same order, as the array version: ``row_cw``, the row's offset
    from the sample's base row in column units ``((row - base) + 0.5) ch / cw``, the half chord
    ``copysign(sqrt(|r^2 - dy^2|), r^2 - dy^2)``, then ``ceil``/``floor`` of the centre -+ it.
    """
    dy_cw = row_cw - sample_cw
    half2 = radius2_cw - dy_cw * dy_cw
    half = math.copysign(math.sqrt(abs(half2)), half2)
    lo = max(math.ceil(centre - half), 0)
    hi = min(math.floor(centre + half), n_cols - 1)
    return lo, hi


@njit(**_JIT)
def robot_first_visit(t_s, x_m, y_m, radius_m, max_step_m, n_rows, n_cols, ch, cw, best, first, claimed):
    """Lower ``best`` (flat, row-major raster of first-visit times) with one robot's samples.

    ``first`` (int32, the raster's size) and ``claimed`` (int64, twice its size) are workspaces
    the caller allocates once for all robots: ``first`` must hold -1 everywhere and is left so.

    First, for every cell, the first sample k whose disk contains its centre: sample k adds only
    the crescent ``disk_k minus disk_{k-1}``, row by row as the difference of two column
    intervals ``[lo, hi] minus [plo, phi]`` = ``[lo, min(hi, plo - 1)]`` and
    ``[max(lo, phi + 1), hi]`` (see :func:`_row_interval`; each sample's intervals are computed
    once and kept for its successor), and cells are claimed in increasing k, so the first claim
    is the minimum. Then each claimed cell whose chord start ``t_{k-1}`` is earlier than
    ``best`` gets its entry time on the chord (k-1, k): the smaller root s of
    ``|w - s d| = r``, ``t = t_{k-1} + s (t_k - t_{k-1})``. Samples must be at most
    ``max_step_m`` apart. Same operations as ``simulation.evaluator``'s former array version
    (results bit-identical). O(n r / ch + cells claimed).
    """
    n = len(x_m)
    half_rows = math.floor(radius_m / ch + 0.5)
    margin = math.ceil(max_step_m / ch)
    pad = half_rows + margin
    ch_over_cw = ch / cw
    radius_cw = radius_m / cw
    radius2_cw = radius_cw * radius_cw
    reach_cw = radius_cw + (pad + 2) * ch / cw
    width = 2 * half_rows + 1
    offsets_cw = np.empty(width)  # ((row - base) + 0.5) ch / cw for the disk's rows
    for i in range(width):
        offsets_cw[i] = ((i - half_rows) + 0.5) * ch_over_cw
    n_claimed = 0
    cur_lo = np.empty(width, dtype=np.int64)
    cur_hi = np.empty(width, dtype=np.int64)
    prev_lo = np.zeros(width, dtype=np.int64)
    prev_hi = np.full(width, -1, dtype=np.int64)  # sample 0 has no predecessor: an empty one
    prev_row0 = 0
    p_base, p_sample, p_centre = 0.0, 0.0, 0.0
    for k in range(n):
        base, sample_cw, centre = _sample_frame(x_m, y_m, k, reach_cw, radius_cw, ch, cw, n_rows, n_cols)
        row0 = int(base) - half_rows
        for i in range(width):
            lo, hi = _row_interval(offsets_cw[i], sample_cw, centre, radius2_cw, n_cols)
            cur_lo[i] = lo
            cur_hi[i] = hi
        for i in range(width):
            row = row0 + i
            lo, hi = cur_lo[i], cur_hi[i]
            if row < 0 or row >= n_rows or lo > hi:
                continue
            j = row - prev_row0
            if k == 0:
                plo, phi = 0, -1
            elif 0 <= j < width:
                plo, phi = prev_lo[j], prev_hi[j]
            else:  # a row beyond the predecessor's disk rows (the disk moved by a row or more)
                plo, phi = _row_interval(((row - p_base) + 0.5) * ch_over_cw, p_sample, p_centre, radius2_cw, n_cols)
            offset = row * n_cols
            for cell in range(offset + lo, offset + min(hi, plo - 1) + 1):
                if first[cell] < 0:
                    first[cell] = k
                    claimed[2 * n_claimed] = cell
                    claimed[2 * n_claimed + 1] = row  # kept: an integer division per cell costs more
                    n_claimed += 1
            for cell in range(offset + max(lo, phi + 1), offset + hi + 1):
                if first[cell] < 0:
                    first[cell] = k
                    claimed[2 * n_claimed] = cell
                    claimed[2 * n_claimed + 1] = row  # kept: an integer division per cell costs more
                    n_claimed += 1
        cur_lo, prev_lo = prev_lo, cur_lo
        cur_hi, prev_hi = prev_hi, cur_hi
        prev_row0 = row0
        p_base, p_sample, p_centre = base, sample_cw, centre
    r2 = radius_m * radius_m
    for c in range(n_claimed):
        cell = claimed[2 * c]
        row = claimed[2 * c + 1]
        k1 = int(first[cell])
        k0 = max(k1 - 1, 0)
        if not t_s[k0] < best[cell]:
            continue
        if k1 == 0:
            time_s = t_s[0]
        else:
            wx = ((cell - row * n_cols) + 0.5) * cw - x_m[k0]
            wy = (row + 0.5) * ch - y_m[k0]
            dx = x_m[k1] - x_m[k0]
            dy = y_m[k1] - y_m[k0]
            dd = dx * dx + dy * dy
            wd = wx * dx + wy * dy
            disc = max(wd * wd - dd * (wx * wx + wy * wy - r2), 0.0)
            s = min(max((wd - math.sqrt(disc)) / (dd if dd > 0 else 1.0), 0.0), 1.0)
            time_s = t_s[k0] + s * (t_s[k1] - t_s[k0])
        best[cell] = min(best[cell], time_s)
    for c in range(n_claimed):
        first[claimed[2 * c]] = -1


# --------------------------------------------------------------------------------------------
# Cosine and sine from + - * / only (the same bits on every CPU)
# --------------------------------------------------------------------------------------------
# pi/2 split as in fdlibm's argument reduction (PIO2_1 has 33 bits, so n * PIO2_1 is exact for |n| < 2^20)
_PIO2_1 = 1.57079632673412561417e00
_PIO2_1T = 6.07710050650619224932e-11
_INV_PIO2 = 6.36619772367581382433e-01
# minimax polynomials of sin and cos on [-pi/4, pi/4] (fdlibm's __kernel_sin / __kernel_cos)
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit(**_JIT)
def cos_sin(angle):
    """(cos(angle), sin(angle)) within about 1 ulp for |angle| < 10^5 rad, from IEEE + - * / only.

    Why not libm or numpy: their results' last bit depends on the CPU (SIMD and FMA variants
    chosen at run time), and the ergodic planner's feedback amplifies a last-bit difference into
    another trajectory. Reduction ``r = angle - n pi/2`` with pi/2 in two parts (Cody-Waite), then
    fdlibm's polynomials on |r| <= pi/4 and the quadrant n mod 4.
    """
    n = math.floor(angle * _INV_PIO2 + 0.5)
    r = (angle - n * _PIO2_1) - n * _PIO2_1T
    z = r * r
    s = r + z * r * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * (z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))))
    quadrant = int(n) & 3
    if quadrant == 0:
        return c, s
    if quadrant == 1:
        return -s, c
    if quadrant == 2:
        return -c, -s
    return s, -c


@njit(**_JIT)
def cosine_table(x, wavenumber_per_m, n, cos_out, sin_out):
    """``cos_out[k] = cos(k w x)``, ``sin_out[k] = sin(k w x)`` for k < n, by rotating by the
    angle ``w x`` (one :func:`cos_sin`, then 4 multiplies per k; the error grows about linearly
    in k, below 1e-14 for k <= 48)."""
    c1, s1 = cos_sin(x * wavenumber_per_m)
    c, s = 1.0, 0.0
    for k in range(n):
        cos_out[k] = c
        sin_out[k] = s
        c, s = c * c1 - s * s1, s * c1 + c * s1


@njit(**_JIT)
def mean_cosines(points, lengths, n_x, n_y):
    """``out[k, l]`` = mean over ``points`` (domain coordinates) of ``cos(k pi x / L1) cos(l pi y / L2)``,
    summed in point order."""
    out = np.zeros((n_x, n_y))
    cx, sx = np.empty(n_x), np.empty(n_x)
    cy, sy = np.empty(n_y), np.empty(n_y)
    for p in range(len(points)):
        cosine_table(points[p, 0], math.pi / lengths[0], n_x, cx, sx)
        cosine_table(points[p, 1], math.pi / lengths[1], n_y, cy, sy)
        for k in range(n_x):
            for m in range(n_y):
                out[k, m] += cx[k] * cy[m]
    return out / len(points)


@njit(**_JIT)
def _stamp(covered, cell_m, origin, radius_m, points_xy, lo):
    """Mark the raster cells whose centre lies within ``radius_m`` of a point (domain coordinates
    shifted by ``lo`` to world ones)."""
    n_i, n_j = covered.shape
    reach = math.ceil(radius_m / cell_m) + 1
    r2 = (radius_m / cell_m) ** 2
    for p in range(len(points_xy)):
        lx = (points_xy[p, 0] + lo[0] - origin[0]) / cell_m
        ly = (points_xy[p, 1] + lo[1] - origin[1]) / cell_m
        i0, j0 = math.floor(lx), math.floor(ly)
        for i in range(max(i0 - reach, 0), min(i0 + reach + 1, n_i)):
            dx = i + 0.5 - lx
            for j in range(max(j0 - reach, 0), min(j0 + reach + 1, n_j)):
                dy = j + 0.5 - ly
                if dx * dx + dy * dy <= r2:
                    covered[i, j] = True


@njit(**_JIT)
def smc_steps(paths, pos, heading, s_k, lam_over_h, inv_norms, mu_k, lengths, step_m, dt_s, max_steps,
              check_every_steps, coverage_target, covered, mask, n_mask, cell_m, origin, radii_m, lo, weights):
    """Spectral multiscale coverage by explicit Euler steps, with the stop test; see
    :mod:`simulation.planners.ergodic` for the law. Fills ``paths[1:steps + 1]`` (``paths[0]`` is
    the start) and updates ``pos``, ``heading``, ``s_k``, ``covered`` in place; returns
    ``(steps, coverage, metric_t, metric_v)``.

    Each step: per agent the cosine tables of its position (:func:`cosine_table`), then
    ``B = sum_k sum_l (Lambda_k / h_k) S_k grad prod cos`` as ``sum_k dcos_x[k] (sum_l w[k, l] cos_y[l])``
    (and likewise for y) in index order, the heading ``-B / |B|`` (kept when |B| is negligible),
    ``S_k += dt (sum_agents cos cos / h_k - N mu_k)`` in agent order, then the move with
    reflection at the domain's walls. Every ``check_every_steps`` steps the new positions' disks
    are stamped on ``covered`` and the covered share of ``mask`` is the stop test.
    O(steps N K1 K2).
    """
    n_agents = len(pos)
    n_x, n_y = s_k.shape
    cx = np.empty((n_agents, n_x))
    sx = np.empty((n_agents, n_x))
    cy = np.empty((n_agents, n_y))
    sy = np.empty((n_agents, n_y))
    w = np.empty((n_x, n_y))
    kx = np.empty(n_x)
    ky = np.empty(n_y)
    for k in range(n_x):
        kx[k] = k * math.pi / lengths[0]
    for m in range(n_y):
        ky[m] = m * math.pi / lengths[1]
    metric_t = []
    metric_v = []
    last_stamped = 0
    coverage = 0.0
    steps = 0
    while steps < max_steps:
        w_max = 0.0
        for k in range(n_x):
            for m in range(n_y):
                w[k, m] = lam_over_h[k, m] * s_k[k, m]
                w_max = max(w_max, abs(w[k, m]))
        for a in range(n_agents):
            cosine_table(pos[a, 0], math.pi / lengths[0], n_x, cx[a], sx[a])
            cosine_table(pos[a, 1], math.pi / lengths[1], n_y, cy[a], sy[a])
            bx = 0.0
            by = 0.0
            for k in range(n_x):
                t_cos = 0.0
                t_dcos = 0.0
                for m in range(n_y):
                    t_cos += w[k, m] * cy[a, m]
                    t_dcos += w[k, m] * (-ky[m] * sy[a, m])
                bx += (-kx[k] * sx[a, k]) * t_cos
                by += cx[a, k] * t_dcos
            b_norm = math.sqrt(bx * bx + by * by)
            if b_norm > 1e-12 * (1e-300 + w_max):
                heading[a, 0] = -bx / b_norm
                heading[a, 1] = -by / b_norm
        for k in range(n_x):
            for m in range(n_y):
                acc = 0.0
                for a in range(n_agents):
                    acc += cx[a, k] * cy[a, m]
                s_k[k, m] += dt_s * (acc * inv_norms[k, m] - n_agents * mu_k[k, m])
        steps += 1
        for a in range(n_agents):
            for d in range(2):
                p = abs(pos[a, d] + step_m[a] * heading[a, d])  # reflect at 0 and at L (a step is shorter than L)
                if p > lengths[d]:
                    p = max(min(2.0 * lengths[d] - p, lengths[d]), 0.0)
                pos[a, d] = p
                paths[steps, a, d] = p
        if steps % check_every_steps == 0 or steps == max_steps:
            for a in range(n_agents):
                _stamp(covered, cell_m, origin, radii_m[a], paths[last_stamped:steps + 1, a], lo)
            last_stamped = steps
            count = 0
            for i in range(covered.shape[0]):
                for j in range(covered.shape[1]):
                    if covered[i, j] and mask[i, j]:
                        count += 1
            coverage = count / n_mask
            time_s = steps * dt_s
            phi = 0.0
            for k in range(n_x):
                for m in range(n_y):
                    c = s_k[k, m] / (n_agents * time_s)
                    phi += weights[k, m] * c * c
            metric_t.append(time_s)
            metric_v.append(phi)
            if coverage >= coverage_target:
                break
    return steps, coverage, metric_t, metric_v
