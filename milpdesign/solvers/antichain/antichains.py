"""Antichains (finite sets of pairwise incomparable points) and the Pareto-min operator.

An upper set is represented by its antichain of minimal points (Censi 2015, Sec. 3). Every point
carries the implementation that realises it, so a front is always a list of (point, design).

``pareto_min_indices(values)`` is the numeric core (minimisation, n x k floats). It keeps, among
exact duplicates, the one that comes first in the input: callers order their input by the tie
rule (here: design-table row position) so that all solvers return the same design.

- k = 1: one argmin, O(n).
- k = 2: lexicographic sort then a sweep keeping the running minimum of the 2nd objective,
  O(n log n).
- k = 3: lexicographic sort, then a sweep over a staircase of the kept (f2, f3) pairs held in a
  sorted list: a point is weakly dominated iff the staircase entry with the largest f2 <= its
  f2 has f3 <= its f3 (Kung, Luccio & Preparata 1975). O(n log n) comparisons.
- k >= 4: lexicographic sort (a dominator always sorts first), then each point is tested against
  the kept set only, vectorised with numpy: O(n * width * k).

PyMCDP's Min is an O(n^2) pairwise insertion; these are the replacements.

Example::

    >>> pareto_min_indices(np.array([[1, 3], [2, 2], [2, 3], [1, 3], [3, 1]]))
    [0, 1, 4]
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from milpdesign.solvers.antichain.posets import Opposite, Poset


def pareto_min_indices(values) -> list[int]:
    """Indices (ascending) of the rows of ``values`` that no other row weakly dominates.

    Weak domination includes equality, so of a group of exact duplicates only the first row is
    kept. Raises ValueError on NaN (no order).
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2:
        raise ValueError(f"values must be an n x k array, got shape {values.shape}")
    n, k = values.shape
    if n == 0:
        return []
    if np.isnan(values).any():
        raise ValueError("values contain NaN")
    if k == 0:
        return [0]
    # Lexicographic order with the row index as the last key: duplicates keep input order.
    order = np.lexsort((np.arange(n), *tuple(values[:, j] for j in range(k - 1, -1, -1))))
    if k == 1:
        kept = [int(order[0])]
    elif k == 2:
        kept = _sweep_2d(values, order)
    elif k == 3:
        kept = _staircase_3d(values, order)
    else:
        kept = _filter_kd(values, order)
    return sorted(kept)


def _sweep_2d(values, order) -> list[int]:
    kept, best_f2 = [], None
    for i, f2 in zip(order.tolist(), values[order, 1].tolist()):
        if best_f2 is None or f2 < best_f2:
            kept.append(i)
            best_f2 = f2
    return kept


def _staircase_3d(values, order) -> list[int]:
    # Staircase of the minimal (f2, f3) pairs seen so far: f2 ascending, f3 strictly descending.
    stair_f2: list[float] = []
    stair_f3: list[float] = []
    kept = []
    rows = values[order, 1:].tolist()
    for i, (f2, f3) in zip(order.tolist(), rows):
        pos = bisect.bisect_right(stair_f2, f2)  # entries with f2' <= f2 are stair[:pos]
        if pos and stair_f3[pos - 1] <= f3:
            continue  # the smallest f3 among f2' <= f2 sits at pos - 1
        kept.append(i)
        end = pos
        while end < len(stair_f2) and stair_f3[end] >= f3:
            end += 1  # entries now dominated in (f2, f3) by the new point
        stair_f2[pos:end] = [f2]
        stair_f3[pos:end] = [f3]
    return kept


def _filter_kd(values, order) -> list[int]:
    kept: list[int] = []
    block = np.empty((0, values.shape[1]))
    for i in order.tolist():
        v = values[i]
        if len(block) and np.any(np.all(block <= v, axis=1)):
            continue
        kept.append(i)
        block = np.vstack([block, v])
    return kept


@dataclass(frozen=True)
class Antichain:
    """Minimal points of an upper set in ``poset``, each with the implementation realising it."""

    poset: Poset
    points: tuple
    impls: tuple

    def __post_init__(self):
        if len(self.points) != len(self.impls):
            raise ValueError("an antichain needs one implementation per point")

    def __len__(self):
        return len(self.points)

    def __iter__(self):
        return iter(zip(self.points, self.impls))

    @property
    def empty(self) -> bool:
        return not self.points

    def is_antichain(self) -> bool:
        """Check (O(n^2)) that no point is below another; for tests."""
        p = self.points
        return not any(i != j and self.poset.leq(p[i], p[j]) for i in range(len(p)) for j in range(len(p)))


def minimize(poset: Poset, points, impls) -> Antichain:
    """Min of a finite set in ``poset``: the antichain of its minimal elements, input order kept.

    Exact duplicates keep the first. Numeric posets use :func:`pareto_min_indices` per group of
    the embedding; other posets use the O(n^2) pairwise filter.
    """
    points, impls = list(points), list(impls)
    n = len(points)
    if n <= 1:
        return Antichain(poset, tuple(points), tuple(impls))
    keys = [poset.numeric_key(p) for p in points]
    if any(k is None for k in keys):
        kept = [i for i in range(n)
                if not any(poset.leq(points[j], points[i]) and (j < i or not poset.leq(points[i], points[j]))
                           for j in range(n) if j != i)]
    else:
        groups: dict = {}
        for i, (g, _) in enumerate(keys):
            groups.setdefault(g, []).append(i)
        kept = []
        for members in groups.values():
            if len(members) == 1:
                kept.append(members[0])
                continue
            width = len(keys[members[0]][1])
            if len(members) <= 6:
                kept.extend(_small_min([keys[i][1] for i in members], members, width))
                continue
            block = np.array([keys[i][1] for i in members], dtype=float).reshape(len(members), width)
            kept.extend(members[j] for j in pareto_min_indices(block))
        kept.sort()
    return Antichain(poset, tuple(points[i] for i in kept), tuple(impls[i] for i in kept))


def _small_min(vectors, members, width) -> list[int]:
    """Pairwise filter for a handful of points (cheaper than numpy set-up)."""
    kept = []
    for a, va in enumerate(vectors):
        dominated = False
        for b, vb in enumerate(vectors):
            if b == a:
                continue
            if all(vb[c] <= va[c] for c in range(width)) and (b < a or any(vb[c] < va[c] for c in range(width))):
                dominated = True
                break
        if not dominated:
            kept.append(members[a])
    return kept


def maximize(poset: Poset, points, impls) -> Antichain:
    """Max of a finite set: Min in the opposite order (same representation)."""
    chain = minimize(Opposite(poset), points, impls)
    return Antichain(poset, chain.points, chain.impls)
