"""Monotone design problems with implementation (MDPI) and their compositions.

A DP maps functionalities F to resources R (paper Def. "MDPI"; Censi 2015). Two queries:

- ``h(f)``      FixFunMinRes: the antichain of minimal resources providing f, each resource
                point paired with the implementation that realises it;
- ``h_dual(r)`` FixResMaxFun: the antichain of maximal functionalities a budget r provides.
                Only where it is a finite antichain (catalogs, series, parallel, switches,
                limits, loops of those, maps given an inverse). Continuous trade-offs such as the
                dual of a sum (every split of r) are not finite; they raise NotImplementedError
                instead of PyMCDP's fixed-resolution approximation.

Compositions: :class:`Series` (Min of the union over r1 in h1(f) of h2(r1), not a Minkowski sum),
:class:`Parallel` (product of antichains), :class:`Switch` (coproduct keyed by a discrete
functionality), :class:`Loop` (feedback, least fixed point by Kleene iteration from the bottom),
plus the primitives :class:`Catalog`, :class:`MonotoneMap` (sum, scaling, rewiring),
:class:`Limit` (a resource budget) and :class:`Memo` (caching).

Implementations are nested tuples whose leaves are :class:`Leaf` (tag, value); ``leaves(impl)``
flattens them into a dict, which is how a front point's design is read back.

Example (the analytic loop r >= f + a r, least fixed point f / (1 - a))::

    >>> from milpdesign.solvers.antichain.posets import Reals
    >>> R = Reals()
    >>> inner = MonotoneMap(Product(R, R), Product(R, R), lambda fp: (fp[0] + 0.5 * fp[1],) * 2)
    >>> Loop(inner).h(2.0).points     # 4.0 to within the loop tolerance (1e-12 relative)
    (3.99999999999...,)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from milpdesign.solvers.antichain.antichains import Antichain, maximize, minimize
from milpdesign.solvers.antichain.posets import Discrete, Opposite, Poset, Product


@dataclass(frozen=True)
class Leaf:
    """A named implementation choice (a catalog entry, a branch, a loop's feedback value)."""

    tag: str
    value: object


def leaves(impl) -> dict:
    """Flatten a nested implementation into {tag: value}; duplicate tags raise ValueError."""
    out: dict = {}

    def walk(x):
        if isinstance(x, Leaf):
            if x.tag in out:
                raise ValueError(f"implementation tag {x.tag!r} occurs twice")
            out[x.tag] = x.value
        elif isinstance(x, tuple):
            for y in x:
                walk(y)

    walk(impl)
    return out


@dataclass
class SolveStats:
    """Counters filled during a query: antichain widths and Kleene iterations per DP name."""

    max_width: dict = field(default_factory=dict)  # DP name -> widest antichain it returned
    calls: dict = field(default_factory=dict)  # DP name -> number of h / h_dual evaluations
    kleene_iterations: dict = field(default_factory=dict)  # loop name -> list of iteration counts
    cache_hits: int = 0

    def record(self, name: str, chain: Antichain) -> Antichain:
        if name:
            self.calls[name] = self.calls.get(name, 0) + 1
            if len(chain) > self.max_width.get(name, -1):
                self.max_width[name] = len(chain)
        return chain


class DP:
    """Interface. ``F`` and ``R`` are posets; ``name`` labels stats and implementation leaves."""

    F: Poset
    R: Poset
    name: str = ""

    def h(self, f, stats: SolveStats | None = None) -> Antichain:
        raise NotImplementedError

    def h_dual(self, r, stats: SolveStats | None = None) -> Antichain:
        raise NotImplementedError(f"{type(self).__name__} {self.name!r}: FixResMaxFun is not a finite antichain")

    def _out(self, stats, chain):
        return stats.record(self.name, chain) if stats is not None else chain


class Catalog(DP):
    """A finite table of implementations i with provided prov(i) and required req(i).

    h(f) = Min{req(i) : f <= prov(i)}, h_dual(r) = Max{prov(i) : req(i) <= r}. O(n) filter plus
    one Pareto-min. The implementation of a point is Leaf(name, entry label).
    """

    def __init__(self, F: Poset, R: Poset, entries, name: str = "catalog"):
        self.F, self.R, self.name = F, R, name
        self.entries = tuple((prov, req, label) for prov, req, label in entries)

    def h(self, f, stats=None):
        hits = [(req, Leaf(self.name, label)) for prov, req, label in self.entries if self.F.leq(f, prov)]
        return self._out(stats, minimize(self.R, [p for p, _ in hits], [i for _, i in hits]))

    def h_dual(self, r, stats=None):
        hits = [(prov, Leaf(self.name, label)) for prov, req, label in self.entries if self.R.leq(req, r)]
        return self._out(stats, maximize(self.F, [p for p, _ in hits], [i for _, i in hits]))


class MonotoneMap(DP):
    """A DP with a single resource g(f) for a monotone map g (sums, scalings, rewiring).

    ``dual`` (optional) maps a resource r to the list of maximal f with g(f) <= r.
    """

    def __init__(self, F: Poset, R: Poset, fn, dual=None, name: str = ""):
        self.F, self.R, self.fn, self.dual, self.name = F, R, fn, dual, name

    def h(self, f, stats=None):
        return self._out(stats, Antichain(self.R, (self.fn(f),), (None,)))

    def h_dual(self, r, stats=None):
        if self.dual is None:
            return super().h_dual(r, stats)
        points = list(self.dual(r))
        return self._out(stats, maximize(self.F, points, [None] * len(points)))


def identity(P: Poset, name: str = "") -> MonotoneMap:
    return MonotoneMap(P, P, lambda x: x, dual=lambda r: [r], name=name)


class Limit(DP):
    """Identity on P restricted to resources <= budget (FixResMaxFun-style filtering).

    h(r) = {r} if r <= budget else {} (infeasible); h_dual(r) = Max of the lower bounds of r and
    the budget.
    """

    def __init__(self, P: Poset, budget, name: str = "limit"):
        self.F = self.R = P
        self.budget, self.name = budget, name

    def h(self, f, stats=None):
        ok = self.R.leq(f, self.budget)
        return self._out(stats, Antichain(self.R, (f,) if ok else (), (None,) if ok else ()))

    def h_dual(self, r, stats=None):
        lows = Opposite(self.F).minimal_upper_bounds(r, self.budget)
        return self._out(stats, maximize(self.F, lows, [None] * len(lows)))


class Series(DP):
    """d1 then d2 (resources of d1 are functionalities of d2): Min U_{r1 in h1(f)} h2(r1).

    Cost: |h1(f)| evaluations of h2 plus one Pareto-min of the union. The dual is
    Max U_{f2 in h2'(r)} h1'(f2).
    """

    def __init__(self, d1: DP, d2: DP, name: str = ""):
        if d1.R != d2.F:
            raise ValueError(f"series {name!r}: resources of {d1.name!r} ({d1.R}) != functionalities of "
                             f"{d2.name!r} ({d2.F})")
        self.d1, self.d2, self.F, self.R, self.name = d1, d2, d1.F, d2.R, name

    def h(self, f, stats=None):
        points, impls = [], []
        for r1, i1 in self.d1.h(f, stats):
            for r2, i2 in self.d2.h(r1, stats):
                points.append(r2)
                impls.append((i1, i2) if i1 is not None or i2 is not None else None)
        return self._out(stats, minimize(self.R, points, impls))

    def h_dual(self, r, stats=None):
        points, impls = [], []
        for f2, i2 in self.d2.h_dual(r, stats):
            for f1, i1 in self.d1.h_dual(f2, stats):
                points.append(f1)
                impls.append((i1, i2) if i1 is not None or i2 is not None else None)
        return self._out(stats, maximize(self.F, points, impls))


class Parallel(DP):
    """d1 x ... x dk on tuple functionalities and resources: the product of the antichains.

    A product of antichains is an antichain of the product order, so no Min is needed; the width
    is the product of the widths.
    """

    def __init__(self, *dps: DP, name: str = ""):
        self.dps = tuple(dps)
        self.F = Product(*(d.F for d in dps))
        self.R = Product(*(d.R for d in dps))
        self.name = name

    def _combine(self, chains, poset):
        points, impls = [()], [()]
        for chain in chains:
            points = [(*p, q) for p in points for q in chain.points]
            impls = [(*i, j) for i in impls for j in chain.impls]
        return Antichain(poset, tuple(points), tuple(impls))

    def h(self, f, stats=None):
        chains = []
        for d, x in zip(self.dps, f):
            chain = d.h(x, stats)
            if chain.empty:
                return self._out(stats, Antichain(self.R, (), ()))
            chains.append(chain)
        return self._out(stats, self._combine(chains, self.R))

    def h_dual(self, r, stats=None):
        chains = [d.h_dual(x, stats) for d, x in zip(self.dps, r)]
        return self._out(stats, self._combine(chains, self.F))


class Switch(DP):
    """Coproduct over a discrete choice: F = Discrete(keys) x F', h((k, f')) = branch_k.h(f').

    All branches share F' and R. The implementation records the branch as Leaf(name, key).
    """

    def __init__(self, branches: dict, name: str = "switch"):
        if not branches:
            raise ValueError(f"switch {name!r} needs at least one branch")
        first = next(iter(branches.values()))
        for key, d in branches.items():
            if d.F != first.F or d.R != first.R:
                raise ValueError(f"switch {name!r}: branch {key!r} has different posets")
        self.branches = dict(branches)
        self.F = Product(Discrete(tuple(branches)), first.F)
        self.R, self.name = first.R, name

    def h(self, f, stats=None):
        key, rest = f
        if key not in self.branches:
            raise ValueError(f"switch {self.name!r}: unknown choice {key!r}")
        chain = self.branches[key].h(rest, stats)
        tag = Leaf(self.name, key)
        return self._out(stats, Antichain(self.R, chain.points, tuple((tag, i) for i in chain.impls)))

    def h_dual(self, r, stats=None):
        points, impls = [], []
        for key, d in self.branches.items():
            for f, i in d.h_dual(r, stats):
                points.append((key, f))
                impls.append((Leaf(self.name, key), i))
        return self._out(stats, maximize(self.F, points, impls))


class Memo(DP):
    """Caches h and h_dual of ``dp`` by argument (arguments must be hashable)."""

    def __init__(self, dp: DP):
        self.dp, self.F, self.R, self.name = dp, dp.F, dp.R, ""
        self._h: dict = {}
        self._dual: dict = {}

    def h(self, f, stats=None):
        if f in self._h:
            if stats is not None:
                stats.cache_hits += 1
            return self._h[f]
        self._h[f] = out = self.dp.h(f, stats)
        return out

    def h_dual(self, r, stats=None):
        if r not in self._dual:
            self._dual[r] = self.dp.h_dual(r, stats)
        return self._dual[r]


class KleeneDivergence(RuntimeError):
    """The Kleene sequence did not settle within the iteration cap."""


class Loop(DP):
    """Feedback: ``inner``: F1 x P -> R1 x P with the fed-back resource p wired to the functionality.

    Feasible (f1, r1): some p with (r1, p) in up(h_inner(f1, p)), i.e. the loop wire enforces
    "required p <= provided p". FixFunMinRes is the least fixed point of
    Psi(S) = Min U_{(r1, p) in S} {s v (r1, p) : s in h_inner(f1, p)}
    computed by Kleene iteration from S0 = {bottom} (Censi 2015, Thm. 5; v is the least upper
    bound). The chain ascends; an empty iterate means infeasible (no implementation can close the
    loop). Points with an infinite coordinate (the top of R+: an unbounded requirement) are not
    realisable and are dropped.

    Termination without exact float equality: stop when two successive antichains have the same
    size and, matched in sorted order, agree within ``rel_tol`` per coordinate
    (|a - b| <= rel_tol * max(1, |a|, |b|)); discrete coordinates must be equal. On posets without
    a numeric embedding the test is exact set equality (finite posets: the chain is finite).
    Iterating from below means the result can undershoot the true fixed point by at most the
    last step (within rel_tol of it); see the analytic test. More than ``max_iterations`` raises
    :class:`KleeneDivergence`.

    The implementation of a result point is (inner implementation, Leaf(name + ".feedback", p)).
    FixResMaxFun iterates the dual map downwards from the top element the same way.
    """

    def __init__(self, inner: DP, name: str = "loop", rel_tol: float = 1e-12, max_iterations: int = 10_000):
        if not (isinstance(inner.F, Product) and isinstance(inner.R, Product)
                and len(inner.F) == 2 and len(inner.R) == 2 and inner.F.factors[1] == inner.R.factors[1]):
            raise ValueError(f"loop {name!r}: inner DP must map F1 x P -> R1 x P (same P)")
        self.inner, self.name = inner, name
        self.F, self.R = inner.F.factors[0], inner.R.factors[0]
        self.P = inner.F.factors[1]
        self.rel_tol, self.max_iterations = rel_tol, max_iterations

    def h(self, f, stats=None):
        space = self.inner.R
        start = space.bottom
        if start is None:
            raise ValueError(f"loop {self.name!r}: the resource space has no bottom element")
        chain = Antichain(space, (start,), (None,))
        for iteration in range(1, self.max_iterations + 1):
            points, impls = [], []
            for (r1, p), _ in chain:
                for s, impl in self.inner.h((f, p), stats):
                    for joined in space.minimal_upper_bounds(s, (r1, p)):
                        if _finite(space, joined):
                            points.append(joined)
                            impls.append(impl)
            nxt = minimize(space, points, impls)
            if nxt.empty or _settled(space, chain, nxt, self.rel_tol):
                return self._finish(stats, iteration, nxt, self.R, minimize)
            chain = nxt
        raise KleeneDivergence(f"loop {self.name!r}: no fixed point within {self.max_iterations} Kleene iterations")

    def h_dual(self, r, stats=None):
        space = self.inner.F
        start = space.top
        if start is None:
            raise ValueError(f"loop {self.name!r}: the functionality space has no top element")
        chain = Antichain(space, (start,), (None,))
        down = Opposite(space)
        for iteration in range(1, self.max_iterations + 1):
            points, impls = [], []
            for (f1, p), _ in chain:
                for g, impl in self.inner.h_dual((r, p), stats):
                    for met in down.minimal_upper_bounds(g, (f1, p)):
                        points.append(met)
                        impls.append(impl)
            nxt = maximize(space, points, impls)
            if nxt.empty or _settled(space, chain, nxt, self.rel_tol):
                return self._finish(stats, iteration, nxt, self.F, maximize)
            chain = nxt
        raise KleeneDivergence(f"loop {self.name!r}: no fixed point within {self.max_iterations} Kleene iterations")

    def _finish(self, stats, iteration, chain, poset, extremize):
        if stats is not None:
            stats.kleene_iterations.setdefault(self.name, []).append(iteration)
        out = extremize(poset, [x for x, _ in chain.points],
                        [(impl, Leaf(self.name + ".feedback", p)) for (_, p), impl in chain])
        return self._out(stats, out)


def _finite(poset: Poset, x) -> bool:
    key = poset.numeric_key(x)
    return key is None or all(math.isfinite(v) for v in key[1])


def _settled(poset: Poset, a: Antichain, b: Antichain, rel_tol: float) -> bool:
    if len(a) != len(b):
        return False
    ka = [poset.numeric_key(p) for p in a.points]
    kb = [poset.numeric_key(p) for p in b.points]
    if any(k is None for k in ka + kb):
        return set(a.points) == set(b.points)
    ka.sort(key=_sort_key)
    kb.sort(key=_sort_key)
    for (ga, va), (gb, vb) in zip(ka, kb):
        if ga != gb:
            return False
        for x, y in zip(va, vb):
            if x != y and not (math.isfinite(x) and math.isfinite(y)
                               and abs(x - y) <= rel_tol * max(1.0, abs(x), abs(y))):
                return False
    return True


def _sort_key(key):
    group, vector = key
    return (repr(group), vector)
