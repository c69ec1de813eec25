"""The robot resource model (paper Section 6, "Robot Design").

A robot of type t with actuation variant v, the sensing module of t and a battery of technology
b holding C Wh has

    cost_usd = actuation.cost_usd + sensing.cost_usd + C / alpha_b
    mass_kg  = actuation.mass_kg  + sensing.mass_kg  + C / rho_b      (feasible iff <= m_max(t, v))
    power_w  = P_idle + P_req + c_vel v^2 + c_acc |a|                  (integrated by the executor)

Given the energy E a robot must carry, the least-cost battery has C = E (cost grows with C) and the
technology of least cost among the mass-feasible ones. Ties are broken by lower mass, then by
catalog order; every solver uses this same rule, so equal fronts have equal designs.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from milpdesign.model.catalog import Catalog

if TYPE_CHECKING:  # side_constraints imports this module where it sizes batteries
    from milpdesign.model.side_constraints import SideConstraints

# Relative slack on the mass limit: a battery that fills m_max exactly stays feasible despite
# rounding in C / rho.
MASS_TOLERANCE = 1e-9


@dataclass(frozen=True)
class RobotDesign:
    """One concrete robot: modules, battery and what it costs and weighs."""

    robot_type: str
    variant: str
    battery: str
    capacity_wh: float
    actuation_cost_usd: float
    sensing_cost_usd: float
    battery_cost_usd: float
    actuation_mass_kg: float
    sensing_mass_kg: float
    battery_mass_kg: float
    m_max_kg: float

    @property
    def cost_usd(self) -> float:
        return self.actuation_cost_usd + self.sensing_cost_usd + self.battery_cost_usd

    @property
    def mass_kg(self) -> float:
        return self.actuation_mass_kg + self.sensing_mass_kg + self.battery_mass_kg


class InfeasibleRobot(ValueError):
    """No battery technology can hold the required energy within the mass limit."""


def battery_mass_budget_kg(catalog: Catalog, robot_type: str, variant: str) -> float:
    """Mass left for the battery once actuation and sensing modules are mounted."""
    return _mass_left_kg(catalog.actuation_module(robot_type, variant), catalog.sensing_module(robot_type))


def _mass_left_kg(a, s) -> float:
    return a.m_max_kg - a.mass_kg - s.mass_kg


def design_robot(catalog: Catalog, robot_type: str, variant: str, energy_wh: float,
                 battery: str | None = None, side: SideConstraints | None = None) -> RobotDesign:
    """The robot of (type, variant) carrying ``energy_wh`` at least cost.

    With ``battery`` given, that technology is used (still sized C = E and mass-checked). With
    ``side`` (model.side_constraints.SideConstraints) only technologies its per-battery limits
    allow are considered. Raises :class:`InfeasibleRobot` when no (or the given) technology fits.
    """
    if energy_wh < 0:
        raise ValueError(f"energy_wh must be >= 0, got {energy_wh}")
    a = catalog.actuation_module(robot_type, variant)
    s = catalog.sensing_module(robot_type)
    budget_kg = _mass_left_kg(a, s)  # the modules looked up once: the dual query sizes ~10^4 robots per report
    best = None
    for order, tech in enumerate(catalog.batteries):
        if battery is not None and tech.technology != battery:
            continue
        if side is not None and not side.battery_allows(tech, energy_wh):
            continue
        mass_kg = energy_wh / tech.rho_wh_per_kg
        if mass_kg > budget_kg + MASS_TOLERANCE * a.m_max_kg:
            continue
        key = (energy_wh / tech.alpha_wh_per_usd, mass_kg, order)
        if best is None or key < best[0]:
            best = (key, tech)
    if best is None:
        which = f"a {battery} battery" if battery else "every battery technology"
        if side is not None and side.limits_batteries:
            raise InfeasibleRobot(f"infeasible: {robot_type} {variant} carrying {energy_wh:.1f} Wh: no battery "
                                  f"meets both m_max = {a.m_max_kg:g} kg and the per-battery limits")
        lightest = max(t.rho_wh_per_kg for t in catalog.batteries if battery in (None, t.technology))
        raise InfeasibleRobot(
            f"infeasible: {robot_type} {variant} carrying {energy_wh:.1f} Wh with {which} weighs at least "
            f"{a.mass_kg + s.mass_kg + energy_wh / lightest:.2f} kg, which exceeds m_max = {a.m_max_kg:g} kg")
    (battery_cost_usd, battery_mass_kg, _), tech = best
    return RobotDesign(robot_type=robot_type, variant=variant, battery=tech.technology, capacity_wh=energy_wh,
                       actuation_cost_usd=a.cost_usd, sensing_cost_usd=s.cost_usd,
                       battery_cost_usd=battery_cost_usd, actuation_mass_kg=a.mass_kg,
                       sensing_mass_kg=s.mass_kg, battery_mass_kg=battery_mass_kg, m_max_kg=a.m_max_kg)
