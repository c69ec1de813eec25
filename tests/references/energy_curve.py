"""Reference of simulation.kernels.energy_curve (the energy curve's dyadic knot refinement): the
readable statement of the algorithm, as an array program, which the kernel must equal bit for bit."""
from __future__ import annotations

import numpy as np


def simplify_energy_curve(t_s, energy_wh, rtol, atol_wh):
    """The knots of the energy curve (t_s, energy_wh): start with both ends; while some sample lies
    farther than ``rtol |e| + atol_wh`` from the piecewise-linear curve through the knots
    (``numpy.interp``), add the middle sample of every interval holding such a sample."""
    t, e = np.asarray(t_s, float), np.asarray(energy_wh, float)
    n = len(t)
    if n <= 2:
        return t.copy(), e.copy()
    tol = rtol * np.abs(e) + atol_wh
    keep = np.zeros(n, bool)
    keep[[0, n - 1]] = True
    while True:
        knots = np.flatnonzero(keep)
        off = np.flatnonzero(np.abs(np.interp(t, t[knots], e[knots]) - e) > tol)
        if not len(off):
            return t[knots], e[knots]
        interval = np.unique(np.searchsorted(knots, off, side="right") - 1)
        keep[(knots[interval] + knots[interval + 1]) // 2] = True
