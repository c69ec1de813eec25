"""Maximum-weight matching (Edmonds' blossom algorithm) with networkx's choices, for Christofides.

Why compiled, and why networkx's choices: Christofides' matching step (``tour.christofides_cycle``)
must return the very matching ``networkx.max_weight_matching`` returns, because near-ties among
the odd-degree nodes of grid-like waypoints are settled by networkx's floating-point path, and
networkx's Python dicts and generators make that step slow. This kernel is the same algorithm
(networkx 3.x's ``max_weight_matching(G, maxcardinality=True)``), loop for loop and
floating-point operation for operation, on arrays; the tests compare the two
(tests/references/matching.py).

State (preallocated integer arrays, no lists: numba compiles list code slowly, and every
structure here has a bound): vertices are 0..k-1, non-trivial blossoms ids k..2k-1 (reused from
a free list; ``order`` lists the live ones in creation order, the order networkx's dicts iterate
them in). The state is a few arrays whose rows are named: ``nodes[_LABEL, b]`` is blossom
b's label. ``nodes``, per vertex or blossom id: ``label`` (0 none, 1 S, 2 T, 5 S with
scanBlossom's breadcrumb), the label edge ``label_v``-``label_w`` and best edge
``best_v``-``best_w`` (-1: None), ``parent`` (-1: top level), ``base``, ``n_children``,
``n_best`` (the number of least-slack edges to neighbouring S-blossoms, -1: None), and per vertex
``in_blossom`` (its top-level blossom) and ``mate``. ``cycles``, per blossom: its ``children``
from the base around and their connecting edges ``edge_v``-``edge_w`` (networkx's ``b.edges``);
``least[0/1]`` its least-slack edges themselves. ``lists``: the working lists (queue, free ids,
order, leaves, paths, stacks; each at most 2k + 1 long: a vertex enters the queue only when it
becomes S, at most once per stage, plus one entry per dual update, which runs on an empty queue),
``lengths`` theirs. Why rows of a few arrays rather than one array per field or tuples of
them: the helpers are called often, and both of those make each call dearer (numba passes a
tuple field by field; a row view takes a reference count).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from simulation.kernels import JIT

# rows of nodes
_LABEL, _LABEL_V, _LABEL_W, _BEST_V, _BEST_W, _PARENT, _BASE, _N_CHILDREN, _N_BEST, _IN_BLOSSOM, _MATE = range(11)
_CHILDREN, _EDGE_V, _EDGE_W = range(3)  # rows of cycles
# rows of lists: leaves and their stack, the S-vertex queue, free blossom ids, live blossoms in
# creation order (and a copy, and a live flag per id), scanBlossom's path, bestedgeto's slots,
# keys and edges, expandBlossom's stack, a rotation buffer
(_LEAVES, _LEAF_STACK, _QUEUE, _FREE, _ORDER, _SNAPSHOT, _LIVE, _PATH, _KEY_SLOT, _KEYS, _KEY_V, _KEY_W,
 _STACK_BLOSSOM, _STACK_CHILD, _ROTATION) = range(15)
_N_QUEUE, _N_FREE, _N_ORDER = range(3)  # entries of lengths
# columns of _augment_blossom's frames (blossom, vertex, stage, i, j, jstep, edge w-x) and its stages
_FB, _FV, _FSTAGE, _FI, _FJ, _FSTEP, _FW, _FX = range(8)
_ENTER, _LOOP, _SECOND, _MATE_EDGE = range(4)
# The helpers compile once, when this module is imported, for the one signature each is given:
# called with constant arguments (the label 1 or 2, endstage True or False) numba would compile
# a separate copy per literal value.
_I1, _I2, _I3 = "int64[::1]", "int64[:, ::1]", "int64[:, :, ::1]"
_F1, _F2, _B2 = "float64[::1]", "float64[:, ::1]", "boolean[:, ::1]"


@njit(f"int64(int64, int64, {_I2}, {_I3}, {_I2})", **JIT)
def _leaves(b, k, nodes, cycles, lists):
    """Writes the vertices of blossom (or vertex) ``b`` to ``lists[_LEAVES]`` in the order networkx's
    ``Blossom.leaves`` yields them (a stack of the children popped from the end, a sub-blossom's
    children pushed) and returns their number."""
    if b < k:
        lists[_LEAVES, 0] = b
        return 1
    n_out = 0
    top = 0
    for i in range(nodes[_N_CHILDREN, b]):
        lists[_LEAF_STACK, top] = cycles[_CHILDREN, b, i]
        top += 1
    while top:
        top -= 1
        t = lists[_LEAF_STACK, top]
        if t >= k:
            for i in range(nodes[_N_CHILDREN, t]):
                lists[_LEAF_STACK, top] = cycles[_CHILDREN, t, i]
                top += 1
        else:
            lists[_LEAVES, n_out] = t
            n_out += 1
    return n_out


@njit(f"void({_I2}, {_I1}, int64)", **JIT)
def _push(lists, lengths, v):
    """queue.append(v)."""
    lists[_QUEUE, lengths[_N_QUEUE]] = v
    lengths[_N_QUEUE] += 1


@njit("int64(int64, int64)", **JIT)
def _wrap(j, n):
    """Python's list index j (negative from the end) into a list of length n."""
    return j + n if j < 0 else j


@njit(f"float64({_F1}, {_F2}, int64, int64)", **JIT)
def _slack(dualvar, weight, v, w):
    return dualvar[v] + dualvar[w] - 2 * weight[v, w]


@njit(f"void(int64, int64, int64, int64, {_I2}, {_I3}, {_I2}, {_I1})", **JIT)
def _assign_label(w, t, v, k, nodes, cycles, lists, lengths):
    """networkx's assignLabel (its tail recursion for T labels as a loop)."""
    while True:
        b = nodes[_IN_BLOSSOM, w]
        nodes[_LABEL, w] = t
        nodes[_LABEL, b] = t
        nodes[_LABEL_V, w] = v
        nodes[_LABEL_V, b] = v
        nodes[_LABEL_W, w] = w if v >= 0 else -1
        nodes[_LABEL_W, b] = nodes[_LABEL_W, w]
        nodes[_BEST_V, w] = -1
        nodes[_BEST_V, b] = -1
        nodes[_BEST_W, w] = -1
        nodes[_BEST_W, b] = -1
        if t == 1:
            for i in range(_leaves(b, k, nodes, cycles, lists)):
                _push(lists, lengths, lists[_LEAVES, i])
            return
        base = nodes[_BASE, b]
        w, t, v = nodes[_MATE, base], 1, base


@njit(f"int64(int64, int64, {_I2}, {_I2})", **JIT)
def _scan_blossom(v, w, nodes, lists):
    """networkx's scanBlossom: the base of the new blossom v-w closes, or -1 for an augmenting path."""
    n_path = 0
    base = -1
    while v != -1:
        b = nodes[_IN_BLOSSOM, v]
        if nodes[_LABEL, b] & 4:
            base = nodes[_BASE, b]
            break
        lists[_PATH, n_path] = b
        n_path += 1
        nodes[_LABEL, b] = 5
        if nodes[_LABEL_V, b] == -1:
            v = -1
        else:
            v = nodes[_LABEL_V, b]
            b = nodes[_IN_BLOSSOM, v]
            v = nodes[_LABEL_V, b]
        if w != -1:
            v, w = w, v
    for i in range(n_path):
        nodes[_LABEL, lists[_PATH, i]] = 1
    return base


@njit(f"void(int64, int64, int64, int64, {_F2}, {_F1}, {_I2}, {_I3}, {_F1}, {_I3}, {_I2}, {_I1})", **JIT)
def _add_blossom(base, v, w, k, weight, dualvar, nodes, cycles, bdual, least, lists, lengths):
    """networkx's addBlossom: a new S-blossom on the cycle closed by edge (v, w)."""
    bb = nodes[_IN_BLOSSOM, base]
    bv = nodes[_IN_BLOSSOM, v]
    bw = nodes[_IN_BLOSSOM, w]
    lengths[_N_FREE] -= 1
    b = lists[_FREE, lengths[_N_FREE]]
    lists[_ORDER, lengths[_N_ORDER]] = b
    lengths[_N_ORDER] += 1
    lists[_LIVE, b] = 1
    nodes[_BASE, b] = base
    nodes[_PARENT, b] = -1
    nodes[_PARENT, bb] = b
    # networkx's path, edgs lists, built in place as b's children and edges: v's side (then
    # reversed, base child last before the reversal), then w's side
    n = 0
    cycles[_EDGE_V, b, 0] = v
    cycles[_EDGE_W, b, 0] = w
    while bv != bb:
        nodes[_PARENT, bv] = b
        cycles[_CHILDREN, b, n] = bv
        n += 1
        cycles[_EDGE_V, b, n] = nodes[_LABEL_V, bv]
        cycles[_EDGE_W, b, n] = nodes[_LABEL_W, bv]
        v = nodes[_LABEL_V, bv]
        bv = nodes[_IN_BLOSSOM, v]
    cycles[_CHILDREN, b, n] = bb
    n += 1
    for i in range(n // 2):
        j = n - 1 - i
        for row in range(3):
            cycles[row, b, i], cycles[row, b, j] = cycles[row, b, j], cycles[row, b, i]
    while bw != bb:
        nodes[_PARENT, bw] = b
        cycles[_CHILDREN, b, n] = bw
        cycles[_EDGE_V, b, n] = nodes[_LABEL_W, bw]
        cycles[_EDGE_W, b, n] = nodes[_LABEL_V, bw]
        n += 1
        w = nodes[_LABEL_V, bw]
        bw = nodes[_IN_BLOSSOM, w]
    nodes[_N_CHILDREN, b] = n
    nodes[_LABEL, b] = 1
    nodes[_LABEL_V, b] = nodes[_LABEL_V, bb]
    nodes[_LABEL_W, b] = nodes[_LABEL_W, bb]
    bdual[b] = 0.0
    for i in range(_leaves(b, k, nodes, cycles, lists)):
        leaf = lists[_LEAVES, i]
        if nodes[_LABEL, nodes[_IN_BLOSSOM, leaf]] == 2:
            _push(lists, lengths, leaf)
        nodes[_IN_BLOSSOM, leaf] = b
    # bestedgeto: per neighbouring S-blossom bj its least-slack edge, keys in first-seen order;
    # a child's candidate edges are its own least-slack list, else every (leaf, other vertex)
    # pair, leaf by leaf, the other vertex in index order (G.neighbors)
    n_keys = 0
    for c in range(n):
        bv = cycles[_CHILDREN, b, c]
        from_list = bv >= k and nodes[_N_BEST, bv] >= 0
        if from_list:
            n_edges = nodes[_N_BEST, bv]
            nodes[_N_BEST, bv] = -1
        else:
            n_edges = _leaves(bv, k, nodes, cycles, lists) * (k - 1)
        for m in range(n_edges):
            if from_list:
                i0, j0 = least[0, bv, m], least[1, bv, m]
            else:
                i0, j0 = lists[_LEAVES, m // (k - 1)], m % (k - 1)
                if j0 >= i0:
                    j0 += 1
            i, j = i0, j0
            if nodes[_IN_BLOSSOM, j] == b:
                i, j = j, i
            bj = nodes[_IN_BLOSSOM, j]
            if bj != b and nodes[_LABEL, bj] == 1:
                slot = lists[_KEY_SLOT, bj]
                if slot < 0:
                    lists[_KEY_SLOT, bj] = n_keys
                    lists[_KEYS, n_keys] = bj
                    lists[_KEY_V, n_keys] = i0
                    lists[_KEY_W, n_keys] = j0
                    n_keys += 1
                elif _slack(dualvar, weight, i, j) < _slack(dualvar, weight, lists[_KEY_V, slot], lists[_KEY_W, slot]):
                    lists[_KEY_V, slot] = i0
                    lists[_KEY_W, slot] = j0
        nodes[_BEST_V, bv] = -1
        nodes[_BEST_W, bv] = -1
    nodes[_N_BEST, b] = n_keys
    best_v, best_w, best_slack = -1, -1, 0.0
    for m in range(n_keys):
        least[0, b, m] = lists[_KEY_V, m]
        least[1, b, m] = lists[_KEY_W, m]
        lists[_KEY_SLOT, lists[_KEYS, m]] = -1
        s = _slack(dualvar, weight, lists[_KEY_V, m], lists[_KEY_W, m])
        if best_v == -1 or s < best_slack:
            best_v, best_w, best_slack = lists[_KEY_V, m], lists[_KEY_W, m], s
    nodes[_BEST_V, b] = best_v
    nodes[_BEST_W, b] = best_w


@njit(f"void(int64, int64, {_I2}, {_I3}, {_B2}, {_I2}, {_I1})", **JIT)
def _relabel_expanded(b, k, nodes, cycles, allow, lists, lengths):
    """The T-blossom case of networkx's expandBlossom (not at the end of a stage): relabel the
    children on the even path from the entry child to the base."""
    n = nodes[_N_CHILDREN, b]
    entry = nodes[_IN_BLOSSOM, nodes[_LABEL_W, b]]
    j = 0
    while cycles[_CHILDREN, b, j] != entry:
        j += 1
    if j & 1:
        j -= n
        jstep = 1
    else:
        jstep = -1
    v, w = nodes[_LABEL_V, b], nodes[_LABEL_W, b]
    while j != 0:
        if jstep == 1:
            p, q = cycles[_EDGE_V, b, _wrap(j, n)], cycles[_EDGE_W, b, _wrap(j, n)]
        else:
            q, p = cycles[_EDGE_V, b, _wrap(j - 1, n)], cycles[_EDGE_W, b, _wrap(j - 1, n)]
        nodes[_LABEL, w] = 0
        nodes[_LABEL, q] = 0
        _assign_label(w, 2, v, k, nodes, cycles, lists, lengths)
        allow[p, q] = True
        allow[q, p] = True
        j += jstep
        if jstep == 1:
            v, w = cycles[_EDGE_V, b, _wrap(j, n)], cycles[_EDGE_W, b, _wrap(j, n)]
        else:
            w, v = cycles[_EDGE_V, b, _wrap(j - 1, n)], cycles[_EDGE_W, b, _wrap(j - 1, n)]
        allow[v, w] = True
        allow[w, v] = True
        j += jstep
    bw = cycles[_CHILDREN, b, _wrap(j, n)]
    nodes[_LABEL, w] = 2
    nodes[_LABEL, bw] = 2
    nodes[_LABEL_V, w] = v
    nodes[_LABEL_V, bw] = v
    nodes[_LABEL_W, w] = w
    nodes[_LABEL_W, bw] = w
    nodes[_BEST_V, bw] = -1
    nodes[_BEST_W, bw] = -1
    j += jstep
    while cycles[_CHILDREN, b, _wrap(j, n)] != entry:
        bv = cycles[_CHILDREN, b, _wrap(j, n)]
        if nodes[_LABEL, bv] == 1:
            j += jstep
            continue
        if bv >= k:
            v = -1
            for i in range(_leaves(bv, k, nodes, cycles, lists)):
                v = lists[_LEAVES, i]  # as networkx's for-loop variable: the last leaf if none is labelled
                if nodes[_LABEL, v]:
                    break
        else:
            v = bv
        if nodes[_LABEL, v]:
            nodes[_LABEL, v] = 0
            nodes[_LABEL, nodes[_MATE, nodes[_BASE, bv]]] = 0
            _assign_label(v, 2, nodes[_LABEL_V, v], k, nodes, cycles, lists, lengths)
        j += jstep


@njit(f"void(int64, boolean, int64, {_I2}, {_I3}, {_F1}, {_B2}, {_I2}, {_I1})", **JIT)
def _expand_blossom(b, endstage, k, nodes, cycles, bdual, allow, lists, lengths):
    """networkx's expandBlossom: its generator recursion (into zero-dual sub-blossoms at the end
    of a stage) as an explicit stack of (blossom, next child)."""
    top = 0
    lists[_STACK_BLOSSOM, 0] = b
    lists[_STACK_CHILD, 0] = 0
    while top >= 0:
        x, i = lists[_STACK_BLOSSOM, top], lists[_STACK_CHILD, top]
        if i < nodes[_N_CHILDREN, x]:
            lists[_STACK_CHILD, top] = i + 1
            s = cycles[_CHILDREN, x, i]
            nodes[_PARENT, s] = -1
            if s >= k:
                if endstage and bdual[s] == 0:
                    top += 1
                    lists[_STACK_BLOSSOM, top] = s
                    lists[_STACK_CHILD, top] = 0
                else:
                    for m in range(_leaves(s, k, nodes, cycles, lists)):
                        nodes[_IN_BLOSSOM, lists[_LEAVES, m]] = s
            else:
                nodes[_IN_BLOSSOM, s] = s
            continue
        if not endstage and nodes[_LABEL, x] == 2:
            _relabel_expanded(x, k, nodes, cycles, allow, lists, lengths)
        nodes[_LABEL, x] = 0
        nodes[_LABEL_V, x] = -1
        nodes[_LABEL_W, x] = -1
        nodes[_BEST_V, x] = -1
        nodes[_BEST_W, x] = -1
        nodes[_PARENT, x] = -1
        at = 0  # order.remove(x)
        while lists[_ORDER, at] != x:
            at += 1
        lengths[_N_ORDER] -= 1
        for m in range(at, lengths[_N_ORDER]):
            lists[_ORDER, m] = lists[_ORDER, m + 1]
        lists[_LIVE, x] = 0
        lists[_FREE, lengths[_N_FREE]] = x
        lengths[_N_FREE] += 1
        top -= 1


@njit(f"void(int64, int64, int64, {_I2}, {_I3}, {_I2}, {_I2})", **JIT)
def _augment_blossom(b, v, k, nodes, cycles, lists, frames):
    """networkx's augmentBlossom: its generator recursion as an explicit stack of frames
    (blossom, vertex, stage, i, j, jstep, edge w-x), stages: enter, loop head, second child,
    mate the edge."""
    top = 0
    frames[0, _FB] = b
    frames[0, _FV] = v
    frames[0, _FSTAGE] = _ENTER
    while top >= 0:
        f = frames[top]
        b = f[_FB]
        n = nodes[_N_CHILDREN, b]
        if f[_FSTAGE] == _ENTER:
            t = f[_FV]
            while nodes[_PARENT, t] != b:
                t = nodes[_PARENT, t]
            i = 0
            while cycles[_CHILDREN, b, i] != t:
                i += 1
            f[_FI] = i
            f[_FJ] = i
            if i & 1:
                f[_FJ] -= n
                f[_FSTEP] = 1
            else:
                f[_FSTEP] = -1
            f[_FSTAGE] = _LOOP
            if t >= k:
                top += 1
                frames[top, _FB] = t
                frames[top, _FV] = f[_FV]
                frames[top, _FSTAGE] = _ENTER
            continue
        if f[_FSTAGE] == _LOOP:
            if f[_FJ] == 0:  # rotate the children (and edges) so that the new base child comes first
                i = f[_FI]
                for row in range(3):
                    for m in range(n):
                        lists[_ROTATION, m] = cycles[row, b, (i + m) % n]
                    for m in range(n):
                        cycles[row, b, m] = lists[_ROTATION, m]
                nodes[_BASE, b] = nodes[_BASE, cycles[_CHILDREN, b, 0]]
                top -= 1
                continue
            f[_FJ] += f[_FSTEP]
            j = f[_FJ]
            t = cycles[_CHILDREN, b, _wrap(j, n)]
            if f[_FSTEP] == 1:
                f[_FW], f[_FX] = cycles[_EDGE_V, b, _wrap(j, n)], cycles[_EDGE_W, b, _wrap(j, n)]
            else:
                f[_FX], f[_FW] = cycles[_EDGE_V, b, _wrap(j - 1, n)], cycles[_EDGE_W, b, _wrap(j - 1, n)]
            f[_FSTAGE] = _SECOND
            if t >= k:
                top += 1
                frames[top, _FB] = t
                frames[top, _FV] = f[_FW]
                frames[top, _FSTAGE] = _ENTER
            continue
        if f[_FSTAGE] == _SECOND:
            f[_FJ] += f[_FSTEP]
            t = cycles[_CHILDREN, b, _wrap(f[_FJ], n)]
            f[_FSTAGE] = _MATE_EDGE
            if t >= k:
                top += 1
                frames[top, _FB] = t
                frames[top, _FV] = f[_FX]
                frames[top, _FSTAGE] = _ENTER
            continue
        nodes[_MATE, f[_FW]] = f[_FX]
        nodes[_MATE, f[_FX]] = f[_FW]
        f[_FSTAGE] = _LOOP


@njit(f"void(int64, int64, int64, {_I2}, {_I3}, {_I2}, {_I2})", **JIT)
def _augment_matching(v, w, k, nodes, cycles, lists, frames):
    """networkx's augmentMatching along the path through edge (v, w)."""
    for side in range(2):
        s, j = (v, w) if side == 0 else (w, v)
        while True:
            bs = nodes[_IN_BLOSSOM, s]
            if bs >= k:
                _augment_blossom(bs, s, k, nodes, cycles, lists, frames)
            nodes[_MATE, s] = j
            if nodes[_LABEL_V, bs] == -1:
                break
            t = nodes[_LABEL_V, bs]
            bt = nodes[_IN_BLOSSOM, t]
            s, j = nodes[_LABEL_V, bt], nodes[_LABEL_W, bt]
            if bt >= k:
                _augment_blossom(bt, j, k, nodes, cycles, lists, frames)
            nodes[_MATE, j] = s


@njit(f"void(int64, {_I2}, {_I3}, {_B2}, {_I2}, {_I1})", **JIT)
def _start_stage(k, nodes, cycles, allow, lists, lengths):
    """The start of a stage: no labels, best edges or allowed edges; the free vertices' top-level
    blossoms labelled S (their vertices queued)."""
    for b in range(nodes.shape[1]):
        nodes[_LABEL, b] = 0
        nodes[_LABEL_V, b] = -1
        nodes[_LABEL_W, b] = -1
        nodes[_BEST_V, b] = -1
        nodes[_BEST_W, b] = -1
    for m in range(lengths[_N_ORDER]):
        nodes[_N_BEST, lists[_ORDER, m]] = -1
    for u in range(k):
        for v in range(k):
            allow[u, v] = False
    lengths[_N_QUEUE] = 0
    for v in range(k):
        if nodes[_MATE, v] == -1 and nodes[_LABEL, nodes[_IN_BLOSSOM, v]] == 0:
            _assign_label(v, 1, -1, k, nodes, cycles, lists, lengths)


@njit(f"Tuple((int64, float64, int64, int64, int64))(int64, {_F2}, {_F1}, {_I2}, {_F1}, {_I2}, {_I1})", **JIT)
def _least_delta(k, weight, dualvar, nodes, bdual, lists, lengths):
    """networkx's choice of the dual update: ``(deltatype, delta, v, w, b)``, type 1 (no further
    progress: the least vertex dual), 2 (an S-vertex to a free vertex: edge v-w), 3 (half an
    S-to-S edge v-w), 4 (a T-blossom b's dual), the first least in networkx's order."""
    n_order = lengths[_N_ORDER]
    deltatype = -1
    delta = 0.0
    d_v, d_w, d_b = -1, -1, -1
    for v in range(k):
        if nodes[_LABEL, nodes[_IN_BLOSSOM, v]] == 0 and nodes[_BEST_V, v] != -1:
            d = _slack(dualvar, weight, nodes[_BEST_V, v], nodes[_BEST_W, v])
            if deltatype == -1 or d < delta:
                delta, deltatype, d_v, d_w = d, 2, nodes[_BEST_V, v], nodes[_BEST_W, v]
    for m in range(k + n_order):  # networkx's blossomparent: vertices, then blossoms
        b = m if m < k else lists[_ORDER, m - k]
        if nodes[_PARENT, b] == -1 and nodes[_LABEL, b] == 1 and nodes[_BEST_V, b] != -1:
            d = _slack(dualvar, weight, nodes[_BEST_V, b], nodes[_BEST_W, b]) / 2.0
            if deltatype == -1 or d < delta:
                delta, deltatype, d_v, d_w = d, 3, nodes[_BEST_V, b], nodes[_BEST_W, b]
    for m in range(n_order):
        b = lists[_ORDER, m]
        if nodes[_PARENT, b] == -1 and nodes[_LABEL, b] == 2 and (deltatype == -1 or bdual[b] < delta):
            delta, deltatype, d_b = bdual[b], 4, b
    if deltatype == -1:
        deltatype = 1
        lowest = dualvar[0]  # min(dualvar): its value, whichever of equal entries
        for v in range(1, k):
            lowest = min(lowest, dualvar[v])
        delta = lowest if lowest > 0 else 0.0  # Python's max(0, lowest)
    return deltatype, delta, d_v, d_w, d_b


@njit(f"void(float64, int64, {_F1}, {_I2}, {_F1}, {_I2}, {_I1})", **JIT)
def _update_duals(delta, k, dualvar, nodes, bdual, lists, lengths):
    """Vertex duals of S-vertices down and of T-vertices up by ``delta``, top-level blossom duals
    the other way."""
    for v in range(k):
        if nodes[_LABEL, nodes[_IN_BLOSSOM, v]] == 1:
            dualvar[v] -= delta
        elif nodes[_LABEL, nodes[_IN_BLOSSOM, v]] == 2:
            dualvar[v] += delta
    for m in range(lengths[_N_ORDER]):
        b = lists[_ORDER, m]
        if nodes[_PARENT, b] == -1:
            if nodes[_LABEL, b] == 1:
                bdual[b] += delta
            elif nodes[_LABEL, b] == 2:
                bdual[b] -= delta


@njit(f"void(int64, {_I2}, {_I3}, {_F1}, {_B2}, {_I2}, {_I1})", **JIT)
def _expand_zero_dual_blossoms(k, nodes, cycles, bdual, allow, lists, lengths):
    """The end of a stage: expand every top-level S-blossom whose dual is zero
    (networkx: ``for b in list(blossomdual): if b in blossomdual ...``)."""
    n_snap = lengths[_N_ORDER]
    for m in range(n_snap):
        lists[_SNAPSHOT, m] = lists[_ORDER, m]
    for m in range(n_snap):
        b = lists[_SNAPSHOT, m]
        if lists[_LIVE, b] and nodes[_PARENT, b] == -1 and nodes[_LABEL, b] == 1 and bdual[b] == 0:
            _expand_blossom(b, True, k, nodes, cycles, bdual, allow, lists, lengths)


@njit(**JIT)
def max_weight_matching(weight):
    """Maximum-cardinality maximum-weight matching of the complete graph on vertices 0..k-1 with
    float edge weights ``weight`` (symmetric k x k, C-contiguous, diagonal unused): ``mate[v]``
    (-1 unmatched).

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
    nodes = np.full((11, n_ids), -1, dtype=np.int64)
    for b in range(n_ids):
        nodes[_BASE, b] = b
        nodes[_N_CHILDREN, b] = 0
    for v in range(k):
        nodes[_IN_BLOSSOM, v] = v
    dualvar = np.full(k, max_w)
    bdual = np.zeros(n_ids)
    cycles = np.zeros((3, n_ids, k + 1), dtype=np.int64)
    least = np.zeros((2, n_ids, n_ids), dtype=np.int64)
    allow = np.zeros((k, k), dtype=np.bool_)
    lists = np.zeros((15, n_ids + 2), dtype=np.int64)
    lengths = np.zeros(3, dtype=np.int64)
    for m in range(n_ids):
        lists[_KEY_SLOT, m] = -1
    for i in range(k):
        lists[_FREE, i] = n_ids - 1 - i
    lengths[_N_FREE] = k
    frames = np.zeros((n_ids + 1, 8), dtype=np.int64)
    while True:  # one stage per augmentation
        _start_stage(k, nodes, cycles, allow, lists, lengths)
        augmented = False
        while True:
            while lengths[_N_QUEUE] and not augmented:
                lengths[_N_QUEUE] -= 1
                v = lists[_QUEUE, lengths[_N_QUEUE]]
                for w in range(k):
                    if w == v:
                        continue
                    bv = nodes[_IN_BLOSSOM, v]
                    bw = nodes[_IN_BLOSSOM, w]
                    if bv == bw:
                        continue
                    kslack = 0.0
                    if not allow[v, w]:
                        kslack = _slack(dualvar, weight, v, w)
                        if kslack <= 0:
                            allow[v, w] = True
                            allow[w, v] = True
                    if allow[v, w]:
                        if nodes[_LABEL, bw] == 0:
                            _assign_label(w, 2, v, k, nodes, cycles, lists, lengths)
                        elif nodes[_LABEL, bw] == 1:
                            base = _scan_blossom(v, w, nodes, lists)
                            if base != -1:
                                _add_blossom(base, v, w, k, weight, dualvar, nodes, cycles, bdual, least, lists,
                                             lengths)
                            else:
                                _augment_matching(v, w, k, nodes, cycles, lists, frames)
                                augmented = True
                                break
                        elif nodes[_LABEL, w] == 0:
                            nodes[_LABEL, w] = 2
                            nodes[_LABEL_V, w] = v
                            nodes[_LABEL_W, w] = w
                    elif nodes[_LABEL, bw] == 1:
                        if nodes[_BEST_V, bv] == -1 or kslack < _slack(dualvar, weight, nodes[_BEST_V, bv],
                                                                        nodes[_BEST_W, bv]):
                            nodes[_BEST_V, bv] = v
                            nodes[_BEST_W, bv] = w
                    elif nodes[_LABEL, w] == 0 and (
                            nodes[_BEST_V, w] == -1
                            or kslack < _slack(dualvar, weight, nodes[_BEST_V, w], nodes[_BEST_W, w])):
                        nodes[_BEST_V, w] = v
                        nodes[_BEST_W, w] = w
            if augmented:
                break
            deltatype, delta, d_v, d_w, d_b = _least_delta(k, weight, dualvar, nodes, bdual, lists, lengths)
            _update_duals(delta, k, dualvar, nodes, bdual, lists, lengths)
            if deltatype == 1:
                break
            if deltatype == 2 or deltatype == 3:
                allow[d_v, d_w] = True
                allow[d_w, d_v] = True
                _push(lists, lengths, d_v)
            else:
                _expand_blossom(d_b, False, k, nodes, cycles, bdual, allow, lists, lengths)
        if not augmented:
            break
        _expand_zero_dual_blossoms(k, nodes, cycles, bdual, allow, lists, lengths)
    for v in range(k):
        mate[v] = nodes[_MATE, v]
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
