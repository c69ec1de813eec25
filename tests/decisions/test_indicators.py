"""Indicators: known values, the moocore cross-check, and dominance behaviour."""
from __future__ import annotations

import moocore
import numpy as np
import pytest

from milpdesign.decisions.indicators import gd_plus, hypervolume, igd_plus, indicator_table, normalise_jointly


def test_hypervolume_of_one_point_is_its_box():
    assert hypervolume(np.array([[0.5, 0.5, 0.5]])) == pytest.approx(0.125)
    # Two boxes overlapping in [0.5,1]^2 x [0.2,1]: 0.5*0.5*0.8 + 0.5*0.8*0.5 - 0.5*0.5*0.5 = 0.275
    assert hypervolume(np.array([[0.5, 0.5, 0.2], [0.5, 0.2, 0.5]])) == pytest.approx(0.275)


def test_plus_distances_are_zero_on_the_reference_and_for_dominating_sets():
    ref = np.array([[0.0, 1.0, 0.5], [1.0, 0.0, 0.5]])
    assert gd_plus(ref, ref) == 0.0 and igd_plus(ref, ref) == 0.0
    better = ref - 0.1
    assert gd_plus(better, ref) == 0.0  # nothing of `better` is worse than the reference
    assert igd_plus(ref + 0.1, ref) == pytest.approx(np.sqrt(3 * 0.01))


def test_igd_plus_matches_moocore():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, r = rng.random((7, 3)), rng.random((5, 3))
        assert igd_plus(a, r) == pytest.approx(float(moocore.igd_plus(a, ref=r)), rel=1e-12)


def test_joint_normalisation_and_table():
    fronts = {"co-design": np.array([[1.0, 10.0, 100.0], [2.0, 5.0, 50.0]]),
              "baseline": np.array([[3.0, 10.0, 100.0]])}
    normed = normalise_jointly(fronts)
    stacked = np.vstack(list(normed.values()))
    assert stacked.min(axis=0).tolist() == [0, 0, 0] and stacked.max(axis=0).tolist() == [1, 1, 1]
    rows = {r["front"]: r for r in indicator_table(fronts, "co-design")}
    assert rows["co-design"]["GD+"] == 0.0 and rows["co-design"]["IGD+"] == 0.0
    assert rows["baseline"]["HV"] <= rows["co-design"]["HV"]
    assert rows["baseline"]["IGD+"] > 0
