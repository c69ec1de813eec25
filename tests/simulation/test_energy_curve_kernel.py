"""simulation.run.simplify_energy_curve (the compiled dyadic refinement) against its reference
(tests/references/energy_curve.py): the same knots, bit for bit, on random curves with repeated
times, flat stretches, float32-rounded values and both tolerances the store uses."""
from __future__ import annotations

import numpy as np
import pytest

from simulation.run import ENERGY_ATOL_WH, ENERGY_RTOL, simplify_energy_curve
from simulation.store.codec import COVERAGE_ONLY_ENERGY_RTOL
from tests.references import energy_curve as reference


def _curve(rng, n):
    dt_s = rng.exponential(1.0, n)
    dt_s[rng.random(n) < 0.15] = 0.0  # repeated times: numpy.interp's tie rules matter
    t_s = np.concatenate([[0.0], np.cumsum(dt_s[1:])])
    power_w = rng.choice([0.0, 1.0, 50.0]) + rng.exponential(20.0, n) * (rng.random(n) < 0.3)
    return t_s, np.cumsum(power_w * np.concatenate([[0.0], np.diff(t_s)])) / 3600.0


@pytest.mark.parametrize("seed", range(4))
def test_knots_are_the_array_versions(seed):
    rng = np.random.default_rng(seed)
    for case in range(150):
        t_s, e_wh = _curve(rng, int(rng.integers(1, 2500)))
        if case % 3 == 0:  # the store re-simplifies float32 curves
            t_s, e_wh = t_s.astype(np.float32).astype(float), e_wh.astype(np.float32).astype(float)
        for rtol in (ENERGY_RTOL, COVERAGE_ONLY_ENERGY_RTOL):
            want = reference.simplify_energy_curve(t_s, e_wh, rtol, ENERGY_ATOL_WH)
            got = simplify_energy_curve(t_s, e_wh, rtol=rtol)
            assert all(np.array_equal(a, b) for a, b in zip(want, got)), (seed, case, rtol)


def test_knots_hold_the_bound_and_keep_the_ends():
    t_s = np.linspace(0.0, 1000.0, 5001)
    power_w = np.repeat(np.random.default_rng(9).uniform(10.0, 200.0, 50), 100)  # 50 flight phases
    e_wh = np.concatenate([[0.0], np.cumsum(power_w * np.diff(t_s))]) / 3600.0
    knots_t, knots_e = simplify_energy_curve(t_s, e_wh)
    assert (knots_t[0], knots_t[-1], knots_e[-1]) == (t_s[0], t_s[-1], e_wh[-1])
    assert len(knots_t) < len(t_s) / 5
    assert np.all(np.abs(np.interp(t_s, knots_t, knots_e) - e_wh) <= ENERGY_RTOL * np.abs(e_wh) + ENERGY_ATOL_WH)


def test_decreasing_times_are_refused():
    with pytest.raises(ValueError, match="non-decreasing"):
        simplify_energy_curve([0.0, 2.0, 1.0], [0.0, 1.0, 2.0])
