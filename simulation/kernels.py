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


# --------------------------------------------------------------------------------------------
# DARP: the regions an assignment makes (argmin, counts, 4-connected components)
# --------------------------------------------------------------------------------------------
@njit(**_JIT)
def darp_regions(log_eval, start_flat, free, link_h, link_v, restricted, n_cols, polygon):
    """One DARP iteration's analysis of the current evaluations ``log_eval`` (robots, cells).

    Returns ``(assignment, counts, component, n_components)``: each cell's robot (the first
    minimum over robots, as ``numpy.argmin``; start cells forced to their robot; cells not
    ``free`` get -1), each robot's free-cell count, each cell's 4-connected component label
    (neighbours joined when they share a robot and ``link_h`` / ``link_v`` allow; labels in
    row-major order of first cell), each robot's number of components and which components
    are anchored (hold a start or, on a ``polygon`` map, a ``restricted`` cell); on a polygon
    map a robot's count is ``1 + its unanchored components`` (see
    ``simulation.planners.darp.darp_partition``). Integer work and comparisons only.
    O(robots x cells).
    """
    n_robots, n_cells = log_eval.shape
    assignment = np.empty(n_cells, dtype=np.int64)
    for c in range(n_cells):
        best = 0
        value = log_eval[0, c]
        for r in range(1, n_robots):
            if log_eval[r, c] < value:  # strict: the first minimum, as numpy.argmin (no NaN here)
                value = log_eval[r, c]
                best = r
        assignment[c] = best
    for r in range(n_robots):
        assignment[start_flat[r]] = r
    counts = np.zeros(n_robots, dtype=np.int64)
    for c in range(n_cells):
        if not free[c]:
            assignment[c] = -1
        else:
            counts[assignment[c]] += 1
    component = np.full(n_cells, -1, dtype=np.int64)
    stack = np.empty(n_cells, dtype=np.int64)
    n_labels = 0
    for seed in range(n_cells):
        if component[seed] >= 0:
            continue
        component[seed] = n_labels
        stack[0] = seed
        top = 1
        while top:
            top -= 1
            c = stack[top]
            row, col = c // n_cols, c % n_cols
            a = assignment[c]
            if col > 0 and link_h[row, col - 1] and component[c - 1] < 0 and assignment[c - 1] == a:
                component[c - 1] = n_labels
                stack[top] = c - 1
                top += 1
            if col + 1 < n_cols and link_h[row, col] and component[c + 1] < 0 and assignment[c + 1] == a:
                component[c + 1] = n_labels
                stack[top] = c + 1
                top += 1
            if row > 0 and link_v[row - 1, col] and component[c - n_cols] < 0 and assignment[c - n_cols] == a:
                component[c - n_cols] = n_labels
                stack[top] = c - n_cols
                top += 1
            if c + n_cols < n_cells and link_v[row, col] and component[c + n_cols] < 0 and assignment[c + n_cols] == a:
                component[c + n_cols] = n_labels
                stack[top] = c + n_cols
                top += 1
        n_labels += 1
    owner = np.full(n_labels, -1, dtype=np.int64)
    anchored = np.zeros(n_labels, dtype=np.bool_)
    for c in range(n_cells):
        owner[component[c]] = assignment[c]
        if restricted[c]:
            anchored[component[c]] = True
    for r in range(n_robots):
        anchored[component[start_flat[r]]] = True
    n_components = np.zeros(n_robots, dtype=np.int64)
    for k in range(n_labels):
        if owner[k] < 0:
            continue
        if not polygon or not anchored[k]:  # on a polygon map anchored ones are the home
            n_components[owner[k]] += 1
    if polygon:
        n_components += 1
    return assignment, counts, component, n_components, anchored


@njit(**_JIT)
def darp_gap(assignment, component, anchored, start_flat, robot, n_cols, polygon):
    """The connectivity term's distance gap of a disconnected region: for every cell,
    ``d(cell, home) - d(cell, stray)`` in cell units, each distance the square root of the exact
    integer squared distance to the nearest such cell (as the Euclidean distance transform
    computes it). Home is the robot's start component (on a polygon map: its anchored
    components), stray the rest of its region. O(cells x region cells).
    """
    n_cells = len(assignment)
    home_component = component[start_flat[robot]]
    n_home = 0
    n_stray = 0
    home = np.empty(n_cells, dtype=np.int64)
    stray = np.empty(n_cells, dtype=np.int64)
    for c in range(n_cells):
        if assignment[c] != robot:
            continue
        is_home = anchored[component[c]] if polygon else component[c] == home_component
        if is_home:
            home[n_home] = c
            n_home += 1
        else:
            stray[n_stray] = c
            n_stray += 1
    gap = np.empty(n_cells)
    for c in range(n_cells):
        row, col = c // n_cols, c % n_cols
        d_home = np.iinfo(np.int64).max
        for k in range(n_home):
            dr = home[k] // n_cols - row
            dc = home[k] % n_cols - col
            d_home = min(d_home, dr * dr + dc * dc)
        d_stray = np.iinfo(np.int64).max
        for k in range(n_stray):
            dr = stray[k] // n_cols - row
            dc = stray[k] % n_cols - col
            d_stray = min(d_stray, dr * dr + dc * dc)
        gap[c] = math.sqrt(float(d_home)) - math.sqrt(float(d_stray))
    return gap


# --------------------------------------------------------------------------------------------
# Open-path local search (2-opt + Or-opt with neighbour lists), as simulation.planners.tour
# --------------------------------------------------------------------------------------------
_T27 = 134217729.0  # 2^27 + 1, the Veltkamp-Dekker splitting constant


@njit(**_JIT)
def _split(x):
    t = x * _T27
    hi = t - (t - x)
    return hi, x - hi


@njit(**_JIT)
def python_hypot(x, y):
    """``math.hypot(x, y)`` of CPython 3.11, operation for operation (its ``vector_norm`` for two
    finite coordinates: power-of-two scaling, Veltkamp-Dekker squaring, Neumaier compensated sums,
    one differential correction of the square root), so that a compiled search computes the very
    distances the Python one did; + - * /, ``sqrt``, ``frexp``/``ldexp`` only (no libm ``hypot``,
    whose last bit differs from CPython's now and then). Subnormal-only inputs are not handled
    (distances between waypoints in metres are never below 1e-308)."""
    x = abs(x)
    y = abs(y)
    top = max(x, y)
    if top == 0.0:
        return top
    scale = math.ldexp(1.0, -math.frexp(top)[1])
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    for v in (x, y):
        hi, lo = _split(v * scale)
        sq = hi * hi
        old = csum
        csum += sq
        frac1 += (old - csum) + sq
        sq = 2.0 * hi * lo
        old = csum
        csum += sq
        frac2 += (old - csum) + sq
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    hi, lo = _split(h)
    sq = -hi * hi
    old = csum
    csum += sq
    frac1 += (old - csum) + sq
    sq = -2.0 * hi * lo
    old = csum
    csum += sq
    frac2 += (old - csum) + sq
    sq = -lo * lo
    old = csum
    csum += sq
    frac3 += (old - csum) + sq
    x = csum - 1.0 + (frac1 + frac2 + frac3)
    return (h + x / (2.0 * h)) / scale


@njit(**_JIT)
def _tour_d(xs, ys, n, a, b):
    """Distance between tour nodes a and b (0 to or from the dummy end node n + 1)."""
    if a > n or b > n:
        return 0.0
    return python_hypot(xs[a] - xs[b], ys[a] - ys[b])


@njit(**_JIT)
def _reverse(t, pos, i, j):
    while i < j:
        t[i], t[j] = t[j], t[i]
        pos[t[i]] = i
        pos[t[j]] = j
        i += 1
        j -= 1
    if i == j:
        pos[t[i]] = i


@njit(**_JIT)
def _two_opt(t, pos, a, xs, ys, n, neigh, n_neigh, eps, changed):
    last = len(t) - 1
    i = pos[a]
    b = t[i + 1]
    d_ab = _tour_d(xs, ys, n, a, b)
    for k in range(n_neigh[a]):  # successor variant: new edges (a, c), (b, succ c)
        c = neigh[a, k]
        d_ac = _tour_d(xs, ys, n, a, c)
        if d_ac >= d_ab - eps:
            break
        j = pos[c]
        e = t[j + 1]
        if c == b or e == a:
            continue
        if d_ac + _tour_d(xs, ys, n, b, e) - d_ab - _tour_d(xs, ys, n, c, e) < -eps:
            if i < j:
                _reverse(t, pos, i + 1, j)
            else:
                _reverse(t, pos, j + 1, i)
            changed[0], changed[1], changed[2] = b, c, e
            return 3
    if i == 0:  # the start has no removable predecessor edge
        return 0
    p = t[i - 1]
    d_pa = _tour_d(xs, ys, n, p, a)
    for k in range(n_neigh[a]):  # predecessor variant: new edges (a, c), (p, pred c)
        c = neigh[a, k]
        d_ac = _tour_d(xs, ys, n, a, c)
        if d_ac >= d_pa - eps:
            break
        j = pos[c]
        if j == 0 or j == last:
            continue
        e = t[j - 1]
        if c == p or e == a:
            continue
        if d_ac + _tour_d(xs, ys, n, p, e) - d_pa - _tour_d(xs, ys, n, e, c) < -eps:
            if i < j:
                _reverse(t, pos, i, j - 1)
            else:
                _reverse(t, pos, j, i - 1)
            changed[0], changed[1], changed[2] = p, c, e
            return 3
    return 0


@njit(**_JIT)
def _or_opt(t, pos, a, xs, ys, n, neigh, n_neigh, eps, changed, segment):
    size = len(t)
    last = size - 1
    i = pos[a]
    for length in (1, 2, 3):
        if i < 1 or i + length - 1 > last - 1:
            return 0
        s_first, s_last = a, t[i + length - 1]
        p, q = t[i - 1], t[i + length]
        gain = _tour_d(xs, ys, n, p, s_first) + _tour_d(xs, ys, n, s_last, q) - _tour_d(xs, ys, n, p, q)
        if gain <= eps:
            continue
        for x in (s_first, s_last):
            for k in range(n_neigh[x]):
                c = neigh[x, k]
                if _tour_d(xs, ys, n, x, c) >= gain:
                    break
                jc = pos[c]
                if i <= jc < i + length:
                    continue
                for ju in (jc - 1, jc):  # insertion edge (t[ju], t[ju + 1]) next to c
                    if ju < 0 or ju >= last or i - 1 <= ju < i + length:
                        continue
                    u, v = t[ju], t[ju + 1]
                    fwd = _tour_d(xs, ys, n, u, s_first) + _tour_d(xs, ys, n, s_last, v)
                    rev = _tour_d(xs, ys, n, u, s_last) + _tour_d(xs, ys, n, s_first, v)
                    if gain - (min(fwd, rev) - _tour_d(xs, ys, n, u, v)) > eps:
                        for m in range(length):
                            segment[m] = t[i + m] if not rev < fwd else t[i + length - 1 - m]
                        for m in range(i, size - length):  # del t[i:i + length]
                            t[m] = t[m + length]
                        at = (ju if ju < i else ju - length) + 1
                        for m in range(size - 1, at + length - 1, -1):  # t[at:at] = segment
                            t[m] = t[m - length]
                        for m in range(length):
                            t[at + m] = segment[m]
                        lo, hi = min(i, at), max(i, at) + length
                        for m in range(lo, min(hi, size)):
                            pos[t[m]] = m
                        changed[0], changed[1], changed[2] = p, q, s_first
                        changed[3], changed[4], changed[5] = s_last, u, v
                        return 6
    return 0


@njit(**_JIT)
def local_search(t, xs, ys, neigh, n_neigh, queue_nodes, sweep, eps):
    """2-opt + Or-opt to a local optimum of the tour ``t`` (node ids, in place): the start node
    ``n`` first, the dummy end node ``n + 1`` last, waypoints 0..n-1 between; ``xs``/``ys`` the
    coordinates of nodes 0..n, ``neigh[a, :n_neigh[a]]`` node a's nearest nodes in order.

    The same moves, in the same order, with the same distances (:func:`python_hypot`) and the
    same first-in first-out queue of nodes to examine (``queue_nodes`` first; with ``sweep``, all
    nodes again after any pass that moved, until a pass finds nothing) as
    ``simulation.planners.tour._LocalSearch``'s Python version, so the tours are identical.
    O(nodes x neighbours) per pass, O(nodes) per move.
    """
    size = len(t)
    n = size - 2
    pos = np.empty(size, dtype=np.int64)
    for k in range(size):
        pos[t[k]] = k
    capacity = size + 1
    queue = np.empty(capacity, dtype=np.int64)
    queued = np.zeros(size, dtype=np.bool_)
    head = 0
    count = 0
    for a in queue_nodes:  # the caller's nodes are distinct
        queue[(head + count) % capacity] = a
        count += 1
        queued[a] = True
    changed = np.empty(6, dtype=np.int64)
    segment = np.empty(3, dtype=np.int64)
    while count:
        moved = False
        while count:
            a = queue[head]
            head = (head + 1) % capacity
            count -= 1
            queued[a] = False
            n_changed = _two_opt(t, pos, a, xs, ys, n, neigh, n_neigh, eps, changed)
            if n_changed == 0:
                n_changed = _or_opt(t, pos, a, xs, ys, n, neigh, n_neigh, eps, changed, segment)
            if n_changed:
                moved = True
                for m in range(-1, n_changed):
                    node = a if m < 0 else changed[m]
                    if node <= n and not queued[node]:
                        queued[node] = True
                        queue[(head + count) % capacity] = node
                        count += 1
        if moved and sweep:
            for k in range(size - 1):
                node = t[k]
                if node <= n and not queued[node]:
                    queued[node] = True
                    queue[(head + count) % capacity] = node
                    count += 1

