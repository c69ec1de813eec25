"""Arithmetic with the same bits on every CPU: CPython's hypot, cosine and sine from + - * / only,
elementwise ``exp`` and ``log`` from the C library (numpy's own AVX-512 versions differ in the last
bit), and numpy's sorted-array search as a plain loop."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulation.kernels import JIT

_T27 = 134217729.0  # 2^27 + 1, the Veltkamp-Dekker splitting constant


@njit(**JIT)
def _split(x):
    t = x * _T27
    hi = t - (t - x)
    return hi, x - hi


@njit(**JIT)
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


@njit(**JIT)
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


# --------------------------------------------------------------------------------------------
# exp and log of float64 arrays, one C-library call per element
# --------------------------------------------------------------------------------------------
# Why not numpy: on CPUs with AVX-512 numpy computes float64 exp, log, log1p, arctan2, arccos (and
# others) with its own SIMD code, whose last bit differs from the C library's, which it calls on
# every other CPU. Compiled here without fastmath or a vector math library, each element is one
# call of the C library's scalar function, whatever the CPU.


@njit("float64[::1](float64[::1])", **JIT)
def exp(x):
    """``math.exp`` of every element of a contiguous float64 array (the C library's ``exp``)."""
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = math.exp(x[i])
    return out


@njit("float64[::1](float64[::1])", **JIT)
def log(x):
    """``math.log`` of every element of a contiguous float64 array (the C library's ``log``;
    ``-inf`` at 0 and NaN below, as numpy's ``log`` without its warning)."""
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        v = x[i]
        out[i] = math.log(v) if v > 0.0 else (-math.inf if v == 0.0 else math.nan)
    return out


@njit(**JIT)
def searchsorted_right(a, x):
    """``numpy.searchsorted(a, x, side="right")`` for a sorted float array ``a`` without NaN: the
    first index whose entry is above x (a NaN x is above every entry, as numpy orders it). A
    binary search on numpy's predicate, so the same index (a monotone predicate has one
    boundary); numba's own searchsorted costs most of a second of compilation. O(log n)."""
    lo, hi = 0, len(a)
    while lo < hi:
        mid = (lo + hi) >> 1
        if x < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo
