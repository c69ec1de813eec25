"""DARP: the whole iteration (:func:`darp_iterate`), the regions an assignment makes (argmin,
counts, 4-connected components) and their gaps."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulation.kernels import JIT

# Weight of a spanning-tree edge across a region's long axis relative to one along it (1.0):
# Kruskal then takes every edge along the long axis before any across it, which gives long
# straight lanes (few turns for the executor).
CROSS_AXIS_WEIGHT = 2.0


@njit(**JIT)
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


@njit(**JIT)
def squared_distances(mask, n_cols):
    """Exact squared Euclidean distance (cell units, int64) of every cell of a flat row-major grid
    ``n_cols`` wide to the nearest cell of ``mask``, which holds one or more: Meijster, Roerdink
    and Hesselink's two-pass transform, integer arithmetic throughout (a column pass of vertical
    distances, then per row the lower envelope of the parabolas they define). O(cells).
    """
    n_cells = len(mask)
    n_rows = n_cells // n_cols
    far = n_rows + n_cols  # a column without a mask cell: farther than any cell of the grid
    vertical = np.empty(n_cells, dtype=np.int64)
    for col in range(n_cols):
        run = far
        for row in range(n_rows):
            run = 0 if mask[row * n_cols + col] else min(run + 1, far)
            vertical[row * n_cols + col] = run
        for row in range(n_rows - 2, -1, -1):
            below = vertical[(row + 1) * n_cols + col] + 1
            vertical[row * n_cols + col] = min(vertical[row * n_cols + col], below)
    out = np.empty(n_cells, dtype=np.int64)
    apex = np.empty(n_cols, dtype=np.int64)  # columns whose parabolas form the lower envelope
    start = np.empty(n_cols, dtype=np.int64)  # where each takes over
    for row in range(n_rows):
        g = vertical[row * n_cols:(row + 1) * n_cols]
        q = 0
        apex[0], start[0] = 0, 0
        for u in range(1, n_cols):
            while q >= 0:  # squares as products: numba's integer power costs seconds of compilation
                rise, run, g_apex = start[q] - apex[q], start[q] - u, g[apex[q]]
                if not rise * rise + g_apex * g_apex > run * run + g[u] * g[u]:
                    break
                q -= 1
            if q < 0:
                q = 0
                apex[0], start[0] = u, 0
            else:
                i = apex[q]
                w = 1 + (u * u - i * i + g[u] * g[u] - g[i] * g[i]) // (2 * (u - i))
                if w < n_cols:
                    q += 1
                    apex[q], start[q] = u, w
        for u in range(n_cols - 1, -1, -1):
            run, g_apex = u - apex[q], g[apex[q]]
            out[row * n_cols + u] = run * run + g_apex * g_apex
            if u == start[q]:
                q -= 1
    return out


@njit(**JIT)
def darp_gap(assignment, component, anchored, start_flat, robot, n_cols, polygon):
    """The connectivity term's distance gap of a disconnected region: for every cell,
    ``d(cell, home) - d(cell, stray)`` in cell units, each distance the square root of the exact
    integer squared distance to the nearest such cell (:func:`squared_distances`, as the
    Euclidean distance transform computes it). Home is the robot's start component (on a polygon
    map: its anchored components), stray the rest of its region. O(cells).
    """
    n_cells = len(assignment)
    home_component = component[start_flat[robot]]
    home = np.zeros(n_cells, dtype=np.bool_)
    stray = np.zeros(n_cells, dtype=np.bool_)
    for c in range(n_cells):
        if assignment[c] != robot:
            continue
        is_home = anchored[component[c]] if polygon else component[c] == home_component
        home[c] = is_home
        stray[c] = not is_home
    d_home = squared_distances(home, n_cols)
    d_stray = squared_distances(stray, n_cols)
    gap = np.empty(n_cells)
    for c in range(n_cells):
        gap[c] = math.sqrt(float(d_home[c])) - math.sqrt(float(d_stray[c]))
    return gap


@njit(**JIT)
def darp_iterate(log_eval, allowed, start_flat, free, link_h, link_v, restricted, n_cols, polygon, targets,
                 max_iter, relax_every, max_threshold, balance_gain, connectivity_variation, random_level, rng):
    """The DARP iteration of ``simulation.planners.darp.darp_partition`` on the log evaluations
    ``log_eval`` (robots, cells; updated in place), ``allowed`` (robots, cells) the pairs the
    renormalising maximum runs over, ``rng`` the numpy Generator the noise is drawn from.

    Returns ``(converged, iteration, threshold, assignment)``: the most balanced all-connected
    assignment (flat) when converged, else the iteration and threshold the loop stopped at.

    Same operations as the reference's array program (tests/references/darp.py), element by
    element and in its order:
    the updates are elementwise (``+``, ``*``, ``/``, ``log1p``: glibc's, which numpy's float64
    ufunc calls on CPUs without AVX-512), the noise is drawn in C order with numpy's own
    ``uniform`` (``low + range * next_double``, advancing ``rng``'s state as the array call
    would), and the reductions are maxima and minima, whose result does not depend on order.
    O(iterations x robots x cells), plus ``darp_gap`` per disconnected region.
    """
    n_robots, n_cells = log_eval.shape
    threshold = 1.0
    best_imbalance = np.inf
    best_assignment = np.full(n_cells, -1, dtype=np.int64)
    gain = np.full(n_robots, balance_gain)
    previous_error = np.zeros(n_robots)
    iteration = 0
    for iteration in range(max_iter + 1):
        assignment, counts, component, n_components, anchored = darp_regions(
            log_eval, start_flat, free, link_h, link_v, restricted, n_cols, polygon)
        imbalance = 0.0
        connected = True
        for r in range(n_robots):
            imbalance = max(imbalance, abs(counts[r] - targets[r]))
            connected = connected and n_components[r] == 1
        if connected and imbalance < best_imbalance:
            best_imbalance = imbalance
            for c in range(n_cells):
                best_assignment[c] = assignment[c]
        if iteration > 0 and iteration % relax_every == 0:
            if threshold + 1.0 > max_threshold:
                break
            threshold += 1.0
        if best_imbalance <= threshold:
            return True, iteration, threshold, best_assignment
        if iteration == max_iter:
            break
        # The balance term m_i, the connectivity term C_i (disconnected regions) and the random
        # term R_i, added to each element in that order; R_i is drawn in C order.
        top = -np.inf
        for r in range(n_robots):
            error = (counts[r] - targets[r]) / targets[r]
            if error * previous_error[r] < 0:
                gain[r] = 0.5 * gain[r]
            else:
                gain[r] = min(1.2 * gain[r], balance_gain)
            previous_error[r] = error
            step = math.log1p(gain[r] * error)
            connect = n_components[r] > 1
            if connect:
                gap = darp_gap(assignment, component, anchored, start_flat, r, n_cols, polygon)
                low, high = gap[0], gap[0]  # min and max (no NaN, no -0.0: any order gives these)
                for c in range(1, n_cells):
                    low = min(low, gap[c])
                    high = max(high, gap[c])
                span = high - low
                connect = span > 0
            for c in range(n_cells):
                value = log_eval[r, c] + step
                if connect:
                    value += math.log1p(connectivity_variation * (2.0 * (gap[c] - low) / span - 1.0))
                value += math.log1p(rng.uniform(-random_level, random_level))
                log_eval[r, c] = value
                if allowed[r, c] and value > top:
                    top = value
        for r in range(n_robots):  # one common factor for every robot: the argmin is unchanged
            for c in range(n_cells):
                log_eval[r, c] -= top
    return False, iteration, threshold, best_assignment


@njit(**JIT)
def kruskal_tree(n_nodes, u, v, weight, order):
    """Kruskal's minimum spanning forest of the graph with edges ``(u[k], v[k])`` of ``weight[k]``,
    taking the edges in ``order`` (ascending weight; sorted by numpy, because a compiled sort costs
    seconds of compilation per machine).

    Returns ``(chosen, tied)``: a mask of the forest's edges, and whether two weights are equal.
    With distinct weights the minimum spanning forest is unique, so it is scipy's
    ``minimum_spanning_tree``; with ties scipy's sort order picks among them and the caller must
    ask scipy. Comparisons only. O(E) after the sort.
    """
    n_edges = len(weight)
    tied = False
    for k in range(1, n_edges):
        tied = tied or weight[order[k]] == weight[order[k - 1]]
    parent = np.arange(n_nodes)
    chosen = np.zeros(n_edges, dtype=np.bool_)
    for k in order:
        a, b = u[k], v[k]
        while parent[a] != a:  # path halving
            parent[a] = parent[parent[a]]
            a = parent[a]
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        if a != b:
            parent[max(a, b)] = min(a, b)
            chosen[k] = True
    return chosen, tied


@njit(**JIT)
def _bounding_box(cells_rc):
    """Lowest row and column of the cells (k >= 1, 2) and the box's numbers of rows and columns."""
    row_lo, row_hi, col_lo, col_hi = cells_rc[0, 0], cells_rc[0, 0], cells_rc[0, 1], cells_rc[0, 1]
    for k in range(1, len(cells_rc)):
        row_lo, row_hi = min(row_lo, cells_rc[k, 0]), max(row_hi, cells_rc[k, 0])
        col_lo, col_hi = min(col_lo, cells_rc[k, 1]), max(col_hi, cells_rc[k, 1])
    return row_lo, col_lo, row_hi - row_lo + 1, col_hi - col_lo + 1


@njit(**JIT)
def stc_tree_candidates(cells_rc):
    """The 4-neighbour cell pairs of a region, for its spanning tree: ``(u, v, weight, distinct)``,
    pairs ``(u[k], v[k])`` of indices into ``cells_rc`` (horizontal pairs first, then vertical,
    each row-major over the region's bounding box), their weight before the jitter (1 along the
    longer side of the box, ``CROSS_AXIS_WEIGHT`` across it) and whether the cells are distinct. O(box cells).
    """
    m = len(cells_rc)
    row_lo, col_lo, n_rows, n_cols = _bounding_box(cells_rc)
    index = np.full((n_rows, n_cols), -1, dtype=np.int64)
    distinct = True
    for k in range(m):
        r, c = cells_rc[k, 0] - row_lo, cells_rc[k, 1] - col_lo
        distinct = distinct and index[r, c] < 0
        index[r, c] = k
    horizontal_preferred = n_cols >= n_rows
    u = np.empty(2 * m, dtype=np.int64)
    v = np.empty(2 * m, dtype=np.int64)
    weight = np.empty(2 * m)
    n = 0
    for r in range(n_rows):
        for c in range(n_cols - 1):
            if index[r, c] >= 0 and index[r, c + 1] >= 0:
                u[n], v[n], weight[n] = index[r, c], index[r, c + 1], 1.0 if horizontal_preferred else CROSS_AXIS_WEIGHT
                n += 1
    for r in range(n_rows - 1):
        for c in range(n_cols):
            if index[r, c] >= 0 and index[r + 1, c] >= 0:
                u[n], v[n], weight[n] = index[r, c], index[r + 1, c], CROSS_AXIS_WEIGHT if horizontal_preferred else 1.0
                n += 1
    return u[:n], v[:n], weight[:n], distinct


@njit(**JIT)
def stc_moves(cells_rc, tree_edges):
    """What each tree edge does to the cells' sub-cell 4-cycles: ``(moves, adjacent)``, row k the
    two sides dropped and the two links added by edge k as sub-cell pairs ``(p1, q1, ..., p4, q4)``
    (``simulation.planners.stc.circumnavigation_loop``), and whether every edge joins two
    4-adjacent cells of the region. O(edges).
    """
    m = len(cells_rc)
    moves = np.empty((len(tree_edges), 8), dtype=np.int64)
    for k in range(len(tree_edges)):
        a, b = tree_edges[k, 0], tree_edges[k, 1]
        if not (0 <= a < m and 0 <= b < m):
            return moves, False
        dr, dc = cells_rc[b, 0] - cells_rc[a, 0], cells_rc[b, 1] - cells_rc[a, 1]
        if abs(dr) + abs(dc) != 1:
            return moves, False
        if dr < 0 or dc < 0:  # from the lower-left cell to its neighbour
            a, b, dr, dc = b, a, -dr, -dc
        if dc == 1:  # b east of a: a's right side and b's left side go, the facing corners join
            moves[k, 0], moves[k, 1], moves[k, 2], moves[k, 3] = 4 * a + 1, 4 * a + 2, 4 * b + 3, 4 * b + 0
            moves[k, 4], moves[k, 5], moves[k, 6], moves[k, 7] = 4 * a + 1, 4 * b + 0, 4 * a + 2, 4 * b + 3
        else:  # b north of a: a's top side and b's bottom side go
            moves[k, 0], moves[k, 1], moves[k, 2], moves[k, 3] = 4 * a + 2, 4 * a + 3, 4 * b + 0, 4 * b + 1
            moves[k, 4], moves[k, 5], moves[k, 6], moves[k, 7] = 4 * a + 3, 4 * b + 0, 4 * a + 2, 4 * b + 1
    return moves, True


@njit(**JIT)
def stc_walk(cells_rc, moves, first):
    """The sub-cells (row, col) of the circumnavigation loop: the cells' 4-cycles of sub-cells
    with the ``moves`` (:func:`stc_moves`) applied, walked from sub-cell 0 (corner 0 of cell 0)
    to its neighbour ``first``, then always on to the neighbour not just left. Sub-cell ids are
    ``4 * cell + corner``, side s of a cell joins corners s and s + 1 (mod 4). Returns an empty
    array when the result is not one cycle through all 4m sub-cells (not a spanning tree). O(m).
    """
    n = 4 * len(cells_rc)
    side = np.ones(n, dtype=np.bool_)  # side s of cell c, at 4 c + s
    for k in range(len(moves)):
        side[moves[k, 0]] = False  # a dropped side starts at its first corner
        side[moves[k, 2]] = False
    neighbour = np.full((n, 2), -1, dtype=np.int64)
    degree = np.zeros(n, dtype=np.int64)
    failed = np.empty((0, 2), dtype=np.int64)
    for k in range(n + 2 * len(moves)):
        if k < n:
            if not side[k]:
                continue
            p, q = k, k - k % 4 + (k + 1) % 4
        else:
            j = k - n
            p, q = moves[j // 2, 4 + 2 * (j % 2)], moves[j // 2, 5 + 2 * (j % 2)]
            if neighbour[p, 0] == q or neighbour[p, 1] == q:
                continue  # the same link again (an edge given twice): a set holds it once
        if degree[p] == 2 or degree[q] == 2:
            return failed
        neighbour[p, degree[p]] = q
        neighbour[q, degree[q]] = p
        degree[p] += 1
        degree[q] += 1
    if neighbour[0, 0] != first and neighbour[0, 1] != first:
        return failed
    seen = np.zeros(n, dtype=np.bool_)
    out = np.empty((n, 2), dtype=np.int64)
    previous = neighbour[0, 1] if neighbour[0, 0] == first else neighbour[0, 0]  # so the first step is to first
    current = 0
    for k in range(n):
        if seen[current] or degree[current] != 2:
            return failed
        seen[current] = True
        cell, corner = current // 4, current % 4
        out[k, 0] = 2 * cells_rc[cell, 0] + (corner == 2 or corner == 3)
        out[k, 1] = 2 * cells_rc[cell, 1] + (corner == 1 or corner == 2)
        nxt = neighbour[current, 0] if neighbour[current, 0] != previous else neighbour[current, 1]
        previous, current = current, nxt
    return out


@njit(**JIT)
def cell_components(cells_rc):
    """4-connected component label of each of the cells ``cells_rc`` (k, 2), labels numbered in
    the order of each component's first cell (as ``scipy.sparse.csgraph.connected_components``
    numbers them). Returns ``(labels, n_components)``. O(k + box cells)."""
    m = len(cells_rc)
    row_lo, col_lo, n_rows, n_cols = _bounding_box(cells_rc)
    index = np.full((n_rows, n_cols), -1, dtype=np.int64)
    for k in range(m):
        index[cells_rc[k, 0] - row_lo, cells_rc[k, 1] - col_lo] = k
    labels = np.full(m, -1, dtype=np.int64)
    stack = np.empty(m, dtype=np.int64)
    n_labels = 0
    for seed in range(m):
        if labels[seed] >= 0:
            continue
        labels[seed] = n_labels
        stack[0] = seed
        top = 1
        while top:
            top -= 1
            k = stack[top]
            r, c = cells_rc[k, 0] - row_lo, cells_rc[k, 1] - col_lo
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr < n_rows and 0 <= cc < n_cols and index[rr, cc] >= 0 and labels[index[rr, cc]] < 0:
                    labels[index[rr, cc]] = n_labels
                    stack[top] = index[rr, cc]
                    top += 1
        n_labels += 1
    return labels, n_labels


@njit(**JIT)
def nearest_subcell(subcells_rc, width_m, height_m, x_m, y_m):
    """Index of the first sub-cell (row, col) whose centre ``((col + 0.5) width, (row + 0.5)
    height)`` is nearest to ``(x_m, y_m)``: ``numpy.argmin`` of ``numpy.hypot`` of the offsets,
    the same libm ``hypot`` on the same operands. O(k)."""
    best, best_d = 0, np.inf
    for k in range(len(subcells_rc)):
        d = math.hypot((subcells_rc[k, 1] + 0.5) * width_m - x_m, (subcells_rc[k, 0] + 0.5) * height_m - y_m)
        if d < best_d:
            best, best_d = k, d
    return best


@njit(**JIT)
def turn_mask(path_rc):
    """Which points of a (k >= 2, 2) grid path start or end a straight run: the two ends and every
    point where the step changes. Integer comparisons only. O(k)."""
    k = len(path_rc)
    keep = np.ones(k, dtype=np.bool_)
    for i in range(1, k - 1):
        keep[i] = (path_rc[i, 0] - path_rc[i - 1, 0] != path_rc[i + 1, 0] - path_rc[i, 0]
                   or path_rc[i, 1] - path_rc[i - 1, 1] != path_rc[i + 1, 1] - path_rc[i, 1])
    return keep
