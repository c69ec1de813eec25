"""Posets and the Pareto-min operator of milpdesign.solvers.antichain, against brute force."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from milpdesign.solvers.antichain.antichains import Antichain, maximize, minimize, pareto_min_indices
from milpdesign.solvers.antichain.posets import (
    Discrete,
    FinitePoset,
    Naturals,
    Opposite,
    Product,
    Reals,
    numeric_embedding,
    power,
)


def brute_min(values) -> list[int]:
    """O(n^2) reference: i is kept iff no j weakly dominates it (earlier duplicates win)."""
    values = np.asarray(values, dtype=float)
    kept = []
    for i, v in enumerate(values):
        dominated = False
        for j, w in enumerate(values):
            if j != i and np.all(w <= v) and (np.any(w < v) or j < i):
                dominated = True
                break
        if not dominated:
            kept.append(i)
    return kept


def test_reals_naturals_top_and_bottom():
    R, N = Reals(), Naturals()
    assert R.bottom == 0.0 and R.top == math.inf and R.leq(3.0, math.inf)
    assert N.contains(3) and not N.contains(-1) and not N.contains(1.5) and N.contains(math.inf)
    assert R.minimal_upper_bounds(2.0, 5.0) == [5.0]


def test_opposite_reverses_order_and_swaps_extremes():
    P = Opposite(Reals())
    assert P.leq(5.0, 2.0) and not P.leq(2.0, 5.0)
    assert P.bottom == math.inf and P.top == 0.0
    assert P.minimal_upper_bounds(2.0, 5.0) == [2.0]
    assert Opposite(Opposite(Reals())).leq(2.0, 5.0)


def test_product_order_and_joins():
    P = Product(Reals(), Naturals(), Discrete(("a", "b")))
    assert P.leq((1.0, 2, "a"), (1.5, 2, "a"))
    assert not P.leq((1.0, 2, "a"), (1.5, 2, "b"))
    assert not P.leq((1.0, 3, "a"), (1.5, 2, "a"))
    assert P.minimal_upper_bounds((1.0, 3, "a"), (2.0, 1, "a")) == [(2.0, 3, "a")]
    assert P.minimal_upper_bounds((1.0, 3, "a"), (2.0, 1, "b")) == []  # discrete: no common bound
    assert P.bottom is None  # the discrete factor has no least element
    assert power(Reals(), 3).bottom == (0.0, 0.0, 0.0)


def test_finite_poset_closure_bounds_and_cycles():
    # Diamond: bot < x, y < top, plus an isolated z.
    P = FinitePoset(("bot", "x", "y", "top", "z"), (("bot", "x"), ("bot", "y"), ("x", "top"), ("y", "top")))
    assert P.leq("bot", "top") and not P.leq("x", "y") and not P.leq("z", "top")
    assert P.minimal_upper_bounds("x", "y") == ["top"]
    assert P.minimal_upper_bounds("x", "z") == []
    assert P.bottom is None  # z is incomparable with bot
    assert FinitePoset(("a", "b"), (("a", "b"),)).bottom == "a"
    with pytest.raises(ValueError, match="cyclic"):
        FinitePoset(("a", "b"), (("a", "b"), ("b", "a")))
    assert not numeric_embedding(P) and numeric_embedding(Product(Reals(), Opposite(Naturals())))


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 60), st.integers(1, 5), st.integers(0, 2**31 - 1), st.booleans())
def test_pareto_min_matches_brute_force(n, k, seed, coarse):
    rng = np.random.default_rng(seed)
    values = rng.integers(0, 4, size=(n, k)).astype(float) if coarse else rng.random((n, k))
    assert pareto_min_indices(values) == brute_min(values)


def test_pareto_min_small_cases_and_errors():
    assert pareto_min_indices(np.array([[1, 3], [2, 2], [2, 3], [1, 3], [3, 1]])) == [0, 1, 4]
    assert pareto_min_indices(np.zeros((0, 3))) == []
    assert pareto_min_indices(np.array([[2.0], [1.0], [1.0]])) == [1]
    # 3-D staircase: a point dominated only through a point that was removed from the stair.
    v = np.array([[0, 5, 5], [1, 1, 9], [1, 4, 4], [2, 4, 4.5], [3, 0.5, 8], [3, 6, 6]], dtype=float)
    assert pareto_min_indices(v) == brute_min(v)
    assert pareto_min_indices(np.array([[1.0, math.inf], [math.inf, 1.0], [math.inf, math.inf]])) == [0, 1]
    with pytest.raises(ValueError):
        pareto_min_indices(np.array([[1.0, math.nan]]))


def test_minimize_groups_discrete_and_keeps_first_duplicate():
    P = Product(Discrete(("A", "B")), Reals(), Reals())
    pts = [("A", 1, 2), ("B", 5, 5), ("A", 1, 2), ("A", 0.5, 3), ("A", 2, 2), ("B", 6, 6)]
    chain = minimize(P, pts, list("abcdef"))
    assert chain.points == (("A", 1, 2), ("B", 5, 5), ("A", 0.5, 3))
    assert chain.impls == ("a", "b", "d")
    assert chain.is_antichain()


def test_minimize_generic_finite_poset_and_maximize():
    P = FinitePoset(("bot", "x", "y", "top"), (("bot", "x"), ("bot", "y"), ("x", "top"), ("y", "top")))
    assert minimize(P, ["top", "x", "y", "x"], [1, 2, 3, 4]).impls == (2, 3)
    assert maximize(P, ["bot", "x", "y"], [1, 2, 3]).points == ("x", "y")
    assert maximize(Product(Reals(), Reals()), [(1, 1), (2, 0), (0.5, 0.5)], [1, 2, 3]).points == ((1, 1), (2, 0))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3), st.sampled_from("ab")), max_size=25))
def test_minimize_product_with_discrete_matches_pairwise(points):
    P = Product(Naturals(), Naturals(), Discrete(("a", "b")))
    chain = minimize(P, points, list(range(len(points))))
    expected = [i for i, p in enumerate(points)
                if not any(j != i and P.leq(q, p) and (j < i or q != p) for j, q in enumerate(points))]
    assert list(chain.impls) == expected
    assert chain.is_antichain()


def test_antichain_needs_one_impl_per_point():
    with pytest.raises(ValueError):
        Antichain(Reals(), (1.0, 2.0), (None,))


def test_staircase_on_a_large_front():
    # 20000 points on a 3-D front plus dominated copies (its speed is in benchmarks/bench_antichain.py).
    rng = np.random.default_rng(0)
    x = rng.random((20000, 2))
    front = np.column_stack([x, 2.0 - x.sum(axis=1)])
    values = np.vstack([front, front + 0.1])
    kept = pareto_min_indices(values)
    assert kept == list(range(20000))


def test_itertools_sanity_of_product_bounds():
    P = Product(Reals(), Reals())
    pts = list(itertools.product([0.0, 1.0, 2.0], repeat=2))
    assert minimize(P, pts, pts).points == ((0.0, 0.0),)
