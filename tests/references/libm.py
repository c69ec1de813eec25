"""The C library's float64 functions applied elementwise, for the kernels' references (this package).

Why not numpy's ufuncs: on CPUs with AVX-512, numpy computes float64 ``arctan2``, ``arccos``, ``arcsin``,
``log``, ``log1p`` and ``exp`` with its own SIMD code, whose last bit differs from the C library's
(which it calls on every other CPU, and which the compiled kernels call everywhere). A reference
built from these agrees with the kernels bit for bit on every CPU; numpy's domain rules are kept
(NaN outside the domain, -inf at a pole) where ``math`` would raise.
"""
from __future__ import annotations

import math

import numpy as np


def _elementwise(function, n_args: int):
    ufunc = np.frompyfunc(function, n_args, 1)
    return lambda *args: np.asarray(ufunc(*args), dtype=float)


def _acos(v: float) -> float:
    return math.acos(v) if -1.0 <= v <= 1.0 else math.nan


def _asin(v: float) -> float:
    return math.asin(v) if -1.0 <= v <= 1.0 else math.nan


def _log(v: float) -> float:
    return math.log(v) if v > 0.0 else (-math.inf if v == 0.0 else math.nan)


def _log1p(v: float) -> float:
    return math.log1p(v) if v > -1.0 else (-math.inf if v == -1.0 else math.nan)


arctan2 = _elementwise(math.atan2, 2)
arccos = _elementwise(_acos, 1)
arcsin = _elementwise(_asin, 1)
log = _elementwise(_log, 1)
log1p = _elementwise(_log1p, 1)
exp = _elementwise(math.exp, 1)
