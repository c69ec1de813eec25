"""Reference of simulation.kernels.raster (the coverage raster's resampling and first-visit sweep):
the readable statement of the algorithm, which the kernels must equal bit for bit.

Compiled too (a Python loop over every cell would make the tests slow), but written plainly: the
path resampled with ``hypot`` lengths everywhere, every sample's disk rows scored cell by cell.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulation.evaluator import _SWATH_TOLERANCE_CELLS, _THIN_TIME_TOLERANCE_S, raster_shape
from simulation.kernels import JIT


@njit(**JIT)
def resample_path(t_s, x_m, y_m, max_step_m, tol_m, time_tol_s):
    """The path densified (each chord cut into ``max(1, ceil(hypot / max_step_m - 1e-12))`` equal
    pieces, time linear along it), then thinned: odd sample m goes when the chord (m-1, m+1) is
    at most ``max_step_m`` long, m lies within ``tol_m`` of it and its time within ``time_tol_s``
    of linear-in-distance timing along it."""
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


@njit(**JIT)
def _sample_frame(x_m, y_m, k, reach_cw, radius_cw, ch, cw, n_rows, n_cols):
    """Sample k's base row (clipped, as a float), its offset in that row and its centre (column units)."""
    base = min(max(math.floor(y_m[k] / ch), 0.0), n_rows - 1.0)
    sample_cw = min(max((y_m[k] - base * ch) / cw, -reach_cw), reach_cw)
    centre = min(max(x_m[k] / cw - 0.5, -radius_cw - 2.0), n_cols + radius_cw + 2.0)
    return base, sample_cw, centre


@njit(**JIT)
def _row_interval(row_cw, sample_cw, centre, radius2_cw, n_cols):
    """The columns [lo, hi] of a row whose centres lie in the sample's disk (lo > hi: none)."""
    dy_cw = row_cw - sample_cw
    half2 = radius2_cw - dy_cw * dy_cw
    half = math.copysign(math.sqrt(abs(half2)), half2)
    lo = max(math.ceil(centre - half), 0)
    hi = min(math.floor(centre + half), n_cols - 1)
    return lo, hi


@njit(**JIT)
def robot_first_visit(t_s, x_m, y_m, radius_m, max_step_m, n_rows, n_cols, ch, cw, best):
    """Lower ``best`` (flat raster) with one robot's samples: each cell of sample k's disk that is
    not in sample k-1's (both sides of the previous row interval) and whose time so far is above
    ``t_{k-1}`` gets the entry time on the chord (k-1, k), the smaller root of ``|w - s d| = r``."""
    n = len(x_m)
    half_rows = math.floor(radius_m / ch + 0.5)
    margin = math.ceil(max_step_m / ch)
    pad = half_rows + margin
    ch_over_cw = ch / cw
    radius_cw = radius_m / cw
    radius2_cw = radius_cw * radius_cw
    reach_cw = radius_cw + (pad + 2) * ch / cw
    r2 = radius_m * radius_m
    width = 2 * half_rows + 1
    offsets_cw = np.empty(width)
    for i in range(width):
        offsets_cw[i] = ((i - half_rows) + 0.5) * ch_over_cw
    cur_lo = np.empty(width, dtype=np.int64)
    cur_hi = np.empty(width, dtype=np.int64)
    prev_lo = np.zeros(width, dtype=np.int64)
    prev_hi = np.full(width, -1, dtype=np.int64)
    prev_row0 = 0
    p_base, p_sample, p_centre = 0.0, 0.0, 0.0
    for k in range(n):
        base, sample_cw, centre = _sample_frame(x_m, y_m, k, reach_cw, radius_cw, ch, cw, n_rows, n_cols)
        row0 = int(base) - half_rows
        for i in range(width):
            lo, hi = _row_interval(offsets_cw[i], sample_cw, centre, radius2_cw, n_cols)
            cur_lo[i] = lo
            cur_hi[i] = hi
        k0 = max(k - 1, 0)
        t0, x0, y0 = t_s[k0], x_m[k0], y_m[k0]
        dx, dy, dt = x_m[k] - x0, y_m[k] - y0, t_s[k] - t0
        dd = dx * dx + dy * dy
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
            else:
                plo, phi = _row_interval(((row - p_base) + 0.5) * ch_over_cw, p_sample, p_centre, radius2_cw,
                                               n_cols)
            offset = row * n_cols
            wy = (row + 0.5) * ch - y0
            for side in range(2):
                first_col = lo if side == 0 else max(lo, phi + 1)
                last_col = min(hi, plo - 1) if side == 0 else hi
                for col in range(first_col, last_col + 1):
                    cell = offset + col
                    if not t0 < best[cell]:
                        continue
                    if k == 0:
                        time_s = t0
                    else:
                        wx = (col + 0.5) * cw - x0
                        wd = wx * dx + wy * dy
                        disc = max(wd * wd - dd * (wx * wx + wy * wy - r2), 0.0)
                        s = min(max((wd - math.sqrt(disc)) / (dd if dd > 0 else 1.0), 0.0), 1.0)
                        time_s = t0 + s * dt
                    best[cell] = min(best[cell], time_s)
        cur_lo, prev_lo = prev_lo, cur_lo
        cur_hi, prev_hi = prev_hi, cur_hi
        prev_row0 = row0
        p_base, p_sample, p_centre = base, sample_cw, centre


def first_visit_times_s(world, trajectories, radii, cell_m):
    """``simulation.evaluator.first_visit_times_s`` (valid trajectories): per robot with a sensing
    radius, resample its path, then sweep it into the raster."""
    n_rows, n_cols, ch, cw = raster_shape(world, cell_m)
    best = np.full(n_rows * n_cols, np.inf)
    for traj, radius_m in zip(trajectories, np.asarray(radii, float)):
        if radius_m == 0:
            continue
        tol_m = _SWATH_TOLERANCE_CELLS * min(ch, cw)
        max_step_m = math.sqrt(8.0 * radius_m * tol_m)
        t_s, x_m, y_m = resample_path(np.asarray(traj.t_s, float), np.asarray(traj.x_m, float),
                                      np.asarray(traj.y_m, float), max_step_m, tol_m, _THIN_TIME_TOLERANCE_S)
        robot_first_visit(t_s, x_m, y_m, float(radius_m), max_step_m, n_rows, n_cols, ch, cw, best)
    return best.reshape(n_rows, n_cols)
