"""The front explorer page and the decision-support picks on Front.

Picks are checked on hand-made fronts (known answers) and against brute force / the report's own
picks on random fronts; the page is checked in a real headless chromium (see the browser section).
"""
from __future__ import annotations

import numpy as np
import pytest

from milpdesign.front import Front, FrontPoint, TypeDesign
from milpdesign.objectives import OBJECTIVES, nondominated_mask
from milpdesign.report.study_report import notable_points


def _point(cost, energy, time, planner="AGD", n_ground=1):
    types = {"aerial_m": TypeDesign(0), "aerial_l": TypeDesign(0),
             "ground": TypeDesign(n_ground, "V1", "LiPo", energy / max(n_ground, 1))}
    return FrontPoint(float(cost), float(energy), float(time), planner, types)


def _front(rows):
    return Front(OBJECTIVES, [_point(*r) for r in rows])


# cost, energy, time: a convex time-cost trade-off whose knee is (1, ., 3)
HAND = [(0, 50, 10), (1, 60, 3), (4, 40, 2), (10, 90, 0), (2, 30, 3.5)]


def _random_front(seed, n=40):
    rng = np.random.default_rng(seed)
    values = rng.uniform(0, 100, size=(n, 3))
    values = values[nondominated_mask(values)]
    return Front(OBJECTIVES, [_point(c, e, t, planner=("AGD", "DARP", "MRTA")[i % 3])
                              for i, (c, e, t) in enumerate(values)])


def test_knee_of_a_hand_made_front():
    front = _front(HAND)
    # z = (cost/10, time/10): 1 - z sums are 0, 0.6, 0.4, 0, 0.45 -> (1, 60, 3)
    assert front.knee().objectives() == (1, 60, 3)
    # in (cost, energy, time), z sums over cost/10, (e-30)/60, time/10: (2, 30, 3.5) scores 1 - 0.55 = 0.45 best
    assert front.knee(("cost_usd", "energy_wh", "time_s")).objectives() == (2, 30, 3.5)


@pytest.mark.parametrize("seed", range(6))
def test_knee_matches_the_report_pick(seed):
    front = _random_front(seed)
    assert front.knee() is notable_points(front)["knee"]


def test_budget_picks_on_a_hand_made_front():
    front = _front(HAND)
    assert front.cheapest().objectives() == (0, 50, 10)
    assert front.cheapest(max_time_s=3).objectives() == (1, 60, 3)
    assert front.cheapest(max_time_s=3, max_energy_wh=50).objectives() == (4, 40, 2)
    assert front.fastest(max_cost_usd=5).objectives() == (4, 40, 2)
    assert front.lowest_energy(max_time_s=2.5).objectives() == (4, 40, 2)
    assert front.cheapest(max_time_s=-1) is None
    assert {k: p.objectives() for k, p in front.extremes().items()} == {
        "cost_usd": (0, 50, 10), "energy_wh": (2, 30, 3.5), "time_s": (10, 90, 0)}
    sub = front.filter(max_cost_usd=4, max_time_s=None)
    assert isinstance(sub, Front) and [p.cost_usd for p in sub.points] == [0, 1, 2, 4]
    with pytest.raises(ValueError, match="max_speed"):
        front.filter(max_speed=3)


@pytest.mark.parametrize("seed", range(6))
def test_budget_picks_match_brute_force(seed):
    front = _random_front(seed)
    rng = np.random.default_rng(100 + seed)
    for _ in range(20):
        budgets = dict(zip(("max_cost_usd", "max_energy_wh", "max_time_s"), rng.uniform(10, 100, 3)))
        inside = [p for p in front.points if p.cost_usd <= budgets["max_cost_usd"]
                  and p.energy_wh <= budgets["max_energy_wh"] and p.time_s <= budgets["max_time_s"]]
        assert front.filter(**budgets).points == sorted(inside, key=lambda p: p.objectives())
        for name, objective in (("cheapest", "cost_usd"), ("fastest", "time_s"), ("lowest_energy", "energy_wh")):
            got = getattr(front, name)(**budgets)
            if not inside:
                assert got is None
            else:
                assert getattr(got, objective) == min(getattr(p, objective) for p in inside)
