"""Energy-curve simplification: the dyadic refinement of :func:`simulation.run.simplify_energy_curve`."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulation.kernels import JIT


@njit("float64(float64, float64[::1], float64[::1], int64[::1], int64, int64)", **JIT)  # one copy, not one per literal
def _interp(x, t_s, e_wh, knots, n_knots, j):
    """``numpy.interp(x, t_s[knots], e_wh[knots])`` operation for operation (numpy's
    ``arr_interp``), given j, the last knot at or before ``x``: the knot's own value at a knot or
    at the last knot, else ``slope * (x - x_j) + y_j`` with the slope of the knot interval,
    retried from the right end when that is NaN."""
    x0, y0 = t_s[knots[j]], e_wh[knots[j]]
    if j == n_knots - 1 or x0 == x:
        return y0
    x1, y1 = t_s[knots[j + 1]], e_wh[knots[j + 1]]
    slope = (y1 - y0) / (x1 - x0)
    value = slope * (x - x0) + y0
    if math.isnan(value):
        value = slope * (x - x1) + y1
        if math.isnan(value) and y0 == y1:
            value = y0
    return value


@njit(**JIT)
def dyadic_knots(t_s, e_wh, tol_wh):
    """Indices of the knots (see the caller's docstring): start from the two end samples; while
    some sample is off its interpolant by more than ``tol_wh``, split every knot interval holding
    such a sample at its middle sample (a sample on a knot belongs to the interval it starts).
    The comparisons of the reference's array program (tests/references/energy_curve.py), sample
    by sample, so the same knots."""
    n = len(t_s)
    keep = np.zeros(n, dtype=np.bool_)
    keep[0] = True
    keep[n - 1] = True
    knots = np.empty(n, dtype=np.int64)
    split = np.zeros(n, dtype=np.bool_)  # split[j]: knot interval j holds an off sample
    while True:
        n_knots = 0
        for i in range(n):
            if keep[i]:
                knots[n_knots] = i
                n_knots += 1
        any_off = False
        j = 0  # the knot interval of sample i: knots[j] <= i < knots[j + 1] (the last knot: interval n_knots - 1)
        at = 0  # the last knot whose time is at or before t_s[i] (times never decrease, so it only moves on)
        for i in range(n):
            while j + 1 < n_knots and knots[j + 1] <= i:
                j += 1
            while at + 1 < n_knots and t_s[knots[at + 1]] <= t_s[i]:
                at += 1
            if abs(_interp(t_s[i], t_s, e_wh, knots, n_knots, at) - e_wh[i]) > tol_wh[i]:
                split[j] = True
                any_off = True
        if not any_off:
            return knots[:n_knots].copy()
        for j in range(n_knots - 1):
            if split[j]:
                keep[(knots[j] + knots[j + 1]) // 2] = True
                split[j] = False
