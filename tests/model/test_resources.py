"""The resource model: cost, mass and the least-cost mass-feasible battery."""
from __future__ import annotations

import itertools

import pytest

from milpdesign.model.catalog import load_catalog
from milpdesign.model.resources import InfeasibleRobot, battery_mass_budget_kg, design_robot

CATALOG = load_catalog()


def test_cost_and_mass_formulas():
    r = design_robot(CATALOG, "ground", "V1", 1000.0)
    # Cheapest per Wh is NiH2 (10.5 Wh/USD); 1000 Wh weighs 22.2 kg, well under the 87.5 kg budget.
    assert r.battery == "NiH2"
    assert r.capacity_wh == 1000.0
    assert r.cost_usd == pytest.approx(1500 + 150 + 1000 / 10.5)
    assert r.mass_kg == pytest.approx(10 + 2.5 + 1000 / 45)


def test_cheapest_technology_too_heavy_so_a_dearer_one_wins():
    # aerial_m V1 leaves 5 - 1 - 0.4 = 3.6 kg for the battery. 300 Wh of NiH2 weighs 6.7 kg (too heavy),
    # NiMH (3.41 Wh/USD, 100 Wh/kg) weighs 3.0 kg and is the cheapest that fits.
    assert battery_mass_budget_kg(CATALOG, "aerial_m", "V1") == pytest.approx(3.6)
    r = design_robot(CATALOG, "aerial_m", "V1", 300.0)
    assert r.battery == "NiMH"
    assert r.cost_usd == pytest.approx(600 + 300 / 3.41)
    # 500 Wh: NiMH would weigh 5 kg; LCO (2.84 Wh/USD, 195 Wh/kg) at 2.56 kg wins over LiPo (2.5 Wh/USD).
    assert design_robot(CATALOG, "aerial_m", "V1", 500.0).battery == "LCO"


def test_equal_cost_tie_goes_to_the_lighter_technology():
    # LCO and LMO share alpha = 2.84 Wh/USD; LCO is lighter (195 vs 150 Wh/kg).
    r = design_robot(CATALOG, "aerial_m", "V1", 500.0, battery=None)
    assert r.battery == "LCO"


def test_infeasible_when_no_battery_fits():
    # The lightest battery (LiPo, 250 Wh/kg) allows 3.6 kg * 250 = 900 Wh on aerial_m V1.
    design_robot(CATALOG, "aerial_m", "V1", 900.0)
    with pytest.raises(InfeasibleRobot, match="exceeds m_max = 5 kg"):
        design_robot(CATALOG, "aerial_m", "V1", 901.0)


def test_cost_is_monotone_in_energy():
    costs = [design_robot(CATALOG, "aerial_l", "V2", e).cost_usd for e in range(0, 1376, 25)]
    assert all(b >= a for a, b in itertools.pairwise(costs))


def test_zero_energy_robot_costs_its_modules():
    r = design_robot(CATALOG, "aerial_l", "V1", 0.0)
    assert r.cost_usd == 4200.0 and r.battery_cost_usd == 0.0
