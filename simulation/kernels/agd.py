"""AGD's adaptive grid: a convex polygon's extent along the sweep within each channel (agd._channel_extents).

Why compiled: a region's layout is tried for several sweep angles, and each numpy version of
the band extents is ~20 array operations on a dozen vertices, mostly call overhead. Only
comparisons decide the extents (minima and maxima of the same crossing coordinates, computed
with the same operations), so the values are the numpy ones; the one thing an order of
comparisons could change is which zero a tie between 0.0 and -0.0 keeps, and then the kernel
says so and the caller keeps numpy's answer.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulation.kernels import JIT
from simulation.kernels.numeric import searchsorted_right


@njit(**JIT)
def _signed_zero_tie(a, b):
    return a == 0.0 and b == 0.0 and math.copysign(1.0, a) != math.copysign(1.0, b)


@njit(**JIT)
def channel_extents(u, v, v_edges):
    """Min and max u of the convex polygon with vertices (u, v) within each band
    v_edges[k]..v_edges[k + 1], as ``simulation.planners.agd._channel_extents``: each edge's
    crossings with the band boundary lines (``lam`` in [0, 1], horizontal edges skipped) count
    for both adjacent bands, each vertex for its own band (``searchsorted`` right, clipped).
    Returns ``(lo, hi, ok)``; ``ok`` is False when a signed-zero tie made the result depend on
    the comparison order (the caller then uses numpy's). O(lines x vertices)."""
    n = len(u)
    n_lines = len(v_edges)
    line_lo = np.full(n_lines, np.inf)
    line_hi = np.full(n_lines, -np.inf)
    ok = True
    for j in range(n_lines):
        for i in range(n):
            i1 = (i + 1) % n
            dv = v[i1] - v[i]
            if dv == 0.0:
                continue
            lam = (v_edges[j] - v[i]) / dv
            if not (lam >= 0.0 and lam <= 1.0):
                continue
            u_hit = u[i] + lam * (u[i1] - u[i])
            if _signed_zero_tie(u_hit, line_lo[j]) or _signed_zero_tie(u_hit, line_hi[j]):
                ok = False
            line_lo[j] = min(line_lo[j], u_hit)
            line_hi[j] = max(line_hi[j], u_hit)
    lo = np.empty(n_lines - 1)
    hi = np.empty(n_lines - 1)
    for k in range(n_lines - 1):
        if _signed_zero_tie(line_lo[k], line_lo[k + 1]) or _signed_zero_tie(line_hi[k], line_hi[k + 1]):
            ok = False
        lo[k] = min(line_lo[k], line_lo[k + 1])
        hi[k] = max(line_hi[k], line_hi[k + 1])
    for i in range(n):
        k = min(max(searchsorted_right(v_edges, v[i]) - 1, 0), n_lines - 2)
        if _signed_zero_tie(u[i], lo[k]) or _signed_zero_tie(u[i], hi[k]):
            ok = False
        lo[k] = min(lo[k], u[i])
        hi[k] = max(hi[k], u[i])
    return lo, hi, ok
