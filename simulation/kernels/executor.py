"""The executor's waypoint merge (greedy sleeve of executor.merge_collinear), compiled.

The sleeve test of the array program projects points with ``@``, which numpy hands to BLAS; how
BLAS rounds (fused multiply-add or not) depends on the CPU. So this kernel does not try to
reproduce those bits: it decides a window itself only when its own plain arithmetic is certain,
i.e. every point's squared distance is farther from tolerance^2 than a bound on the difference
any rounding of the same formula could make (a few hundred ulps of the coordinates, far above
what fused or unfused evaluation changes). Otherwise it stops and asks the caller for the array
program's verdict on that window, so the kept waypoints are the ones the array program keeps on
every CPU.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from simulation.kernels import JIT

_EPS = float(np.finfo(np.float64).eps)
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
