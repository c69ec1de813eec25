"""Coverage raster: first sample whose disk contains each cell centre, then the entry time."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulation.kernels import JIT

# Relative margin of the cheap tests in ``resample_path``: a squared length or a ratio computed
# without ``hypot`` differs from the ``hypot`` one by a few units in the last place (~1e-15
# relative), so a decision taken at least this far from its threshold is the one ``hypot`` takes.
_CERTAIN = 1e-9
# Squared lengths below this are decided with ``hypot`` (underflow makes x*x + y*y inexact there).
_TINY_M2 = 1e-200


@njit(**JIT)
def _pieces(seg_dx, seg_dy, max_step_m, sure_one_m2):
    """``max(1, ceil(hypot(seg_dx, seg_dy) / max_step_m - 1e-12))``; without ``hypot`` when the
    squared length is surely below ``max_step_m^2`` (then the answer is 1)."""
    if seg_dx * seg_dx + seg_dy * seg_dy <= sure_one_m2:
        return 1
    return max(1, math.ceil(math.hypot(seg_dx, seg_dy) / max_step_m - 1e-12))


@njit(**JIT)
def _thin_exact(cx, cy, px, py, lead_s, span_s, max_step_m, tol_m, time_tol_s):
    """Whether the odd sample goes, with the operations of the reference (``hypot``)."""
    chord_m = math.hypot(cx, cy)
    step_m = math.hypot(px, py)
    deviation_m = abs(cx * py - cy * px) / chord_m if chord_m > 0 else step_m
    along = step_m / (chord_m if chord_m > 0 else 1.0)
    lag_s = abs(lead_s - along * span_s)
    return chord_m <= max_step_m and deviation_m <= tol_m and lag_s <= time_tol_s


@njit(**JIT)
def _thin(cx, cy, px, py, lead_s, span_s, max_step_m, tol_m, time_tol_s, cheap):
    """:func:`_thin_exact`, decided from ``sqrt`` of the squared lengths where every test is at
    least ``_CERTAIN`` (relative) from its threshold (if ``cheap``), else by :func:`_thin_exact`."""
    if not cheap:
        return _thin_exact(cx, cy, px, py, lead_s, span_s, max_step_m, tol_m, time_tol_s)
    chord2_m2 = cx * cx + cy * cy
    if chord2_m2 >= max_step_m * max_step_m * (1.0 + _CERTAIN):  # surely longer than max_step_m
        return False
    step2_m2 = px * px + py * py
    if chord2_m2 < _TINY_M2 or step2_m2 < _TINY_M2:
        return _thin_exact(cx, cy, px, py, lead_s, span_s, max_step_m, tol_m, time_tol_s)
    chord_m = math.sqrt(chord2_m2)
    deviation_m = abs(cx * py - cy * px) / chord_m
    if deviation_m > tol_m * (1.0 + _CERTAIN):
        return False
    along = math.sqrt(step2_m2) / chord_m
    slack_s = _CERTAIN * (abs(lead_s) + abs(along * span_s))
    lag_s = abs(lead_s - along * span_s)
    if lag_s > time_tol_s + slack_s:
        return False
    if (chord2_m2 <= max_step_m * max_step_m * (1.0 - _CERTAIN) and deviation_m <= tol_m * (1.0 - _CERTAIN)
            and lag_s + slack_s <= time_tol_s):
        return True
    return _thin_exact(cx, cy, px, py, lead_s, span_s, max_step_m, tol_m, time_tol_s)


@njit(**JIT)
def resample_path(t_s, x_m, y_m, max_step_m, tol_m, time_tol_s):
    """The path as the coverage raster samples it: densified, then thinned (both O(n)).

    Densify: each chord of length ``seg`` is cut into ``max(1, ceil(seg / max_step_m - 1e-12))``
    equal pieces, time linear in distance along it. Thin: every odd sample i goes if it lies
    within ``tol_m`` of the chord (i-1, i+1), that chord is at most ``max_step_m`` long, and its
    time is within ``time_tol_s`` of linear-in-distance timing along the chord; only odd samples
    are candidates, so two neighbours are never both dropped and each dropped point's deviation
    is measured against the chord that replaces it. Every position and time is computed with the
    operations of the reference (tests/references/raster.py); the integer and keep/drop
    decisions, which the reference takes from ``hypot`` lengths (the C library's), are taken here
    from squared lengths wherever those decide them with certainty (most samples: ``hypot`` is
    the costly operation), else from ``hypot``. Results bit-identical.
    """
    n = len(t_s)
    sure_one_m2 = max_step_m * max_step_m * (1.0 - _CERTAIN)  # 1 piece for shorter chords
    cheap = _TINY_M2 <= sure_one_m2 < math.inf  # else squares under- or overflow: all by hypot
    if not cheap:
        sure_one_m2 = -1.0
    pieces = np.empty(max(n - 1, 0), dtype=np.int64)
    total = 1
    for i in range(n - 1):
        pieces[i] = _pieces(x_m[i + 1] - x_m[i], y_m[i + 1] - y_m[i], max_step_m, sure_one_m2)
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
    # Thin in place: sample m is written to slot kept <= m, after its own and its successor's
    # test have read it (each test reads only samples m-1, m, m+1, none yet overwritten).
    kept = 1
    for m in range(1, total):
        if m % 2 == 1 and m < total - 1 and _thin(
                dx[m + 1] - dx[m - 1], dy[m + 1] - dy[m - 1], dx[m] - dx[m - 1], dy[m] - dy[m - 1],
                dt[m] - dt[m - 1], dt[m + 1] - dt[m - 1], max_step_m, tol_m, time_tol_s, cheap):
            continue
        dt[kept], dx[kept], dy[kept] = dt[m], dx[m], dy[m]
        kept += 1
    return dt[:kept], dx[:kept], dy[:kept]


# The sweep's steps below are compiled into robot_first_visit (inline="always"): named for
# reading, one function for numba to compile.
@njit(inline="always", **JIT)
def _ix(i):
    """``i``, never negative, as an array index numba needs no wraparound for: its negative-index
    wraparound on signed indices keeps the loops over rows and cells from vectorising."""
    return np.uint64(i)


@njit(**JIT)
def _sample_frame(x_m, y_m, k, reach_cw, radius_cw, ch, cw, n_rows, n_cols):
    """Sample k's base row (its clipped row index, as a float), its offset within that row and
    its centre, both in column units, clipped as in the reference."""
    base = min(max(math.floor(y_m[k] / ch), 0.0), n_rows - 1.0)
    sample_cw = min(max((y_m[k] - base * ch) / cw, -reach_cw), reach_cw)
    centre = min(max(x_m[k] / cw - 0.5, -radius_cw - 2.0), n_cols + radius_cw + 2.0)
    return base, sample_cw, centre


@njit(inline="always", **JIT)
def _sample_frames(x_m, y_m, reach_cw, radius_cw, ch, cw, n_rows, n_cols):
    """Every sample's :func:`_sample_frame` as the columns of a (3, n) array (base, offset, centre),
    in a loop of its own: the samples' divisions overlap instead of queueing."""
    n = len(x_m)
    frames = np.empty((3, n))
    for k in range(n):
        frames[0, k], frames[1, k], frames[2, k] = _sample_frame(x_m, y_m, k, reach_cw, radius_cw, ch, cw, n_rows,
                                                                 n_cols)
    return frames


@njit(**JIT)
def _row_interval(row_cw, sample_cw, centre, radius2_cw, n_cols):
    """Columns [lo, hi] of raster row ``row`` whose centres lie in a sample's disk (lo > hi: none),
    as floats with integer values (kept in float arrays, the type the loops below compare them in).

    The same operations, in the same order, as the reference: ``row_cw``, the row's offset from
    the sample's base row in column units ``((row - base) + 0.5) ch / cw``, the half chord
    ``copysign(sqrt(|r^2 - dy^2|), r^2 - dy^2)``, then ``ceil``/``floor`` of the centre -+ it.
    """
    dy_cw = row_cw - sample_cw
    half2 = radius2_cw - dy_cw * dy_cw
    half = math.copysign(math.sqrt(abs(half2)), half2)
    lo = max(np.ceil(centre - half), 0.0)
    hi = min(np.floor(centre + half), n_cols - 1.0)
    return lo, hi


@njit(inline="always", **JIT)
def _disk_intervals(offsets_cw, sample_cw, centre, radius2_cw, n_cols, i_first, i_end, lo, hi):
    """Write :func:`_row_interval` of the disk's rows ``i_first <= i < i_end`` (those inside the
    raster; ``offsets_cw[i]``: row i's offset from the base row) to ``lo[i]``, ``hi[i]``."""
    for i in range(i_first, i_end):
        u = _ix(i)
        lo[u], hi[u] = _row_interval(offsets_cw[u], sample_cw, centre, radius2_cw, n_cols)


@njit(inline="always", **JIT)
def _rows_with_new_cells(lo, hi, prev_lo, prev_hi, shift, i_first, j_first, j_end, i_end, grown, new_rows):
    """List in ``new_rows`` the disk's rows ``i_first <= i < i_end`` that may hold cells the
    previous sample's disk did not (its row ``i + shift``); returns their number.

    Rows ``j_first <= i < j_end`` are rows of both disks: listed when non-empty and reaching
    beyond the previous interval, without a branch per row (most of a disk's rows
    gain no cell from one sample to the next, and a branch on that is often mispredicted); the
    rows outside that range are listed unconditionally.
    """
    for i in range(j_first, j_end):  # which rows grew: without branches, it vectorises
        u = _ix(i)
        v = _ix(i + shift)
        grown[u] = (lo[u] <= hi[u]) & ((lo[u] < prev_lo[v]) | (hi[u] > prev_hi[v]))
    n_new = 0
    for i in range(i_first, j_first):
        new_rows[n_new] = i
        n_new += 1
    for i in range(j_first, j_end):
        new_rows[_ix(n_new)] = i
        n_new += grown[_ix(i)]
    for i in range(max(j_end, i_first), i_end):
        new_rows[n_new] = i
        n_new += 1
    return n_new


@njit(inline="always", **JIT)
def _collect_cells(first_col, last_col, offset, wy, t0, best, cell_buf, col_buf, wy_buf, m):
    """Append the cells ``offset + first_col .. offset + last_col`` of one row (centre height
    ``wy`` above the chord's start) whose time so far is above ``t0`` to the buffers from slot
    ``m``; returns the new count. Each slot is written always and kept if the test passes: no
    branch."""
    for col in range(first_col, last_col + 1):
        cell = _ix(offset + col)
        w = _ix(m)
        cell_buf[w] = cell
        col_buf[w] = col
        wy_buf[w] = wy
        m += t0 < best[cell]
    return m


@njit(inline="always", **JIT)
def _entry_times(m, col_buf, wy_buf, cw, x0, dx, dy, dd, r2, t0, dt, time_buf):
    """The entry times of the first ``m`` buffered cells on the chord from (x0, y0) by (dx, dy):
    ``t0 + s dt``, s the smaller root of ``|w - s d| = r`` clipped to [0, 1], w the cell centre
    (column ``col_buf``, height ``wy_buf`` above y0). Without branches: it vectorises."""
    denom = dd if dd > 0 else 1.0
    for e in range(m):
        u = _ix(e)
        wx = (col_buf[u] + 0.5) * cw - x0
        wy = wy_buf[u]
        wd = wx * dx + wy * dy
        disc = max(wd * wd - dd * (wx * wx + wy * wy - r2), 0.0)
        s = min(max((wd - math.sqrt(disc)) / denom, 0.0), 1.0)
        time_buf[u] = t0 + s * dt


@njit(**JIT)
def robot_first_visit(t_s, x_m, y_m, radius_m, max_step_m, n_rows, n_cols, ch, cw, best):
    """Lower ``best`` (flat, row-major raster of first-visit times) with one robot's samples.

    For every cell, the first sample k whose disk contains its centre gives the entry time on the
    chord (k-1, k): the smaller root s of ``|w - s d| = r``, ``t = t_{k-1} + s (t_k - t_{k-1})``.
    Sample k adds only the crescent ``disk_k minus disk_{k-1}``, row by row as the difference of
    two column intervals ``[lo, hi] minus [plo, phi]`` = ``[lo, min(hi, plo - 1)]`` and
    ``[max(lo, phi + 1), hi]`` (each sample's intervals are computed once, for the disk's rows
    inside the raster, and kept for its successor; only the rows whose interval grew are then
    visited). A crescent cell is scored only if ``t_{k-1} < best``: a cell this robot reached at
    an earlier sample k' already holds a time <= ``t_{k'} <= t_{k-1}`` (times never decrease), so
    the test that skips cells other robots reached earlier also skips the robot's own later
    visits, and each cell keeps its first sample's time without a claim table. A sample's
    crescent cells are distinct, so they are all tested first and the entry times of those that
    pass are solved in one loop (:func:`_entry_times`). Samples must be at most ``max_step_m``
    apart. Same operations as the reference (tests/references/raster.py; results bit-identical).
    O(n r / ch + crescent cells).
    """
    n = len(x_m)
    half_rows = math.floor(radius_m / ch + 0.5)
    margin = math.ceil(max_step_m / ch)
    pad = half_rows + margin
    ch_over_cw = ch / cw
    radius_cw = radius_m / cw
    radius2_cw = radius_cw * radius_cw
    reach_cw = radius_cw + (pad + 2) * ch / cw
    r2 = radius_m * radius_m
    width = 2 * half_rows + 1  # rows of a disk
    frames = _sample_frames(x_m, y_m, reach_cw, radius_cw, ch, cw, n_rows, n_cols)
    offsets_cw = np.empty(width)  # the rows' offsets from the base row, ((row - base) + 0.5) ch / cw
    for i in range(width):
        offsets_cw[i] = ((i - half_rows) + 0.5) * ch_over_cw
    # the column intervals [lo, hi] of the disk's rows at this sample and the previous one (the
    # pairs swap roles each sample)
    cur_lo, cur_hi, prev_lo, prev_hi = np.empty(width), np.empty(width), np.empty(width), np.empty(width)
    new_rows = np.empty(width, dtype=np.int64)
    grown = np.empty(width, dtype=np.int64)
    cap = min(width, n_rows) * min(n_cols, 2 * math.ceil(radius_cw) + 3) + 1  # >= a disk's cells
    cell_buf = np.empty(cap, dtype=np.uint64)
    col_buf = np.empty(cap)
    wy_buf = np.empty(cap)
    time_buf = np.empty(cap)
    prev_row0 = 0
    p_base, p_sample, p_centre = 0.0, 0.0, 0.0
    for k in range(n):
        u = _ix(k)
        base, sample_cw, centre = frames[0, u], frames[1, u], frames[2, u]
        row0 = int(base) - half_rows
        i_first = max(0, -row0)  # the disk's rows inside the raster: i_first <= i < i_end
        i_end = min(width, n_rows - row0)
        _disk_intervals(offsets_cw, sample_cw, centre, radius2_cw, n_cols, i_first, i_end, cur_lo, cur_hi)
        k0 = max(k - 1, 0)  # the chord (k0, k) on which the crescent's cells are entered
        t0, x0, y0 = t_s[k0], x_m[k0], y_m[k0]
        dx, dy, dt = x_m[k] - x0, y_m[k] - y0, t_s[k] - t0
        dd = dx * dx + dy * dy
        shift = row0 - prev_row0
        j_first = max(i_first, -shift)  # rows of the predecessor's disk too: 0 <= i + shift < width
        j_end = min(i_end, width - shift)
        if k == 0 or j_first >= j_end:
            j_first = j_end = i_first
        n_new = _rows_with_new_cells(cur_lo, cur_hi, prev_lo, prev_hi, shift, i_first, j_first, j_end, i_end, grown,
                                     new_rows)
        m = 0  # the crescent's cells to score, collected row by row and solved below, all at once
        for e in range(n_new):
            i = new_rows[_ix(e)]
            lo, hi = int(cur_lo[_ix(i)]), int(cur_hi[_ix(i)])
            if lo > hi:
                continue
            row = row0 + i
            j = i + shift
            if k == 0:  # sample 0 has no predecessor: an empty one
                plo, phi = 0, -1
            elif 0 <= j < width:  # a row of the predecessor's disk (inside the raster: computed)
                plo, phi = int(prev_lo[_ix(j)]), int(prev_hi[_ix(j)])
            else:  # a row beyond the predecessor's disk rows (the disk moved by a row or more)
                p_lo, p_hi = _row_interval(((row - p_base) + 0.5) * ch_over_cw, p_sample, p_centre, radius2_cw, n_cols)
                plo, phi = int(p_lo), int(p_hi)
            offset = row * n_cols
            wy = (row + 0.5) * ch - y0
            if plo > phi:  # the whole row interval is new
                m = _collect_cells(lo, hi, offset, wy, t0, best, cell_buf, col_buf, wy_buf, m)
            else:  # left of the previous interval, then right of it
                m = _collect_cells(lo, min(hi, plo - 1), offset, wy, t0, best, cell_buf, col_buf, wy_buf, m)
                m = _collect_cells(max(lo, phi + 1), hi, offset, wy, t0, best, cell_buf, col_buf, wy_buf, m)
        if k == 0:
            for e in range(m):
                time_buf[_ix(e)] = t0
        else:
            _entry_times(m, col_buf, wy_buf, cw, x0, dx, dy, dd, r2, t0, dt, time_buf)
        for e in range(m):
            u = _ix(e)
            cell = cell_buf[u]
            best[cell] = min(best[cell], time_buf[u])
        cur_lo, prev_lo = prev_lo, cur_lo
        cur_hi, prev_hi = prev_hi, cur_hi
        prev_row0 = row0
        p_base, p_sample, p_centre = base, sample_cw, centre


@njit(**JIT)
def fleet_first_visit(t_s, x_m, y_m, starts, radii_m, tol_m, time_tol_s, n_rows, n_cols, ch, cw):
    """(first-visit raster, flat, row-major; -1) for a fleet, or (empty, r) when robot r's times or
    positions are not finite or its times decrease (robots checked in order, none rasterised).

    Robot r's samples are ``[starts[r], starts[r + 1])`` of the concatenated arrays (one call per
    run instead of two per robot). Each robot with a sensing radius is resampled
    (:func:`resample_path`, steps of at most ``sqrt(8 r tol_m)``) and swept
    (:func:`robot_first_visit`); a point sensor (radius 0) covers no cell.
    """
    n_robots = len(starts) - 1
    for r in range(n_robots):
        for k in range(starts[r], starts[r + 1]):
            if not (math.isfinite(t_s[k]) and math.isfinite(x_m[k]) and math.isfinite(y_m[k])):
                return np.empty(0), r
            if k > starts[r] and t_s[k] < t_s[k - 1]:
                return np.empty(0), r
    best = np.full(n_rows * n_cols, np.inf)
    for r in range(n_robots):
        radius_m = radii_m[r]
        if radius_m == 0:
            continue
        a, b = starts[r], starts[r + 1]
        max_step_m = math.sqrt(8.0 * radius_m * tol_m)  # sagitta step^2 / (8 r) <= tol
        rt_s, rx_m, ry_m = resample_path(t_s[a:b], x_m[a:b], y_m[a:b], max_step_m, tol_m, time_tol_s)
        robot_first_visit(rt_s, rx_m, ry_m, radius_m, max_step_m, n_rows, n_cols, ch, cw, best)
    return best, -1
