"""Maximum-weight matching (Edmonds' blossom algorithm) with networkx's choices, for Christofides.

Why compiled, and why networkx's choices: Christofides' matching step (``tour.christofides_cycle``)
must return the very matching ``networkx.max_weight_matching`` returns, because near-ties among
the odd-degree nodes of grid-like waypoints are settled by networkx's floating-point path; the
networkx code spent ~40% of the AGD planner's CPU on Python dicts and generators. This kernel is
the same algorithm (networkx 3.x's ``max_weight_matching(G, maxcardinality=True)``), loop for
loop and floating-point operation for operation, on arrays; the tests compare the two.

State layout: vertices are 0..k-1, non-trivial blossoms ids k..2k-1 (reused from a free list;
``order`` lists the live ones in creation order, the order networkx's dicts iterate them in).
Per id: ``label`` (0 none, 1 S, 2 T, 5 S with scanBlossom's breadcrumb), the label edge
``le_v/le_w`` and best edge ``be_v/be_w`` (-1: None), ``parent`` (-1: top level), ``base``.
Per blossom: children ``childs[b, :nchild[b]]`` from the base around, connecting edges
``ed_v/ed_w`` (``b.edges``), least-slack edges to neighbouring S-blossoms ``mb_v/mb_w[b, :nmb[b]]``
(``nmb`` -1: None) and the dual ``bdual``.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from simulation.kernels import JIT


@njit(**JIT)
def _leaves(b, k, childs, nchild):
    """The vertices of blossom (or vertex) ``b`` in the order networkx's ``Blossom.leaves``
    yields them: a stack of the children popped from the end, a sub-blossom's children pushed."""
    out = [b]
    if b < k:
        return out
    out.pop()
    stack = [childs[b, i] for i in range(nchild[b])]
    while len(stack):
        t = stack.pop()
        if t >= k:
            for i in range(nchild[t]):
                stack.append(childs[t, i])
        else:
            out.append(t)
    return out


@njit(**JIT)
def _wrap(j, n):
    """Python's list index j (negative from the end) into a list of length n."""
    return j + n if j < 0 else j


@njit(**JIT)
def _slack(dualvar, weight, v, w):
    return dualvar[v] + dualvar[w] - 2 * weight[v, w]


@njit(**JIT)
def _assign_label(w, t, v, k, inblossom, label, le_v, le_w, be_v, be_w, base_of, mate, childs, nchild, queue):
    """networkx's assignLabel (its tail recursion for T labels as a loop)."""
    while True:
        b = inblossom[w]
        label[w] = t
        label[b] = t
        le_v[w] = v
        le_v[b] = v
        le_w[w] = w if v >= 0 else -1
        le_w[b] = le_w[w]
        be_v[w] = -1
        be_v[b] = -1
        be_w[w] = -1
        be_w[b] = -1
        if t == 1:
            for leaf in _leaves(b, k, childs, nchild):
                queue.append(leaf)
            return
        base = base_of[b]
        w, t, v = mate[base], 1, base


@njit(**JIT)
def _scan_blossom(v, w, inblossom, label, le_v, base_of):
    """networkx's scanBlossom: the base of the new blossom v-w closes, or -1 for an augmenting path."""
    path = [0 for _ in range(0)]
    base = -1
    while v != -1:
        b = inblossom[v]
        if label[b] & 4:
            base = base_of[b]
            break
        path.append(b)
        label[b] = 5
        if le_v[b] == -1:
            v = -1
        else:
            v = le_v[b]
            b = inblossom[v]
            v = le_v[b]
        if w != -1:
            v, w = w, v
    for b in path:
        label[b] = 1
    return base


@njit(**JIT)
def _add_blossom(base, v, w, k, weight, dualvar, inblossom, label, le_v, le_w, be_v, be_w, base_of,
                 parent, bdual, childs, nchild, ed_v, ed_w, mb_v, mb_w, nmb, free_ids, order, queue,
                 to_key, keys, kv, kw):
    """networkx's addBlossom: a new S-blossom on the cycle closed by edge (v, w)."""
    bb = inblossom[base]
    bv = inblossom[v]
    bw = inblossom[w]
    b = free_ids.pop()
    order.append(b)
    base_of[b] = base
    parent[b] = -1
    parent[bb] = b
    path = [0 for _ in range(0)]
    pv = [v]
    pw = [w]
    while bv != bb:
        parent[bv] = b
        path.append(bv)
        pv.append(le_v[bv])
        pw.append(le_w[bv])
        v = le_v[bv]
        bv = inblossom[v]
    path.append(bb)
    path.reverse()
    pv.reverse()
    pw.reverse()
    while bw != bb:
        parent[bw] = b
        path.append(bw)
        pv.append(le_w[bw])
        pw.append(le_v[bw])
        w = le_v[bw]
        bw = inblossom[w]
    nchild[b] = len(path)
    for i in range(len(path)):
        childs[b, i] = path[i]
        ed_v[b, i] = pv[i]
        ed_w[b, i] = pw[i]
    label[b] = 1
    le_v[b] = le_v[bb]
    le_w[b] = le_w[bb]
    bdual[b] = 0.0
    for leaf in _leaves(b, k, childs, nchild):
        if label[inblossom[leaf]] == 2:
            queue.append(leaf)
        inblossom[leaf] = b
    # bestedgeto: per neighbouring S-blossom bj its least-slack edge, keys in first-seen order.
    n_keys = 0
    for bv in path:
        ni = [0 for _ in range(0)]
        nj = [0 for _ in range(0)]
        if bv >= k and nmb[bv] >= 0:
            for m in range(nmb[bv]):
                ni.append(mb_v[bv, m])
                nj.append(mb_w[bv, m])
            nmb[bv] = -1
        else:
            for leaf in _leaves(bv, k, childs, nchild):
                for u in range(k):  # G.neighbors(leaf): every other vertex, in index order
                    if u != leaf:
                        ni.append(leaf)
                        nj.append(u)
        for m in range(len(ni)):
            i, j = ni[m], nj[m]
            if inblossom[j] == b:
                i, j = j, i
            bj = inblossom[j]
            if bj != b and label[bj] == 1:
                slot = to_key[bj]
                if slot < 0:
                    to_key[bj] = n_keys
                    keys[n_keys] = bj
                    kv[n_keys] = ni[m]
                    kw[n_keys] = nj[m]
                    n_keys += 1
                elif _slack(dualvar, weight, i, j) < _slack(dualvar, weight, kv[slot], kw[slot]):
                    kv[slot] = ni[m]
                    kw[slot] = nj[m]
        be_v[bv] = -1
        be_w[bv] = -1
    nmb[b] = n_keys
    best_v, best_w, best_slack = -1, -1, 0.0
    for m in range(n_keys):
        mb_v[b, m] = kv[m]
        mb_w[b, m] = kw[m]
        to_key[keys[m]] = -1
        s = _slack(dualvar, weight, kv[m], kw[m])
        if best_v == -1 or s < best_slack:
            best_v, best_w, best_slack = kv[m], kw[m], s
    be_v[b] = best_v
    be_w[b] = best_w


@njit(**JIT)
def _relabel_expanded(b, k, inblossom, label, le_v, le_w, be_v, be_w, base_of, mate, childs, nchild,
                      ed_v, ed_w, allow, queue):
    """The T-blossom case of networkx's expandBlossom (not at the end of a stage): relabel the
    children on the even path from the entry child to the base."""
    n = nchild[b]
    entry = inblossom[le_w[b]]
    j = 0
    while childs[b, j] != entry:
        j += 1
    if j & 1:
        j -= n
        jstep = 1
    else:
        jstep = -1
    v, w = le_v[b], le_w[b]
    while j != 0:
        if jstep == 1:
            p, q = ed_v[b, _wrap(j, n)], ed_w[b, _wrap(j, n)]
        else:
            q, p = ed_v[b, _wrap(j - 1, n)], ed_w[b, _wrap(j - 1, n)]
        label[w] = 0
        label[q] = 0
        _assign_label(w, 2, v, k, inblossom, label, le_v, le_w, be_v, be_w, base_of, mate, childs, nchild, queue)
        allow[p, q] = True
        allow[q, p] = True
        j += jstep
        if jstep == 1:
            v, w = ed_v[b, _wrap(j, n)], ed_w[b, _wrap(j, n)]
        else:
            w, v = ed_v[b, _wrap(j - 1, n)], ed_w[b, _wrap(j - 1, n)]
        allow[v, w] = True
        allow[w, v] = True
        j += jstep
    bw = childs[b, _wrap(j, n)]
    label[w] = 2
    label[bw] = 2
    le_v[w] = v
    le_v[bw] = v
    le_w[w] = w
    le_w[bw] = w
    be_v[bw] = -1
    be_w[bw] = -1
    j += jstep
    while childs[b, _wrap(j, n)] != entry:
        bv = childs[b, _wrap(j, n)]
        if label[bv] == 1:
            j += jstep
            continue
        if bv >= k:
            v = -1
            for leaf in _leaves(bv, k, childs, nchild):
                v = leaf  # as networkx's for-loop variable: the last leaf if none is labelled
                if label[leaf]:
                    break
        else:
            v = bv
        if label[v]:
            label[v] = 0
            label[mate[base_of[bv]]] = 0
            _assign_label(v, 2, le_v[v], k, inblossom, label, le_v, le_w, be_v, be_w, base_of, mate,
                          childs, nchild, queue)
        j += jstep


@njit(**JIT)
def _expand_blossom(b, endstage, k, inblossom, label, le_v, le_w, be_v, be_w, base_of, parent, bdual,
                    mate, childs, nchild, ed_v, ed_w, allow, free_ids, order, queue, stk_b, stk_i):
    """networkx's expandBlossom: its generator recursion (into zero-dual sub-blossoms at the end
    of a stage) as an explicit stack of (blossom, next child)."""
    top = 0
    stk_b[0] = b
    stk_i[0] = 0
    while top >= 0:
        x, i = stk_b[top], stk_i[top]
        if i < nchild[x]:
            stk_i[top] = i + 1
            s = childs[x, i]
            parent[s] = -1
            if s >= k:
                if endstage and bdual[s] == 0:
                    top += 1
                    stk_b[top] = s
                    stk_i[top] = 0
                else:
                    for leaf in _leaves(s, k, childs, nchild):
                        inblossom[leaf] = s
            else:
                inblossom[s] = s
            continue
        if not endstage and label[x] == 2:
            _relabel_expanded(x, k, inblossom, label, le_v, le_w, be_v, be_w, base_of, mate, childs,
                              nchild, ed_v, ed_w, allow, queue)
        label[x] = 0
        le_v[x] = -1
        le_w[x] = -1
        be_v[x] = -1
        be_w[x] = -1
        parent[x] = -1
        order.remove(x)
        free_ids.append(x)
        top -= 1


@njit(**JIT)
def _augment_blossom(b, v, k, parent, base_of, mate, childs, nchild, ed_v, ed_w, frames):
    """networkx's augmentBlossom: its generator recursion as an explicit stack of frames
    (blossom, vertex, stage, i, j, jstep, w, x), stages: 0 enter, 1 loop head, 2 second child,
    3 mate (w, x)."""
    top = 0
    frames[0, 0] = b
    frames[0, 1] = v
    frames[0, 2] = 0
    while top >= 0:
        f = frames[top]
        b = f[0]
        n = nchild[b]
        if f[2] == 0:
            t = f[1]
            while parent[t] != b:
                t = parent[t]
            i = 0
            while childs[b, i] != t:
                i += 1
            f[3] = i
            f[4] = i
            if i & 1:
                f[4] -= n
                f[5] = 1
            else:
                f[5] = -1
            f[2] = 1
            if t >= k:
                top += 1
                frames[top, 0] = t
                frames[top, 1] = f[1]
                frames[top, 2] = 0
            continue
        if f[2] == 1:
            if f[4] == 0:  # rotate the children (and edges) so that the new base child comes first
                i = f[3]
                rc = np.empty(n, dtype=np.int64)
                rv = np.empty(n, dtype=np.int64)
                rw = np.empty(n, dtype=np.int64)
                for m in range(n):
                    rc[m] = childs[b, (i + m) % n]
                    rv[m] = ed_v[b, (i + m) % n]
                    rw[m] = ed_w[b, (i + m) % n]
                childs[b, :n] = rc
                ed_v[b, :n] = rv
                ed_w[b, :n] = rw
                base_of[b] = base_of[childs[b, 0]]
                top -= 1
                continue
            f[4] += f[5]
            j = f[4]
            t = childs[b, _wrap(j, n)]
            if f[5] == 1:
                f[6], f[7] = ed_v[b, _wrap(j, n)], ed_w[b, _wrap(j, n)]
            else:
                f[7], f[6] = ed_v[b, _wrap(j - 1, n)], ed_w[b, _wrap(j - 1, n)]
            f[2] = 2
            if t >= k:
                top += 1
                frames[top, 0] = t
                frames[top, 1] = f[6]
                frames[top, 2] = 0
            continue
        if f[2] == 2:
            f[4] += f[5]
            t = childs[b, _wrap(f[4], n)]
            f[2] = 3
            if t >= k:
                top += 1
                frames[top, 0] = t
                frames[top, 1] = f[7]
                frames[top, 2] = 0
            continue
        mate[f[6]] = f[7]
        mate[f[7]] = f[6]
        f[2] = 1


@njit(**JIT)
def _augment_matching(v, w, k, inblossom, le_v, le_w, parent, base_of, mate, childs, nchild, ed_v, ed_w,
                      frames):
    """networkx's augmentMatching along the path through edge (v, w)."""
    for side in range(2):
        s, j = (v, w) if side == 0 else (w, v)
        while True:
            bs = inblossom[s]
            if bs >= k:
                _augment_blossom(bs, s, k, parent, base_of, mate, childs, nchild, ed_v, ed_w, frames)
            mate[s] = j
            if le_v[bs] == -1:
                break
            t = le_v[bs]
            bt = inblossom[t]
            s, j = le_v[bt], le_w[bt]
            if bt >= k:
                _augment_blossom(bt, j, k, parent, base_of, mate, childs, nchild, ed_v, ed_w, frames)
            mate[j] = s


@njit(**JIT)
def max_weight_matching(weight):
    """Maximum-cardinality maximum-weight matching of the complete graph on vertices 0..k-1 with
    float edge weights ``weight`` (symmetric k x k, diagonal unused): ``mate[v]`` (-1 unmatched).

    networkx's ``max_weight_matching(G, maxcardinality=True)`` run on that graph built with
    edges (u, v), u < v, in row order (so a vertex's neighbours come in index order): every
    loop visits vertices, neighbours, blossoms, leaves and children in networkx's order, and
    every dual update, slack and comparison is the same floating-point operation, so that tied
    or nearly tied slacks lead to the same choices and the same matching. O(k^3).
    """
    k = len(weight)
    n_ids = 2 * k
    mate = np.full(k, -1, dtype=np.int64)
    if k < 2:
        return mate
    max_w = 0.0
    for u in range(k):
        for v in range(u + 1, k):
            max_w = max(max_w, weight[u, v])  # networkx: if wt > maxweight
    label = np.zeros(n_ids, dtype=np.int64)
    le_v = np.full(n_ids, -1, dtype=np.int64)
    le_w = np.full(n_ids, -1, dtype=np.int64)
    be_v = np.full(n_ids, -1, dtype=np.int64)
    be_w = np.full(n_ids, -1, dtype=np.int64)
    inblossom = np.arange(k)
    parent = np.full(n_ids, -1, dtype=np.int64)
    base_of = np.arange(n_ids)
    dualvar = np.full(k, max_w)
    bdual = np.zeros(n_ids)
    childs = np.zeros((n_ids, k + 1), dtype=np.int64)
    nchild = np.zeros(n_ids, dtype=np.int64)
    ed_v = np.zeros((n_ids, k + 1), dtype=np.int64)
    ed_w = np.zeros((n_ids, k + 1), dtype=np.int64)
    mb_v = np.zeros((n_ids, n_ids), dtype=np.int64)
    mb_w = np.zeros((n_ids, n_ids), dtype=np.int64)
    nmb = np.full(n_ids, -1, dtype=np.int64)
    allow = np.zeros((k, k), dtype=np.bool_)
    free_ids = [n_ids - 1 - i for i in range(k)]
    order = [0 for _ in range(0)]
    queue = [0 for _ in range(0)]
    to_key = np.full(n_ids, -1, dtype=np.int64)
    keys = np.zeros(n_ids, dtype=np.int64)
    kv = np.zeros(n_ids, dtype=np.int64)
    kw = np.zeros(n_ids, dtype=np.int64)
    frames = np.zeros((n_ids + 1, 8), dtype=np.int64)
    stk_b = np.zeros(n_ids + 1, dtype=np.int64)
    stk_i = np.zeros(n_ids + 1, dtype=np.int64)
    while True:  # one stage per augmentation
        label[:] = 0
        le_v[:] = -1
        le_w[:] = -1
        be_v[:] = -1
        be_w[:] = -1
        for b in order:
            nmb[b] = -1
        allow[:, :] = False
        queue.clear()
        for v in range(k):
            if mate[v] == -1 and label[inblossom[v]] == 0:
                _assign_label(v, 1, -1, k, inblossom, label, le_v, le_w, be_v, be_w, base_of, mate, childs,
                              nchild, queue)
        augmented = False
        while True:
            while len(queue) and not augmented:
                v = queue.pop()
                for w in range(k):
                    if w == v:
                        continue
                    bv = inblossom[v]
                    bw = inblossom[w]
                    if bv == bw:
                        continue
                    kslack = 0.0
                    if not allow[v, w]:
                        kslack = _slack(dualvar, weight, v, w)
                        if kslack <= 0:
                            allow[v, w] = True
                            allow[w, v] = True
                    if allow[v, w]:
                        if label[bw] == 0:
                            _assign_label(w, 2, v, k, inblossom, label, le_v, le_w, be_v, be_w, base_of, mate,
                                          childs, nchild, queue)
                        elif label[bw] == 1:
                            base = _scan_blossom(v, w, inblossom, label, le_v, base_of)
                            if base != -1:
                                _add_blossom(base, v, w, k, weight, dualvar, inblossom, label, le_v, le_w, be_v,
                                             be_w, base_of, parent, bdual, childs, nchild, ed_v, ed_w, mb_v,
                                             mb_w, nmb, free_ids, order, queue, to_key, keys, kv, kw)
                            else:
                                _augment_matching(v, w, k, inblossom, le_v, le_w, parent, base_of, mate, childs,
                                                  nchild, ed_v, ed_w, frames)
                                augmented = True
                                break
                        elif label[w] == 0:
                            label[w] = 2
                            le_v[w] = v
                            le_w[w] = w
                    elif label[bw] == 1:
                        if be_v[bv] == -1 or kslack < _slack(dualvar, weight, be_v[bv], be_w[bv]):
                            be_v[bv] = v
                            be_w[bv] = w
                    elif label[w] == 0 and (be_v[w] == -1 or kslack < _slack(dualvar, weight, be_v[w], be_w[w])):
                        be_v[w] = v
                        be_w[w] = w
            if augmented:
                break
            deltatype = -1
            delta = 0.0
            d_v, d_w, d_b = -1, -1, -1
            for v in range(k):
                if label[inblossom[v]] == 0 and be_v[v] != -1:
                    d = _slack(dualvar, weight, be_v[v], be_w[v])
                    if deltatype == -1 or d < delta:
                        delta, deltatype, d_v, d_w = d, 2, be_v[v], be_w[v]
            for m in range(k + len(order)):  # networkx's blossomparent: vertices, then blossoms
                b = m if m < k else order[m - k]
                if parent[b] == -1 and label[b] == 1 and be_v[b] != -1:
                    d = _slack(dualvar, weight, be_v[b], be_w[b]) / 2.0
                    if deltatype == -1 or d < delta:
                        delta, deltatype, d_v, d_w = d, 3, be_v[b], be_w[b]
            for b in order:
                if parent[b] == -1 and label[b] == 2 and (deltatype == -1 or bdual[b] < delta):
                    delta, deltatype, d_b = bdual[b], 4, b
            if deltatype == -1:
                deltatype = 1
                lowest = dualvar.min()
                delta = lowest if lowest > 0 else 0.0  # Python's max(0, lowest)
            for v in range(k):
                if label[inblossom[v]] == 1:
                    dualvar[v] -= delta
                elif label[inblossom[v]] == 2:
                    dualvar[v] += delta
            for b in order:
                if parent[b] == -1:
                    if label[b] == 1:
                        bdual[b] += delta
                    elif label[b] == 2:
                        bdual[b] -= delta
            if deltatype == 1:
                break
            if deltatype == 2 or deltatype == 3:
                allow[d_v, d_w] = True
                allow[d_w, d_v] = True
                queue.append(d_v)
            else:
                _expand_blossom(d_b, False, k, inblossom, label, le_v, le_w, be_v, be_w, base_of, parent, bdual,
                                mate, childs, nchild, ed_v, ed_w, allow, free_ids, order, queue, stk_b, stk_i)
        if not augmented:
            break
        for b in list(order):
            if b in order and parent[b] == -1 and label[b] == 1 and bdual[b] == 0:
                _expand_blossom(b, True, k, inblossom, label, le_v, le_w, be_v, be_w, base_of, parent, bdual,
                                mate, childs, nchild, ed_v, ed_w, allow, free_ids, order, queue, stk_b, stk_i)
    return mate


@njit(**JIT)
def unique_min_matching(w, gap):
    """The dynamic programme of ``tour._unique_min_matching`` on the k x k weights ``w``: over
    node subsets (bit masks), the best and second-best weight of a perfect matching of subset S
    pair S's lowest node i with each j in S over the best and second-best of S - {i, j}; the
    same sums, the first minimum over j (numpy's argmin), the second smallest (numpy's
    partition). Returns ``(unique, mate_of)``: whether the second-best exceeds the best by more
    than ``gap``, and then each node's partner. O(k 2^k)."""
    k = len(w)
    n_sets = 1 << k
    best = np.full(n_sets, np.inf)
    second = np.full(n_sets, np.inf)
    best[0] = 0.0
    for i in range(k - 2, -1, -1):
        for r in range(1 << (k - 1 - i)):
            rest = r << (i + 1)  # a subset of the nodes above i
            lowest_value, lowest_j, runner_up = np.inf, i + 1, np.inf
            for j in range(i + 1, k):
                value = w[i, j] + best[rest ^ (1 << j)] if (rest >> j) & 1 else np.inf
                if value < lowest_value:
                    runner_up = lowest_value
                    lowest_value, lowest_j = value, j
                elif value < runner_up:
                    runner_up = value
            other = w[i, lowest_j] + second[rest ^ (1 << lowest_j)] if (rest >> lowest_j) & 1 else np.inf
            best[rest | (1 << i)] = lowest_value
            second[rest | (1 << i)] = min(runner_up, other)
    mate_of = np.full(k, -1, dtype=np.int64)
    full = n_sets - 1
    if not second[full] > best[full] + gap:
        return False, mate_of
    mask = full
    while mask:
        i = 0
        while not (mask >> i) & 1:
            i += 1
        pick, pick_value = -1, 0.0
        for j in range(i + 1, k):
            if (mask >> j) & 1:
                value = w[i, j] + best[mask ^ (1 << i) ^ (1 << j)]
                if pick == -1 or value < pick_value:
                    pick, pick_value = j, value
        mate_of[i], mate_of[pick] = pick, i
        mask ^= (1 << i) | (1 << pick)
    return True, mate_of
