"""Open-path local search (2-opt + Or-opt with neighbour lists), as simulation.planners.tour."""
from __future__ import annotations

import numpy as np
from numba import njit

from simulation.kernels import JIT
from simulation.kernels.numeric import python_hypot


@njit(**JIT)
def _tour_d(xs, ys, n, a, b):
    """Distance between tour nodes a and b (0 to or from the dummy end node n + 1)."""
    if a > n or b > n:
        return 0.0
    return python_hypot(xs[a] - xs[b], ys[a] - ys[b])


@njit(**JIT)
def _reverse(t, pos, i, j):
    while i < j:
        t[i], t[j] = t[j], t[i]
        pos[t[i]] = i
        pos[t[j]] = j
        i += 1
        j -= 1
    if i == j:
        pos[t[i]] = i


@njit(**JIT)
def _two_opt(t, pos, a, xs, ys, n, neigh, n_neigh, eps, changed):
    last = len(t) - 1
    i = pos[a]
    b = t[i + 1]
    d_ab = _tour_d(xs, ys, n, a, b)
    for k in range(n_neigh[a]):  # successor variant: new edges (a, c), (b, succ c)
        c = neigh[a, k]
        d_ac = _tour_d(xs, ys, n, a, c)
        if d_ac >= d_ab - eps:
            break
        j = pos[c]
        e = t[j + 1]
        if c == b or e == a:
            continue
        if d_ac + _tour_d(xs, ys, n, b, e) - d_ab - _tour_d(xs, ys, n, c, e) < -eps:
            if i < j:
                _reverse(t, pos, i + 1, j)
            else:
                _reverse(t, pos, j + 1, i)
            changed[0], changed[1], changed[2] = b, c, e
            return 3
    if i == 0:  # the start has no removable predecessor edge
        return 0
    p = t[i - 1]
    d_pa = _tour_d(xs, ys, n, p, a)
    for k in range(n_neigh[a]):  # predecessor variant: new edges (a, c), (p, pred c)
        c = neigh[a, k]
        d_ac = _tour_d(xs, ys, n, a, c)
        if d_ac >= d_pa - eps:
            break
        j = pos[c]
        if j == 0 or j == last:
            continue
        e = t[j - 1]
        if c == p or e == a:
            continue
        if d_ac + _tour_d(xs, ys, n, p, e) - d_pa - _tour_d(xs, ys, n, e, c) < -eps:
            if i < j:
                _reverse(t, pos, i, j - 1)
            else:
                _reverse(t, pos, j, i - 1)
            changed[0], changed[1], changed[2] = p, c, e
            return 3
    return 0


@njit(**JIT)
def _or_opt(t, pos, a, xs, ys, n, neigh, n_neigh, eps, changed, segment):
    size = len(t)
    last = size - 1
    i = pos[a]
    for length in (1, 2, 3):
        if i < 1 or i + length - 1 > last - 1:
            return 0
        s_first, s_last = a, t[i + length - 1]
        p, q = t[i - 1], t[i + length]
        gain = _tour_d(xs, ys, n, p, s_first) + _tour_d(xs, ys, n, s_last, q) - _tour_d(xs, ys, n, p, q)
        if gain <= eps:
            continue
        for x in (s_first, s_last):
            for k in range(n_neigh[x]):
                c = neigh[x, k]
                if _tour_d(xs, ys, n, x, c) >= gain:
                    break
                jc = pos[c]
                if i <= jc < i + length:
                    continue
                for ju in (jc - 1, jc):  # insertion edge (t[ju], t[ju + 1]) next to c
                    if ju < 0 or ju >= last or i - 1 <= ju < i + length:
                        continue
                    u, v = t[ju], t[ju + 1]
                    fwd = _tour_d(xs, ys, n, u, s_first) + _tour_d(xs, ys, n, s_last, v)
                    rev = _tour_d(xs, ys, n, u, s_last) + _tour_d(xs, ys, n, s_first, v)
                    if gain - (min(fwd, rev) - _tour_d(xs, ys, n, u, v)) > eps:
                        for m in range(length):
                            segment[m] = t[i + m] if not rev < fwd else t[i + length - 1 - m]
                        for m in range(i, size - length):  # del t[i:i + length]
                            t[m] = t[m + length]
                        at = (ju if ju < i else ju - length) + 1
                        for m in range(size - 1, at + length - 1, -1):  # t[at:at] = segment
                            t[m] = t[m - length]
                        for m in range(length):
                            t[at + m] = segment[m]
                        lo, hi = min(i, at), max(i, at) + length
                        for m in range(lo, min(hi, size)):
                            pos[t[m]] = m
                        changed[0], changed[1], changed[2] = p, q, s_first
                        changed[3], changed[4], changed[5] = s_last, u, v
                        return 6
    return 0


@njit("void(int64[::1], float64[::1], float64[::1], int64[:, ::1], int64[::1], int64[:], boolean, float64)", **JIT)
def local_search(t, xs, ys, neigh, n_neigh, queue_nodes, sweep, eps):
    """2-opt + Or-opt to a local optimum of the tour ``t`` (node ids, in place): the start node
    ``n`` first, the dummy end node ``n + 1`` last, waypoints 0..n-1 between; ``xs``/``ys`` the
    coordinates of nodes 0..n, ``neigh[a, :n_neigh[a]]`` node a's nearest nodes in order.

    The same moves, in the same order, with the same distances (:func:`python_hypot`) and the
    same first-in first-out queue of nodes to examine (``queue_nodes`` first; with ``sweep``, all
    nodes again after any pass that moved, until a pass finds nothing) as
    ``simulation.planners.tour._LocalSearch``'s Python version, so the tours are identical.
    O(nodes x neighbours) per pass, O(nodes) per move. Compiled once, for this signature (what
    ``_LocalSearch.improve`` passes), when the module is imported: kick_search's constant
    ``sweep`` would otherwise compile a second copy for the literal.
    """
    size = len(t)
    n = size - 2
    pos = np.empty(size, dtype=np.int64)
    for k in range(size):
        pos[t[k]] = k
    capacity = size + 1
    queue = np.empty(capacity, dtype=np.int64)
    queued = np.zeros(size, dtype=np.bool_)
    head = 0
    count = 0
    for a in queue_nodes:  # the caller's nodes are distinct
        queue[(head + count) % capacity] = a
        count += 1
        queued[a] = True
    changed = np.empty(6, dtype=np.int64)
    segment = np.empty(3, dtype=np.int64)
    while count:
        moved = False
        while count:
            a = queue[head]
            head = (head + 1) % capacity
            count -= 1
            queued[a] = False
            n_changed = _two_opt(t, pos, a, xs, ys, n, neigh, n_neigh, eps, changed)
            if n_changed == 0:
                n_changed = _or_opt(t, pos, a, xs, ys, n, neigh, n_neigh, eps, changed, segment)
            if n_changed:
                moved = True
                for m in range(-1, n_changed):
                    node = a if m < 0 else changed[m]
                    if node <= n and not queued[node]:
                        queued[node] = True
                        queue[(head + count) % capacity] = node
                        count += 1
        if moved and sweep:
            for k in range(size - 1):
                node = t[k]
                if node <= n and not queued[node]:
                    queued[node] = True
                    queue[(head + count) % capacity] = node
                    count += 1


@njit(**JIT)
def _sorted3(a, b, c):
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    return a, b, c


@njit(**JIT)
def kick_search(best, cuts, first, xs, ys, neigh, n_neigh, eps):
    """The double-bridge kicks ``cuts[first:]`` of ``simulation.planners.tour._LocalSearch.kick``
    on the path ``best`` (waypoint ids), each followed by :func:`local_search` from the nodes at
    its cuts, up to the first whose local optimum differs from ``best``: returns that kick's
    index and path, or ``(len(cuts), best)``. A kick that the search undoes is never kept (its
    length equals best's), so only differing paths go back to the caller, whose numpy length
    decides (the same float sums as the reference, tests/references/tour.py).

    ``cuts[m]`` are three distinct positions c1 < c2 < c3 (any order here, sorted first); the
    trial path is best[:c1] + best[c2:c3] + best[c1:c2] + best[c3:]. O(kicks x search).
    """
    n = len(best)
    t = np.empty(n + 2, dtype=np.int64)
    touched = np.empty(6, dtype=np.int64)
    for m in range(first, len(cuts)):
        c1, c2, c3 = _sorted3(cuts[m, 0], cuts[m, 1], cuts[m, 2])
        t[0] = n
        at = 1
        for lo, hi in ((0, c1), (c2, c3), (c1, c2), (c3, n)):
            for k in range(lo, hi):
                t[at] = best[k]
                at += 1
        t[n + 1] = n + 1
        for k, position in enumerate((c1 - 1, c1, c2 - 1, c2, c3 - 1, min(c3, n - 1))):
            touched[k] = best[position]
        for k in range(1, 6):  # insertion sort (numba's general sort costs seconds of compilation)
            node, at_k = touched[k], k
            while at_k > 0 and touched[at_k - 1] > node:
                touched[at_k] = touched[at_k - 1]
                at_k -= 1
            touched[at_k] = node
        n_queue = 1
        for k in range(1, 6):  # distinct nodes, in increasing order (as sorted(set(...)))
            if touched[k] != touched[n_queue - 1]:
                touched[n_queue] = touched[k]
                n_queue += 1
        local_search(t, xs, ys, neigh, n_neigh, touched[:n_queue], False, eps)
        for k in range(n):
            if t[k + 1] != best[k]:
                return m, t[1:n + 1].copy()
    return len(cuts), best


@njit(**JIT)
def nearest_neighbour_path(xs, ys, start_x, start_y):
    """Greedy nearest-neighbour order from the start, as ``tour._nearest_neighbour_path``: squared
    distances dx * dx + dy * dy (numpy's square and two-term sum), the first minimum among the
    points not yet visited. O(n^2)."""
    n = len(xs)
    left = np.ones(n, dtype=np.bool_)
    order = np.empty(n, dtype=np.int64)
    hx, hy = start_x, start_y
    for k in range(n):
        best = -1
        best_d2 = np.inf
        for i in range(n):
            if left[i]:
                dx = xs[i] - hx
                dy = ys[i] - hy
                d2 = dx * dx + dy * dy
                if best == -1 or d2 < best_d2:
                    best, best_d2 = i, d2
        order[k] = best
        left[best] = False
        hx, hy = xs[best], ys[best]
    return order


@njit(**JIT)
def spanning_tree(iu, ju, by_weight, m):
    """Kruskal's minimum spanning tree as ``tour.christofides_cycle`` (networkx) builds it over the
    m nodes' edges (iu[e] < ju[e], row order) taken in the order ``by_weight`` (their stable sort by
    weight, done by numpy: a stable sort's permutation is unique), each joining two components.
    Returns the tree edges in networkx's EdgeView order (node by node, a node's neighbours in the
    order they joined it, each edge once from its lower end) and the odd-degree nodes, ascending.
    O(m^2) after the sort."""
    parent = np.arange(m)
    adjacency = np.empty((m, m), dtype=np.int64)
    degree = np.zeros(m, dtype=np.int64)
    n_tree = 0
    for e in by_weight:
        if n_tree == m - 1:
            break
        u, v = iu[e], ju[e]
        ru = u
        while parent[ru] != ru:
            ru = parent[ru]
        rv = v
        while parent[rv] != rv:
            rv = parent[rv]
        if ru != rv:
            parent[ru] = rv
            adjacency[u, degree[u]] = v
            degree[u] += 1
            adjacency[v, degree[v]] = u
            degree[v] += 1
            n_tree += 1
    tree = np.empty((n_tree, 2), dtype=np.int64)
    t = 0
    for u in range(m):
        for k in range(degree[u]):
            if adjacency[u, k] > u:
                tree[t, 0], tree[t, 1] = u, adjacency[u, k]
                t += 1
    n_odd = 0
    for u in range(m):
        n_odd += degree[u] % 2
    odd = np.empty(n_odd, dtype=np.int64)
    n_odd = 0
    for u in range(m):
        if degree[u] % 2:
            odd[n_odd] = u
            n_odd += 1
    return tree, odd
