"""Maximum-weight matching (Edmonds' blossom algorithm) with networkx's choices, for Christofides.

Why compiled, and why networkx's choices: Christofides' matching step (``tour.christofides_cycle``)
must return the very matching ``networkx.max_weight_matching`` returns, because near-ties among
the odd-degree nodes of grid-like waypoints are settled by networkx's floating-point path; the
networkx code spent ~40% of the AGD planner's CPU on Python dicts and generators. This kernel is
the same algorithm (networkx 3.x's ``max_weight_matching(G, maxcardinality=True)``), loop for
loop and floating-point operation for operation, on arrays; the tests compare the two.

State layout (preallocated integer arrays with index arithmetic, no lists: numba compiles list
code slowly, and every structure here has a bound): vertices are 0..k-1, non-trivial blossoms
ids k..2k-1 (reused from a free list; the ``order`` row lists the live ones in creation order, the
order networkx's dicts iterate them in). ``st[row, id]`` per vertex or blossom: ``_LABEL`` (0
none, 1 S, 2 T, 5 S with scanBlossom's breadcrumb), the label edge ``_LE_V/_LE_W`` and best edge
``_BE_V/_BE_W`` (-1: None), ``_PARENT`` (-1: top level), ``_BASE``, ``_NCHILD``, ``_NMB`` (the
number of least-slack edges to neighbouring S-blossoms, -1: None), and per vertex ``_INB`` (its
top-level blossom) and ``_MATE``. ``bl[row, b, i]``: blossom b's children from the base around
(``_CHILDS``) and connecting edges (``_ED_V/_ED_W``, networkx's ``b.edges``); ``mb[0/1, b, m]``
the least-slack edges themselves. ``sc[row, :]`` holds the lists (queue, free ids, order, leaves,
paths, stacks; each at most 2k + 1 long: a vertex enters the queue only when it becomes S, at
most once per stage, plus one entry per dual update, which runs on an empty queue), ``cnt`` their
lengths.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from simulation.kernels import JIT

_LABEL, _LE_V, _LE_W, _BE_V, _BE_W, _PARENT, _BASE, _NCHILD, _NMB, _INB, _MATE = range(11)  # rows of st
_CHILDS, _ED_V, _ED_W = range(3)  # rows of bl
# rows of sc: leaves and their stack, the S-vertex queue, free blossom ids, live blossoms in
# creation order (and a copy, and a live flag per id), scanBlossom's path, bestedgeto's slots,
# keys and edges, expandBlossom's stack, a rotation buffer
_LEAF, _LSTACK, _QUEUE, _FREE, _ORDER, _SNAP, _LIVE, _PATH, _TO_KEY, _KEYS, _KV, _KW, _STK_B, _STK_I, _TMP = range(15)
_NQ, _NFREE, _NORDER = range(3)  # entries of cnt: lengths of the queue, free and order rows
# The helpers compile once, when this module is imported, for the one signature each is given:
# called with constant arguments (the label 1 or 2, endstage True or False) numba would compile
# a separate copy per literal value.
_I1, _I2, _I3, _F1, _F2, _B2 = "int64[::1]", "int64[:, ::1]", "int64[:, :, ::1]", "float64[::1]", "float64[:, ::1]", "boolean[:, ::1]"


@njit(f"int64(int64, int64, {_I2}, {_I3}, {_I2})", **JIT)
def _leaves(b, k, st, bl, sc):
    """Writes the vertices of blossom (or vertex) ``b`` to ``sc[_LEAF]`` in the order networkx's
    ``Blossom.leaves`` yields them (a stack of the children popped from the end, a sub-blossom's
    children pushed) and returns their number."""
    if b < k:
        sc[_LEAF, 0] = b
        return 1
    n_out = 0
    top = 0
    for i in range(st[_NCHILD, b]):
        sc[_LSTACK, top] = bl[_CHILDS, b, i]
        top += 1
    while top:
        top -= 1
        t = sc[_LSTACK, top]
        if t >= k:
            for i in range(st[_NCHILD, t]):
                sc[_LSTACK, top] = bl[_CHILDS, t, i]
                top += 1
        else:
            sc[_LEAF, n_out] = t
            n_out += 1
    return n_out


@njit(f"void({_I2}, {_I1}, int64)", **JIT)
def _push(sc, cnt, v):
    """queue.append(v)."""
    sc[_QUEUE, cnt[_NQ]] = v
    cnt[_NQ] += 1


@njit("int64(int64, int64)", **JIT)
def _wrap(j, n):
    """Python's list index j (negative from the end) into a list of length n."""
    return j + n if j < 0 else j


@njit(f"float64({_F1}, {_F2}, int64, int64)", **JIT)
def _slack(dualvar, weight, v, w):
    return dualvar[v] + dualvar[w] - 2 * weight[v, w]


@njit(f"void(int64, int64, int64, int64, {_I2}, {_I3}, {_I2}, {_I1})", **JIT)
def _assign_label(w, t, v, k, st, bl, sc, cnt):
    """networkx's assignLabel (its tail recursion for T labels as a loop)."""
    while True:
        b = st[_INB, w]
        st[_LABEL, w] = t
        st[_LABEL, b] = t
        st[_LE_V, w] = v
        st[_LE_V, b] = v
        st[_LE_W, w] = w if v >= 0 else -1
        st[_LE_W, b] = st[_LE_W, w]
        st[_BE_V, w] = -1
        st[_BE_V, b] = -1
        st[_BE_W, w] = -1
        st[_BE_W, b] = -1
        if t == 1:
            for i in range(_leaves(b, k, st, bl, sc)):
                _push(sc, cnt, sc[_LEAF, i])
            return
        base = st[_BASE, b]
        w, t, v = st[_MATE, base], 1, base


@njit(f"int64(int64, int64, {_I2}, {_I2})", **JIT)
def _scan_blossom(v, w, st, sc):
    """networkx's scanBlossom: the base of the new blossom v-w closes, or -1 for an augmenting path."""
    n_path = 0
    base = -1
    while v != -1:
        b = st[_INB, v]
        if st[_LABEL, b] & 4:
            base = st[_BASE, b]
            break
        sc[_PATH, n_path] = b
        n_path += 1
        st[_LABEL, b] = 5
        if st[_LE_V, b] == -1:
            v = -1
        else:
            v = st[_LE_V, b]
            b = st[_INB, v]
            v = st[_LE_V, b]
        if w != -1:
            v, w = w, v
    for i in range(n_path):
        st[_LABEL, sc[_PATH, i]] = 1
    return base


@njit(f"void(int64, int64, int64, int64, {_F2}, {_F1}, {_I2}, {_I3}, {_F1}, {_I3}, {_I2}, {_I1})", **JIT)
def _add_blossom(base, v, w, k, weight, dualvar, st, bl, bdual, mb, sc, cnt):
    """networkx's addBlossom: a new S-blossom on the cycle closed by edge (v, w)."""
    bb = st[_INB, base]
    bv = st[_INB, v]
    bw = st[_INB, w]
    cnt[_NFREE] -= 1
    b = sc[_FREE, cnt[_NFREE]]
    sc[_ORDER, cnt[_NORDER]] = b
    cnt[_NORDER] += 1
    sc[_LIVE, b] = 1
    st[_BASE, b] = base
    st[_PARENT, b] = -1
    st[_PARENT, bb] = b
    # networkx's path, edgs lists, built in place as b's children and edges: v's side (then
    # reversed, base child last before the reversal), then w's side
    n = 0
    bl[_ED_V, b, 0] = v
    bl[_ED_W, b, 0] = w
    while bv != bb:
        st[_PARENT, bv] = b
        bl[_CHILDS, b, n] = bv
        n += 1
        bl[_ED_V, b, n] = st[_LE_V, bv]
        bl[_ED_W, b, n] = st[_LE_W, bv]
        v = st[_LE_V, bv]
        bv = st[_INB, v]
    bl[_CHILDS, b, n] = bb
    n += 1
    for i in range(n // 2):
        j = n - 1 - i
        for row in range(3):
            bl[row, b, i], bl[row, b, j] = bl[row, b, j], bl[row, b, i]
    while bw != bb:
        st[_PARENT, bw] = b
        bl[_CHILDS, b, n] = bw
        bl[_ED_V, b, n] = st[_LE_W, bw]
        bl[_ED_W, b, n] = st[_LE_V, bw]
        n += 1
        w = st[_LE_V, bw]
        bw = st[_INB, w]
    st[_NCHILD, b] = n
    st[_LABEL, b] = 1
    st[_LE_V, b] = st[_LE_V, bb]
    st[_LE_W, b] = st[_LE_W, bb]
    bdual[b] = 0.0
    for i in range(_leaves(b, k, st, bl, sc)):
        leaf = sc[_LEAF, i]
        if st[_LABEL, st[_INB, leaf]] == 2:
            _push(sc, cnt, leaf)
        st[_INB, leaf] = b
    # bestedgeto: per neighbouring S-blossom bj its least-slack edge, keys in first-seen order;
    # a child's candidate edges are its own least-slack list, else every (leaf, other vertex)
    # pair, leaf by leaf, the other vertex in index order (G.neighbors)
    n_keys = 0
    for c in range(n):
        bv = bl[_CHILDS, b, c]
        from_list = bv >= k and st[_NMB, bv] >= 0
        if from_list:
            n_edges = st[_NMB, bv]
            st[_NMB, bv] = -1
        else:
            n_edges = _leaves(bv, k, st, bl, sc) * (k - 1)
        for m in range(n_edges):
            if from_list:
                i0, j0 = mb[0, bv, m], mb[1, bv, m]
            else:
                i0, j0 = sc[_LEAF, m // (k - 1)], m % (k - 1)
                if j0 >= i0:
                    j0 += 1
            i, j = i0, j0
            if st[_INB, j] == b:
                i, j = j, i
            bj = st[_INB, j]
            if bj != b and st[_LABEL, bj] == 1:
                slot = sc[_TO_KEY, bj]
                if slot < 0:
                    sc[_TO_KEY, bj] = n_keys
                    sc[_KEYS, n_keys] = bj
                    sc[_KV, n_keys] = i0
                    sc[_KW, n_keys] = j0
                    n_keys += 1
                elif _slack(dualvar, weight, i, j) < _slack(dualvar, weight, sc[_KV, slot], sc[_KW, slot]):
                    sc[_KV, slot] = i0
                    sc[_KW, slot] = j0
        st[_BE_V, bv] = -1
        st[_BE_W, bv] = -1
    st[_NMB, b] = n_keys
    best_v, best_w, best_slack = -1, -1, 0.0
    for m in range(n_keys):
        mb[0, b, m] = sc[_KV, m]
        mb[1, b, m] = sc[_KW, m]
        sc[_TO_KEY, sc[_KEYS, m]] = -1
        s = _slack(dualvar, weight, sc[_KV, m], sc[_KW, m])
        if best_v == -1 or s < best_slack:
            best_v, best_w, best_slack = sc[_KV, m], sc[_KW, m], s
    st[_BE_V, b] = best_v
    st[_BE_W, b] = best_w


@njit(f"void(int64, int64, {_I2}, {_I3}, {_B2}, {_I2}, {_I1})", **JIT)
def _relabel_expanded(b, k, st, bl, allow, sc, cnt):
    """The T-blossom case of networkx's expandBlossom (not at the end of a stage): relabel the
    children on the even path from the entry child to the base."""
    n = st[_NCHILD, b]
    entry = st[_INB, st[_LE_W, b]]
    j = 0
    while bl[_CHILDS, b, j] != entry:
        j += 1
    if j & 1:
        j -= n
        jstep = 1
    else:
        jstep = -1
    v, w = st[_LE_V, b], st[_LE_W, b]
    while j != 0:
        if jstep == 1:
            p, q = bl[_ED_V, b, _wrap(j, n)], bl[_ED_W, b, _wrap(j, n)]
        else:
            q, p = bl[_ED_V, b, _wrap(j - 1, n)], bl[_ED_W, b, _wrap(j - 1, n)]
        st[_LABEL, w] = 0
        st[_LABEL, q] = 0
        _assign_label(w, 2, v, k, st, bl, sc, cnt)
        allow[p, q] = True
        allow[q, p] = True
        j += jstep
        if jstep == 1:
            v, w = bl[_ED_V, b, _wrap(j, n)], bl[_ED_W, b, _wrap(j, n)]
        else:
            w, v = bl[_ED_V, b, _wrap(j - 1, n)], bl[_ED_W, b, _wrap(j - 1, n)]
        allow[v, w] = True
        allow[w, v] = True
        j += jstep
    bw = bl[_CHILDS, b, _wrap(j, n)]
    st[_LABEL, w] = 2
    st[_LABEL, bw] = 2
    st[_LE_V, w] = v
    st[_LE_V, bw] = v
    st[_LE_W, w] = w
    st[_LE_W, bw] = w
    st[_BE_V, bw] = -1
    st[_BE_W, bw] = -1
    j += jstep
    while bl[_CHILDS, b, _wrap(j, n)] != entry:
        bv = bl[_CHILDS, b, _wrap(j, n)]
        if st[_LABEL, bv] == 1:
            j += jstep
            continue
        if bv >= k:
            v = -1
            for i in range(_leaves(bv, k, st, bl, sc)):
                v = sc[_LEAF, i]  # as networkx's for-loop variable: the last leaf if none is labelled
                if st[_LABEL, v]:
                    break
        else:
            v = bv
        if st[_LABEL, v]:
            st[_LABEL, v] = 0
            st[_LABEL, st[_MATE, st[_BASE, bv]]] = 0
            _assign_label(v, 2, st[_LE_V, v], k, st, bl, sc, cnt)
        j += jstep


@njit(f"void(int64, boolean, int64, {_I2}, {_I3}, {_F1}, {_B2}, {_I2}, {_I1})", **JIT)
def _expand_blossom(b, endstage, k, st, bl, bdual, allow, sc, cnt):
    """networkx's expandBlossom: its generator recursion (into zero-dual sub-blossoms at the end
    of a stage) as an explicit stack of (blossom, next child)."""
    top = 0
    sc[_STK_B, 0] = b
    sc[_STK_I, 0] = 0
    while top >= 0:
        x, i = sc[_STK_B, top], sc[_STK_I, top]
        if i < st[_NCHILD, x]:
            sc[_STK_I, top] = i + 1
            s = bl[_CHILDS, x, i]
            st[_PARENT, s] = -1
            if s >= k:
                if endstage and bdual[s] == 0:
                    top += 1
                    sc[_STK_B, top] = s
                    sc[_STK_I, top] = 0
                else:
                    for m in range(_leaves(s, k, st, bl, sc)):
                        st[_INB, sc[_LEAF, m]] = s
            else:
                st[_INB, s] = s
            continue
        if not endstage and st[_LABEL, x] == 2:
            _relabel_expanded(x, k, st, bl, allow, sc, cnt)
        st[_LABEL, x] = 0
        st[_LE_V, x] = -1
        st[_LE_W, x] = -1
        st[_BE_V, x] = -1
        st[_BE_W, x] = -1
        st[_PARENT, x] = -1
        at = 0  # order.remove(x)
        while sc[_ORDER, at] != x:
            at += 1
        cnt[_NORDER] -= 1
        for m in range(at, cnt[_NORDER]):
            sc[_ORDER, m] = sc[_ORDER, m + 1]
        sc[_LIVE, x] = 0
        sc[_FREE, cnt[_NFREE]] = x
        cnt[_NFREE] += 1
        top -= 1


@njit(f"void(int64, int64, int64, {_I2}, {_I3}, {_I2}, {_I2})", **JIT)
def _augment_blossom(b, v, k, st, bl, sc, frames):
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
        n = st[_NCHILD, b]
        if f[2] == 0:
            t = f[1]
            while st[_PARENT, t] != b:
                t = st[_PARENT, t]
            i = 0
            while bl[_CHILDS, b, i] != t:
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
                for row in range(3):
                    for m in range(n):
                        sc[_TMP, m] = bl[row, b, (i + m) % n]
                    for m in range(n):
                        bl[row, b, m] = sc[_TMP, m]
                st[_BASE, b] = st[_BASE, bl[_CHILDS, b, 0]]
                top -= 1
                continue
            f[4] += f[5]
            j = f[4]
            t = bl[_CHILDS, b, _wrap(j, n)]
            if f[5] == 1:
                f[6], f[7] = bl[_ED_V, b, _wrap(j, n)], bl[_ED_W, b, _wrap(j, n)]
            else:
                f[7], f[6] = bl[_ED_V, b, _wrap(j - 1, n)], bl[_ED_W, b, _wrap(j - 1, n)]
            f[2] = 2
            if t >= k:
                top += 1
                frames[top, 0] = t
                frames[top, 1] = f[6]
                frames[top, 2] = 0
            continue
        if f[2] == 2:
            f[4] += f[5]
            t = bl[_CHILDS, b, _wrap(f[4], n)]
            f[2] = 3
            if t >= k:
                top += 1
                frames[top, 0] = t
                frames[top, 1] = f[7]
                frames[top, 2] = 0
            continue
        st[_MATE, f[6]] = f[7]
        st[_MATE, f[7]] = f[6]
        f[2] = 1


@njit(f"void(int64, int64, int64, {_I2}, {_I3}, {_I2}, {_I2})", **JIT)
def _augment_matching(v, w, k, st, bl, sc, frames):
    """networkx's augmentMatching along the path through edge (v, w)."""
    for side in range(2):
        s, j = (v, w) if side == 0 else (w, v)
        while True:
            bs = st[_INB, s]
            if bs >= k:
                _augment_blossom(bs, s, k, st, bl, sc, frames)
            st[_MATE, s] = j
            if st[_LE_V, bs] == -1:
                break
            t = st[_LE_V, bs]
            bt = st[_INB, t]
            s, j = st[_LE_V, bt], st[_LE_W, bt]
            if bt >= k:
                _augment_blossom(bt, j, k, st, bl, sc, frames)
            st[_MATE, j] = s


@njit(**JIT)
def max_weight_matching(weight):
    """Maximum-cardinality maximum-weight matching of the complete graph on vertices 0..k-1 with
    float edge weights ``weight`` (symmetric k x k, C-contiguous, diagonal unused): ``mate[v]`` (-1 unmatched).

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
    st = np.full((11, n_ids), -1, dtype=np.int64)
    for b in range(n_ids):
        st[_BASE, b] = b
        st[_NCHILD, b] = 0
    for v in range(k):
        st[_INB, v] = v
    dualvar = np.full(k, max_w)
    bdual = np.zeros(n_ids)
    bl = np.zeros((3, n_ids, k + 1), dtype=np.int64)
    mb = np.zeros((2, n_ids, n_ids), dtype=np.int64)
    allow = np.zeros((k, k), dtype=np.bool_)
    sc = np.zeros((15, n_ids + 2), dtype=np.int64)
    cnt = np.zeros(3, dtype=np.int64)
    for m in range(n_ids):
        sc[_TO_KEY, m] = -1
    for i in range(k):
        sc[_FREE, i] = n_ids - 1 - i
    cnt[_NFREE] = k
    frames = np.zeros((n_ids + 1, 8), dtype=np.int64)
    while True:  # one stage per augmentation
        for b in range(n_ids):
            st[_LABEL, b] = 0
            st[_LE_V, b] = -1
            st[_LE_W, b] = -1
            st[_BE_V, b] = -1
            st[_BE_W, b] = -1
        for m in range(cnt[_NORDER]):
            st[_NMB, sc[_ORDER, m]] = -1
        for u in range(k):
            for v in range(k):
                allow[u, v] = False
        cnt[_NQ] = 0
        for v in range(k):
            if st[_MATE, v] == -1 and st[_LABEL, st[_INB, v]] == 0:
                _assign_label(v, 1, -1, k, st, bl, sc, cnt)
        augmented = False
        while True:
            while cnt[_NQ] and not augmented:
                cnt[_NQ] -= 1
                v = sc[_QUEUE, cnt[_NQ]]
                for w in range(k):
                    if w == v:
                        continue
                    bv = st[_INB, v]
                    bw = st[_INB, w]
                    if bv == bw:
                        continue
                    kslack = 0.0
                    if not allow[v, w]:
                        kslack = _slack(dualvar, weight, v, w)
                        if kslack <= 0:
                            allow[v, w] = True
                            allow[w, v] = True
                    if allow[v, w]:
                        if st[_LABEL, bw] == 0:
                            _assign_label(w, 2, v, k, st, bl, sc, cnt)
                        elif st[_LABEL, bw] == 1:
                            base = _scan_blossom(v, w, st, sc)
                            if base != -1:
                                _add_blossom(base, v, w, k, weight, dualvar, st, bl, bdual, mb, sc, cnt)
                            else:
                                _augment_matching(v, w, k, st, bl, sc, frames)
                                augmented = True
                                break
                        elif st[_LABEL, w] == 0:
                            st[_LABEL, w] = 2
                            st[_LE_V, w] = v
                            st[_LE_W, w] = w
                    elif st[_LABEL, bw] == 1:
                        if st[_BE_V, bv] == -1 or kslack < _slack(dualvar, weight, st[_BE_V, bv], st[_BE_W, bv]):
                            st[_BE_V, bv] = v
                            st[_BE_W, bv] = w
                    elif st[_LABEL, w] == 0 and (st[_BE_V, w] == -1
                                                 or kslack < _slack(dualvar, weight, st[_BE_V, w], st[_BE_W, w])):
                        st[_BE_V, w] = v
                        st[_BE_W, w] = w
            if augmented:
                break
            deltatype = -1
            delta = 0.0
            d_v, d_w, d_b = -1, -1, -1
            for v in range(k):
                if st[_LABEL, st[_INB, v]] == 0 and st[_BE_V, v] != -1:
                    d = _slack(dualvar, weight, st[_BE_V, v], st[_BE_W, v])
                    if deltatype == -1 or d < delta:
                        delta, deltatype, d_v, d_w = d, 2, st[_BE_V, v], st[_BE_W, v]
            for m in range(k + cnt[_NORDER]):  # networkx's blossomparent: vertices, then blossoms
                b = m if m < k else sc[_ORDER, m - k]
                if st[_PARENT, b] == -1 and st[_LABEL, b] == 1 and st[_BE_V, b] != -1:
                    d = _slack(dualvar, weight, st[_BE_V, b], st[_BE_W, b]) / 2.0
                    if deltatype == -1 or d < delta:
                        delta, deltatype, d_v, d_w = d, 3, st[_BE_V, b], st[_BE_W, b]
            for m in range(cnt[_NORDER]):
                b = sc[_ORDER, m]
                if st[_PARENT, b] == -1 and st[_LABEL, b] == 2 and (deltatype == -1 or bdual[b] < delta):
                    delta, deltatype, d_b = bdual[b], 4, b
            if deltatype == -1:
                deltatype = 1
                lowest = dualvar[0]  # min(dualvar): its value, whichever of equal entries
                for v in range(1, k):
                    lowest = min(lowest, dualvar[v])
                delta = lowest if lowest > 0 else 0.0  # Python's max(0, lowest)
            for v in range(k):
                if st[_LABEL, st[_INB, v]] == 1:
                    dualvar[v] -= delta
                elif st[_LABEL, st[_INB, v]] == 2:
                    dualvar[v] += delta
            for m in range(cnt[_NORDER]):
                b = sc[_ORDER, m]
                if st[_PARENT, b] == -1:
                    if st[_LABEL, b] == 1:
                        bdual[b] += delta
                    elif st[_LABEL, b] == 2:
                        bdual[b] -= delta
            if deltatype == 1:
                break
            if deltatype == 2 or deltatype == 3:
                allow[d_v, d_w] = True
                allow[d_w, d_v] = True
                _push(sc, cnt, d_v)
            else:
                _expand_blossom(d_b, False, k, st, bl, bdual, allow, sc, cnt)
        if not augmented:
            break
        n_snap = cnt[_NORDER]  # for b in list(order): if b in order ...
        for m in range(n_snap):
            sc[_SNAP, m] = sc[_ORDER, m]
        for m in range(n_snap):
            b = sc[_SNAP, m]
            if sc[_LIVE, b] and st[_PARENT, b] == -1 and st[_LABEL, b] == 1 and bdual[b] == 0:
                _expand_blossom(b, True, k, st, bl, bdual, allow, sc, cnt)
    for v in range(k):
        mate[v] = st[_MATE, v]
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
