"""Posets for monotone co-design (Censi 2015, "A Mathematical Theory of Co-Design", Sec. 2).

A poset here is a small immutable object with ``leq(a, b)``, a ``bottom`` (and ``top`` where it
exists) and ``minimal_upper_bounds(a, b)`` (the antichain Min(up(a) & up(b)), needed by the loop).
Elements are plain hashable Python values (floats, ints, strings, tuples).

For fast Pareto filtering a poset may also provide ``numeric_key(x) -> (group, vector)``, an
order embedding: ``a <= b`` iff ``group(a) == group(b)`` and ``vector(a) <= vector(b)``
componentwise (vectors of floats, minimised). Chains embed as 1-vectors, discrete posets as a
group with an empty vector, products concatenate, opposites negate. Posets without such an
embedding (general finite posets) return ``None`` and get the generic O(n^2) filter.

Example::

    >>> P = Product(Reals(), Naturals(), Discrete(("AGD", "DARP")))
    >>> P.leq((1.0, 2, "AGD"), (1.5, 2, "AGD")), P.leq((1.0, 2, "AGD"), (1.5, 2, "DARP"))
    (True, False)
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

INF = math.inf


class Poset:
    """Interface; subclasses are frozen dataclasses."""

    bottom = None
    top = None

    def leq(self, a, b) -> bool:
        raise NotImplementedError

    def contains(self, x) -> bool:
        raise NotImplementedError

    def minimal_upper_bounds(self, a, b) -> list:
        """Min(up(a) & up(b)); a single join in a lattice, [] when a and b have no common upper bound."""
        raise NotImplementedError

    def numeric_key(self, x):
        return None


@dataclass(frozen=True)
class Reals(Poset):
    """[0, inf] with the usual order: the completed nonnegative reals (top = inf)."""

    bottom: float = 0.0
    top: float = INF

    def leq(self, a, b) -> bool:
        return a <= b

    def contains(self, x) -> bool:
        return isinstance(x, (int, float)) and not math.isnan(x) and x >= 0

    def minimal_upper_bounds(self, a, b) -> list:
        return [a if a >= b else b]

    def numeric_key(self, x):
        return (), (float(x),)


@dataclass(frozen=True)
class Naturals(Poset):
    """{0, 1, 2, ...} with top = inf (Censi's N-bar)."""

    bottom: int = 0
    top: float = INF

    def leq(self, a, b) -> bool:
        return a <= b

    def contains(self, x) -> bool:
        return x == INF or (isinstance(x, int) and not isinstance(x, bool) and x >= 0)

    def minimal_upper_bounds(self, a, b) -> list:
        return [a if a >= b else b]

    def numeric_key(self, x):
        return (), (float(x),)


@dataclass(frozen=True)
class Discrete(Poset):
    """A finite set ordered by equality only (no bottom unless it has one element)."""

    elements: tuple

    def __post_init__(self):
        if len(set(self.elements)) != len(self.elements):
            raise ValueError("Discrete poset elements must be distinct")

    @property
    def bottom(self):
        return self.elements[0] if len(self.elements) == 1 else None

    def leq(self, a, b) -> bool:
        return a == b

    def contains(self, x) -> bool:
        return x in self.elements

    def minimal_upper_bounds(self, a, b) -> list:
        return [a] if a == b else []

    def numeric_key(self, x):
        return (x,), ()


@dataclass(frozen=True)
class FinitePoset(Poset):
    """A finite poset given by its elements and cover relations ``(lower, upper)``.

    The order is the reflexive-transitive closure (computed once, O(n^3) Floyd-Warshall style);
    a cycle in the relations raises ValueError (the closure must be antisymmetric).
    """

    elements: tuple
    covers: tuple = ()

    def __post_init__(self):
        index = {e: i for i, e in enumerate(self.elements)}
        if len(index) != len(self.elements):
            raise ValueError("FinitePoset elements must be distinct")
        n = len(self.elements)
        below = [[i == j for j in range(n)] for i in range(n)]
        for lo, hi in self.covers:
            if lo not in index or hi not in index:
                raise ValueError(f"cover ({lo!r}, {hi!r}) names an unknown element")
            below[index[lo]][index[hi]] = True
        for k in range(n):
            for i in range(n):
                if below[i][k]:
                    row_k = below[k]
                    row_i = below[i]
                    for j in range(n):
                        if row_k[j]:
                            row_i[j] = True
        for i in range(n):
            for j in range(i + 1, n):
                if below[i][j] and below[j][i]:
                    raise ValueError(f"relations are cyclic: {self.elements[i]!r} and {self.elements[j]!r}")
        object.__setattr__(self, "_index", index)
        object.__setattr__(self, "_below", below)

    def _least(self, candidates):
        least = [c for c in candidates if all(self.leq(c, d) for d in candidates)]
        return least[0] if least else None

    @property
    def bottom(self):
        return self._least(self.elements)

    @property
    def top(self):
        greatest = [c for c in self.elements if all(self.leq(d, c) for d in self.elements)]
        return greatest[0] if greatest else None

    def leq(self, a, b) -> bool:
        return self._below[self._index[a]][self._index[b]]

    def contains(self, x) -> bool:
        return x in self._index

    def minimal_upper_bounds(self, a, b) -> list:
        ups = [c for c in self.elements if self.leq(a, c) and self.leq(b, c)]
        return [c for c in ups if not any(d != c and self.leq(d, c) for d in ups)]


@dataclass(frozen=True)
class Opposite(Poset):
    """P^op: the same elements, order reversed (bottom and top swap)."""

    base: Poset

    @property
    def bottom(self):
        return self.base.top

    @property
    def top(self):
        return self.base.bottom

    def leq(self, a, b) -> bool:
        return self.base.leq(b, a)

    def contains(self, x) -> bool:
        return self.base.contains(x)

    def minimal_upper_bounds(self, a, b) -> list:
        # Maximal lower bounds in the base; exact for chains, discrete posets and their products.
        if isinstance(self.base, (Reals, Naturals)):
            return [a if a <= b else b]
        if isinstance(self.base, Product):
            return Product(*(Opposite(p) for p in self.base.factors)).minimal_upper_bounds(a, b)
        if isinstance(self.base, Opposite):
            return self.base.base.minimal_upper_bounds(a, b)
        if isinstance(self.base, Discrete):
            return [a] if a == b else []
        lows = [c for c in self.base.elements if self.base.leq(c, a) and self.base.leq(c, b)]
        return [c for c in lows if not any(d != c and self.base.leq(c, d) for d in lows)]

    def numeric_key(self, x):
        key = self.base.numeric_key(x)
        if key is None:
            return None
        group, vector = key
        return group, tuple(-v for v in vector)


class Product(Poset):
    """P1 x ... x Pk with the componentwise order; elements are k-tuples."""

    def __init__(self, *factors: Poset):
        if not factors:
            raise ValueError("Product needs at least one factor")
        self.factors = tuple(factors)

    def __repr__(self):
        return f"Product{self.factors!r}"

    def __eq__(self, other):
        return isinstance(other, Product) and other.factors == self.factors

    def __hash__(self):
        return hash(self.factors)

    def __len__(self):
        return len(self.factors)

    @property
    def bottom(self):
        b = tuple(p.bottom for p in self.factors)
        return None if any(x is None for x in b) else b

    @property
    def top(self):
        t = tuple(p.top for p in self.factors)
        return None if any(x is None for x in t) else t

    def leq(self, a, b) -> bool:
        return all(p.leq(x, y) for p, x, y in zip(self.factors, a, b))

    def contains(self, x) -> bool:
        return (isinstance(x, tuple) and len(x) == len(self.factors)
                and all(p.contains(v) for p, v in zip(self.factors, x)))

    def minimal_upper_bounds(self, a, b) -> list:
        per_factor = [p.minimal_upper_bounds(x, y) for p, x, y in zip(self.factors, a, b)]
        return [tuple(c) for c in itertools.product(*per_factor)]

    def numeric_key(self, x):
        groups, vector = [], []
        for p, v in zip(self.factors, x):
            key = p.numeric_key(v)
            if key is None:
                return None
            groups.append(key[0])
            vector.extend(key[1])
        return tuple(groups), tuple(vector)


def power(poset: Poset, k: int) -> Product:
    """P^k, e.g. power(Reals(), 3) for (cost_usd, energy_wh, time_s)."""
    return Product(*([poset] * k))


def numeric_embedding(poset: Poset) -> bool:
    """True when every element of ``poset`` has a numeric key (fast Pareto filters apply)."""
    if isinstance(poset, (Reals, Naturals, Discrete)):
        return True
    if isinstance(poset, Opposite):
        return numeric_embedding(poset.base)
    if isinstance(poset, Product):
        return all(numeric_embedding(p) for p in poset.factors)
    return False
