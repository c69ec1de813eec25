"""Design problems and compositions: monotonicity, analytic loops, series/parallel laws, duals."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from milpdesign.model.catalog import load_catalog
from milpdesign.model.resources import InfeasibleRobot, battery_mass_budget_kg, design_robot
from milpdesign.solvers.antichain.antichains import maximize, minimize
from milpdesign.solvers.antichain.codesign import BatteryDP, capacity_loop, fleet_composer, robot_dp, slot_dp
from milpdesign.solvers.antichain.dp import (
    Catalog,
    KleeneDivergence,
    Limit,
    Loop,
    MonotoneMap,
    Parallel,
    Series,
    SolveStats,
    Switch,
    identity,
    leaves,
)
from milpdesign.solvers.antichain.posets import Discrete, Product, Reals

R = Reals()
R2 = Product(R, R)
CATALOG = load_catalog()


def covers(lower, upper, poset) -> bool:
    """up(upper) is inside up(lower): every point of ``upper`` is above a point of ``lower``."""
    return all(any(poset.leq(a, b) for a in lower.points) for b in upper.points)


def random_catalog(rng, n, name, f_dim=2, r_dim=2):
    F, Rr = Product(*([R] * f_dim)), Product(*([R] * r_dim))
    entries = [(tuple(rng.integers(0, 5, f_dim).astype(float)), tuple(rng.integers(0, 5, r_dim).astype(float)), i)
               for i in range(n)]
    return Catalog(F, Rr, entries, name=name)


# ---------------------------------------------------------------- monotonicity


def test_battery_dp_is_monotone_and_matches_design_robot():
    dp = BatteryDP(CATALOG.batteries)
    chains = [dp.h(c) for c in (0.0, 10.0, 55.5, 300.0, 1200.0)]
    for lo, hi in itertools.pairwise(chains):
        assert covers(lo, hi, dp.R)
    for c in (0.0, 10.0, 300.0):
        chain = dp.h(c)
        assert chain.is_antichain()
        every = minimize(dp.R, [(c / b.alpha_wh_per_usd, c / b.rho_wh_per_kg) for b in CATALOG.batteries],
                         [b.technology for b in CATALOG.batteries])
        assert chain.points == every.points and [i.value for i in chain.impls] == list(every.impls)
    # least-cost feasible technology under a mass budget == design_robot's choice
    budget = battery_mass_budget_kg(CATALOG, "aerial_m", "V1")
    for c in (50.0, 400.0, 800.0):
        fits = [(cost, name) for (cost, mass), name in zip(dp.h(c).points, [i.value for i in dp.h(c).impls])
                if mass <= budget]
        assert min(fits)[1] == design_robot(CATALOG, "aerial_m", "V1", c).battery


def test_robot_dp_monotone_infeasible_and_reproduces_design():
    dp = robot_dp(CATALOG, "aerial_m", "V2")
    caps = np.linspace(0.0, 2000.0, 41)
    chains = [dp.h(float(c)) for c in caps]
    for lo, hi in itertools.pairwise(chains):
        assert covers(lo, hi, dp.R)  # an empty antichain (infeasible) covers nothing above it
    for c, chain in zip(caps, chains):
        try:
            ref = design_robot(CATALOG, "aerial_m", "V2", float(c))
        except InfeasibleRobot:
            assert chain.empty
            continue
        (cost,), (impl,) = chain.points, chain.impls
        assert cost == ref.cost_usd
        assert leaves(impl)["battery[aerial_m]"] == ref.battery


def test_slot_and_capacity_loop_are_monotone_in_demand_and_count():
    slot = slot_dp(CATALOG, "ground")
    loop = capacity_loop(CATALOG, "ground")
    prev_slot = prev_loop = None
    too_much = 1.01 * battery_mass_budget_kg(CATALOG, "ground", "V1") * max(b.rho_wh_per_kg for b in CATALOG.batteries)
    for n, e in [(1, 10.0), (1, 200.0), (2, 200.0), (3, 900.0), (3, too_much)]:
        s = slot.h(("V1", (n, e)))
        lp = loop.h(("V1", n, e))
        if prev_slot is not None:
            assert covers(prev_slot, s, slot.R) and covers(prev_loop, lp, loop.R)
        prev_slot, prev_loop = s, lp
    assert loop.h(("V1", 3, too_much)).empty  # beyond any battery within m_max
    assert loop.h(("", 0, 0.0)).points == ((0.0, 0.0),)


def test_fleet_composer_is_monotone_in_required_energies_and_sums_types():
    fleet = (("V2", 2), ("", 0), ("V1", 1))
    composer = fleet_composer(CATALOG, ("aerial_m", "aerial_l", "ground"), Discrete((fleet,)))
    demands = [(50.0, 0.0, 100.0), (80.0, 0.0, 100.0), (80.0, 0.0, 400.0), (2000.0, 0.0, 400.0)]
    chains = [composer.h((fleet, e)) for e in demands]
    for lo, hi in itertools.pairwise(chains):
        assert covers(lo, hi, composer.R)
    (cost, energy), = chains[2].points
    assert energy == 2 * 80.0 + 400.0
    assert cost == 2 * design_robot(CATALOG, "aerial_m", "V2", 80.0).cost_usd + design_robot(
        CATALOG, "ground", "V1", 400.0).cost_usd
    assert chains[3].empty  # 2000 Wh exceeds what an aerial_m V2 can lift


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_catalog_series_parallel_monotone(seed):
    rng = np.random.default_rng(seed)
    a, b = random_catalog(rng, 8, "a"), random_catalog(rng, 8, "b")
    def pair():
        lo = rng.integers(0, 3, 2).astype(float)
        return tuple(lo), tuple(lo + rng.integers(0, 2, 2))

    (lo_a, hi_a), (lo_b, hi_b) = pair(), pair()
    for dp, f_lo, f_hi in ((a, lo_a, hi_a), (Series(a, b), lo_a, hi_a), (Parallel(a, b), (lo_a, lo_b), (hi_a, hi_b))):
        assert covers(dp.h(f_lo), dp.h(f_hi), dp.R)


# ---------------------------------------------------------------- loops


def analytic_loop(a: float, budget: float | None = None, **kw) -> Loop:
    """r >= f + a r: inner (f, p) -> (f + a p, f + a p), optionally capped by r <= budget."""
    body = MonotoneMap(R2, R2, lambda fp: (fp[0] + a * fp[1], fp[0] + a * fp[1]))
    if budget is not None:
        body = Series(body, Limit(R2, (budget, budget)))
    return Loop(body, name="analytic", **kw)


@pytest.mark.parametrize("a", [0.0, 0.3, 0.5, 0.9])
@pytest.mark.parametrize("f", [0.0, 1.0, 7.5])
def test_loop_least_fixed_point_is_f_over_one_minus_a(a, f):
    stats = SolveStats()
    chain = analytic_loop(a).h(f, stats)
    (r,), = [chain.points]
    assert r == pytest.approx(f / (1 - a), rel=1e-9, abs=1e-12)
    assert r <= f / (1 - a) * (1 + 1e-12) + 1e-15  # Kleene from below never overshoots
    assert stats.kleene_iterations["analytic"][0] >= 1
    assert leaves(chain.impls[0])["analytic.feedback"] == pytest.approx(r)


def test_loop_without_fixed_point_is_infeasible_or_diverges():
    # a >= 1 with f > 0: the requirement grows past any budget -> empty antichain.
    assert analytic_loop(1.0, budget=100.0).h(1.0).empty
    assert analytic_loop(2.0, budget=1e6).h(0.5).empty
    # below the budget the same loop is feasible
    assert analytic_loop(0.5, budget=100.0).h(1.0).points[0] == pytest.approx(2.0)
    # unbounded R+: no finite fixed point; the iteration cap reports it
    with pytest.raises(KleeneDivergence):
        analytic_loop(1.0, max_iterations=200).h(1.0)
    # f = 0 and a = 1: the bottom is already a fixed point
    assert analytic_loop(1.0).h(0.0).points == (0.0,)


def catalog_loop_reference(entries, f1, r1=None):
    """Brute force of a catalog loop F1 x P -> R1 x P: entries with q <= p_prov close the loop."""
    closed = [(f, p, r, q, label) for (f, p), (r, q), label in entries if q <= p]
    if r1 is None:
        hits = [(r, label) for f, p, r, q, label in closed if f >= f1]
        return sorted(set(r for r, _ in minimize(R, [r for r, _ in hits], [label for _, label in hits])))
    hits = [(f, label) for f, p, r, q, label in closed if r <= r1]
    return sorted(set(maximize(R, [f for f, _ in hits], [label for _, label in hits]).points))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_catalog_loop_min_res_and_max_fun_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    entries = [((float(rng.integers(0, 6)), float(rng.integers(0, 6))),
                (float(rng.integers(0, 6)), float(rng.integers(0, 6))), i) for i in range(10)]
    loop = Loop(Catalog(R2, R2, entries, name="cat"), name="L")
    for f1 in (0.0, 2.0, 5.0):
        got = loop.h(f1)
        assert sorted(set(got.points)) == catalog_loop_reference(entries, f1)
        for point, impl in got:  # the recorded entry really realises the point and closes the loop
            label = leaves(impl)["cat"]
            (f, p), (r, q), _ = entries[label]
            assert r == point and q <= p and f >= f1
    for r1 in (0.0, 3.0, 5.0):
        assert sorted(set(loop.h_dual(r1).points)) == catalog_loop_reference(entries, None, r1)


# ---------------------------------------------------------------- series / parallel laws


def brute_series(c1, c2, f):
    pts = [(r2, (l1, l2)) for p1, r1, l1 in c1.entries if c1.F.leq(f, p1)
           for p2, r2, l2 in c2.entries if c2.F.leq(r1, p2)]
    return set(minimize(c2.R, [p for p, _ in pts], [i for _, i in pts]).points)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_series_matches_brute_force_and_is_associative(seed):
    rng = np.random.default_rng(seed)
    a, b, c = (random_catalog(rng, 7, n) for n in "abc")
    f = tuple(rng.integers(0, 3, 2).astype(float))
    s = Series(a, b)
    assert set(s.h(f).points) == brute_series(a, b, f)
    left, right = Series(Series(a, b), c), Series(a, Series(b, c))
    assert set(left.h(f).points) == set(right.h(f).points)
    assert set(Series(identity(a.F), a).h(f).points) == set(a.h(f).points) == set(Series(a, identity(a.R)).h(f).points)
    for point, impl in s.h(f):  # implementations reproduce the point
        tags = leaves(impl)
        p1, r1, _ = a.entries[tags["a"]]
        p2, r2, _ = b.entries[tags["b"]]
        assert a.F.leq(f, p1) and b.F.leq(r1, p2) and r2 == point
    # FixResMaxFun of the series == brute force Max over compatible pairs
    r = tuple(rng.integers(0, 5, 2).astype(float))
    pairs = [p1 for p1, r1, _ in a.entries for p2, r2, _ in b.entries if b.F.leq(r1, p2) and b.R.leq(r2, r)]
    assert set(s.h_dual(r).points) == set(maximize(a.F, pairs, [None] * len(pairs)).points)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_parallel_is_the_product_and_commutes_up_to_swap(seed):
    rng = np.random.default_rng(seed)
    a, b = random_catalog(rng, 6, "a"), random_catalog(rng, 6, "b")
    fa, fb = (tuple(rng.integers(0, 3, 2).astype(float)) for _ in range(2))
    ab, ba = Parallel(a, b).h((fa, fb)), Parallel(b, a).h((fb, fa))
    assert set(ab.points) == set(itertools.product(a.h(fa).points, b.h(fb).points))
    assert set(ab.points) == {(y, x) for x, y in ba.points}
    assert ab.is_antichain()
    ra, rb = (tuple(rng.integers(0, 5, 2).astype(float)) for _ in range(2))
    assert set(Parallel(a, b).h_dual((ra, rb)).points) == set(
        itertools.product(a.h_dual(ra).points, b.h_dual(rb).points))
    # series distributes over parallel: (a ; c) x (b ; d) == (a x b) ; (c x d)
    c, d = random_catalog(rng, 6, "c"), random_catalog(rng, 6, "d")
    lhs = Parallel(Series(a, c), Series(b, d)).h((fa, fb))
    rhs = Series(Parallel(a, b), Parallel(c, d)).h((fa, fb))
    assert set(lhs.points) == set(rhs.points)


def test_switch_limit_and_errors():
    a = Catalog(R, R, [(5.0, 1.0, "cheap"), (9.0, 4.0, "big")], name="a")
    b = Catalog(R, R, [(9.0, 2.0, "mid")], name="b")
    sw = Switch({"A": a, "B": b}, name="sw")
    assert sw.h(("A", 6.0)).points == (4.0,) and leaves(sw.h(("B", 6.0)).impls[0]) == {"sw": "B", "b": "mid"}
    assert set(sw.h_dual(2.0).points) == {("A", 5.0), ("B", 9.0)}
    lim = Limit(R2, (3.0, 3.0))
    assert lim.h((1.0, 3.0)).points == ((1.0, 3.0),) and lim.h((1.0, 3.5)).empty
    assert lim.h_dual((5.0, 1.0)).points == ((3.0, 1.0),)
    with pytest.raises(ValueError):
        Series(a, Catalog(R2, R, [], name="x"))
    with pytest.raises(ValueError):
        Loop(a)
    with pytest.raises(NotImplementedError):
        MonotoneMap(R2, R, lambda x: x[0] + x[1]).h_dual(3.0)  # every split of r: not finite


def test_battery_dual_is_the_max_capacity():
    dp = BatteryDP(CATALOG.batteries)
    (cap,), (impl,) = dp.h_dual((100.0, 1.0)).points, dp.h_dual((100.0, 1.0)).impls
    expected = max(min(100.0 * b.alpha_wh_per_usd, 1.0 * b.rho_wh_per_kg) for b in CATALOG.batteries)
    assert cap == expected
    # the reported technology carries that capacity within both budgets
    tech = next(b for b in CATALOG.batteries if b.technology == impl.value)
    assert cap / tech.alpha_wh_per_usd <= 100.0 + 1e-9 and cap / tech.rho_wh_per_kg <= 1.0 + 1e-12
