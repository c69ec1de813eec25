"""AGD's anchored area partition: the fattest feasible cut of a convex polygon (partition._best_cut).

Why compiled: choosing a cut scores O(sites^2) candidate runs, each by a dozen boundary sweeps
and point look-ups in pure Python floats (~10^4 small calls per plan). These are the same
operations in the same order (Python's float ``%``, ``min``/``max``, ``math.dist`` as
:func:`~simulation.kernels.numeric.python_hypot`, ``numpy.linspace``'s formula), so the cut is
the one the Python code chose, bit for bit (the tests compare them).

The boundary is given as in ``simulation.planners.partition._ConvexBoundary``: vertices ``xs, ys``
counter-clockwise, ``edge_len[k]`` (vertex k to k + 1), ``s_vertex[k]`` (arc length at vertex k),
``perimeter`` and ``area``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulation.kernels import JIT
from simulation.kernels.numeric import python_hypot, searchsorted_right

_N_SAMPLES = 9  # as simulation.planners.partition
_N_GOLDEN = 40


@njit(**JIT)
def _edge_at(s_vertex, edge_len, perimeter, s):
    s = s % perimeter
    k = searchsorted_right(s_vertex, s) - 1  # bisect_right
    off = s - s_vertex[k]
    return k, off if not edge_len[k] < off else edge_len[k]  # Python's min(off, edge_len)


@njit(**JIT)
def _point(xs, ys, s_vertex, edge_len, perimeter, s):
    k, off = _edge_at(s_vertex, edge_len, perimeter, s)
    k1 = (k + 1) % len(xs)
    lam = off / edge_len[k]
    return xs[k] + lam * (xs[k1] - xs[k]), ys[k] + lam * (ys[k1] - ys[k])


@njit(**JIT)
def _tri(px, py, qx, qy, rx, ry):
    return 0.5 * ((qx - px) * (ry - py) - (rx - px) * (qy - py))


@njit(**JIT)
def arc_polygon(xs, ys, s_vertex, edge_len, perimeter, a, b):
    """Vertices (x, y arrays) of the piece bounded by the boundary arc from a forward to b and
    the chord b-a, as ``_ConvexBoundary.arc_polygon`` (points closer than 1e-12 perimeter merged)."""
    n = len(xs)
    px = np.empty(2 * n + 4)  # n + 2 points at most; spare room against rounding in the walk
    py = np.empty(2 * n + 4)
    k_a, off_a = _edge_at(s_vertex, edge_len, perimeter, a)
    px[0], py[0] = _point(xs, ys, s_vertex, edge_len, perimeter, a)
    count = 1
    span = b - a
    k = (k_a + 1) % n
    walked = edge_len[k_a] - off_a
    while walked < span - 1e-12 * perimeter:
        px[count], py[count] = xs[k], ys[k]
        count += 1
        walked += edge_len[k]
        k = (k + 1) % n
    px[count], py[count] = _point(xs, ys, s_vertex, edge_len, perimeter, b)
    count += 1
    tol = 1e-12 * perimeter
    kept = 1  # _dedupe
    for m in range(1, count):
        if python_hypot(px[m] - px[kept - 1], py[m] - py[kept - 1]) > tol:
            px[kept], py[kept] = px[m], py[m]
            kept += 1
    if kept > 1 and python_hypot(px[0] - px[kept - 1], py[0] - py[kept - 1]) <= tol:
        kept -= 1
    return px[:kept], py[:kept]


@njit(**JIT)
def _arc_area(xs, ys, s_vertex, edge_len, perimeter, a, b):
    px, py = arc_polygon(xs, ys, s_vertex, edge_len, perimeter, a, b)
    total = 0.0
    m = len(px)
    for i in range(m):
        j = (i + 1) % m
        total += px[i] * py[j] - px[j] * py[i]
    return 0.5 * total


@njit(**JIT)
def _solve_forward(xs, ys, s_vertex, edge_len, perimeter, a, area_m2):
    n = len(xs)
    k_a, off_a = _edge_at(s_vertex, edge_len, perimeter, a)
    ox, oy = _point(xs, ys, s_vertex, edge_len, perimeter, a)
    walked = edge_len[k_a] - off_a
    k = (k_a + 1) % n
    done = 0.0
    for _ in range(n - 1):
        k_next = (k + 1) % n
        tri = abs(_tri(ox, oy, xs[k], ys[k], xs[k_next], ys[k_next]))
        if done + tri >= area_m2 and tri > 0.0:
            return a + walked + (area_m2 - done) / tri * edge_len[k]
        done += tri
        walked += edge_len[k]
        k = k_next
    return a + perimeter


@njit(**JIT)
def _solve_backward(xs, ys, s_vertex, edge_len, perimeter, b, area_m2):
    n = len(xs)
    k_b, off_b = _edge_at(s_vertex, edge_len, perimeter, b)
    ox, oy = _point(xs, ys, s_vertex, edge_len, perimeter, b)
    walked = off_b
    k = k_b
    done = 0.0
    for _ in range(n - 1):
        k_prev = (k - 1) % n
        tri = abs(_tri(ox, oy, xs[k], ys[k], xs[k_prev], ys[k_prev]))
        if done + tri >= area_m2 and tri > 0.0:
            return b - walked - (area_m2 - done) / tri * edge_len[k_prev]
        done += tri
        walked += edge_len[k_prev]
        k = k_prev
    return b - perimeter


@njit(**JIT)
def _chord_end(xs, ys, s_vertex, edge_len, perimeter, a, need, beta0, beta1):
    """The chord end for chord start a: the sweep's stop clamped to the gap [beta0, beta1]."""
    b = _solve_forward(xs, ys, s_vertex, edge_len, perimeter, a, need)
    return min(max(b, beta0), beta1)  # numba's min/max keep Python's argument order on ties


@njit(**JIT)
def _score(xs, ys, s_vertex, edge_len, perimeter, a, need, beta0, beta1, smaller):
    b = _chord_end(xs, ys, s_vertex, edge_len, perimeter, a, need, beta0, beta1)
    ax, ay = _point(xs, ys, s_vertex, edge_len, perimeter, a)
    bx, by = _point(xs, ys, s_vertex, edge_len, perimeter, b)
    return python_hypot(ax - bx, ay - by) / math.sqrt(smaller)


@njit(**JIT)
def best_cut(xs, ys, s_vertex, edge_len, perimeter, area, s_sites, areas):
    """``partition._best_cut``: the fattest feasible cut (first site index i, group size g, chord
    ends a, b) for sites at boundary parameters ``s_sites`` (sorted) requiring ``areas``; g = 0
    when no run is feasible. O(sites^2 x vertices)."""
    k = len(s_sites)
    per = perimeter
    unwrapped = np.empty(k + 1)
    grid = np.empty(_N_SAMPLES)
    found = False
    best_score, best_i, best_g, best_lo, best_hi, best_a = 0.0, 0, 0, 0.0, 0.0, 0.0
    best_need, best_beta0, best_beta1, best_smaller = 0.0, 0.0, 0.0, 0.0
    for i in range(k):
        for m in range(-1, k):
            unwrapped[m + 1] = s_sites[(i + m) % k] + per * ((i + m) // k)
        for g in range(1, k):
            alpha0, alpha1 = unwrapped[0], unwrapped[1]
            beta0, beta1 = unwrapped[g], unwrapped[g + 1]
            need = 0.0
            for m in range(g):
                need += areas[(i + m) % k]
            if not (_arc_area(xs, ys, s_vertex, edge_len, per, alpha1, beta0) <= need
                    <= _arc_area(xs, ys, s_vertex, edge_len, per, alpha0, beta1) + 1e-12 * area):
                continue
            if _solve_forward(xs, ys, s_vertex, edge_len, per, alpha0, need) >= beta0:
                a_lo = alpha0
            else:
                a_lo = _solve_backward(xs, ys, s_vertex, edge_len, per, beta0, need)
            if _solve_forward(xs, ys, s_vertex, edge_len, per, alpha1, need) <= beta1:
                a_hi = alpha1
            else:
                a_hi = _solve_backward(xs, ys, s_vertex, edge_len, per, beta1, need)
            a_lo, a_hi = (a_hi, a_lo) if a_hi < a_lo else (a_lo, a_hi)  # Python's min, max
            smaller = area - need
            if not smaller < need:
                smaller = need
            delta = a_hi - a_lo  # numpy.linspace(a_lo, a_hi, _N_SAMPLES)
            step = delta / (_N_SAMPLES - 1)
            for m in range(_N_SAMPLES):
                grid[m] = (m * step if step != 0 else m / (_N_SAMPLES - 1) * delta) + a_lo
            grid[_N_SAMPLES - 1] = a_hi
            m_best = 0
            s_best = 0.0
            for m in range(_N_SAMPLES):
                s = _score(xs, ys, s_vertex, edge_len, per, grid[m], need, beta0, beta1, smaller)
                if m == 0 or s < s_best:  # numpy.argmin: the first minimum
                    m_best, s_best = m, s
            if not found or s_best < best_score - 1e-12:
                found = True
                best_score, best_i, best_g, best_a = s_best, i, g, grid[m_best]
                best_lo = grid[max(m_best - 1, 0)]
                best_hi = grid[min(m_best + 1, _N_SAMPLES - 1)]
                best_need, best_beta0, best_beta1, best_smaller = need, beta0, beta1, smaller
    if not found:
        return 0, 0, 0.0, 0.0
    # _golden_min(score, lo, hi, incumbent)
    lo, hi = best_lo, best_hi
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    f1 = _score(xs, ys, s_vertex, edge_len, per, x1, best_need, best_beta0, best_beta1, best_smaller)
    f2 = _score(xs, ys, s_vertex, edge_len, per, x2, best_need, best_beta0, best_beta1, best_smaller)
    for _ in range(_N_GOLDEN):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - ratio * (hi - lo)
            f1 = _score(xs, ys, s_vertex, edge_len, per, x1, best_need, best_beta0, best_beta1, best_smaller)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + ratio * (hi - lo)
            f2 = _score(xs, ys, s_vertex, edge_len, per, x2, best_need, best_beta0, best_beta1, best_smaller)
    x = x1 if f1 <= f2 else x2
    a = best_a
    if (_score(xs, ys, s_vertex, edge_len, per, x, best_need, best_beta0, best_beta1, best_smaller)
            <= _score(xs, ys, s_vertex, edge_len, per, best_a, best_need, best_beta0, best_beta1, best_smaller)):
        a = x
    b = _chord_end(xs, ys, s_vertex, edge_len, per, a, best_need, best_beta0, best_beta1)
    return best_i, best_g, a, b
