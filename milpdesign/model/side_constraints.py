"""Side constraints a designer adds to the co-design problem: procurement, logistics, maintenance.

The study file's ``[constraints]`` table (the same names are keyword arguments of the API's
``solve(study, constraints=...)``)::

    [constraints]
    same_battery_technology = true                                   # one chemistry for the whole fleet
    max_battery_wh = { LiPo = 100, LCO = 100, LMO = 100, LFP = 100 } # per battery, by technology
    max_battery_kg = 5.0                                             # per battery
    max_fleet_mass_kg = 40                                           # all robots with batteries
    max_total_battery_wh = 2000                                      # on site
    max_robot_types = 2                                              # distinct types in the fleet
    min_robots = { ground = 1 }                                      # by type, kind or "type variant"
    stock = { "aerial_m V2" = 2 }                                    # robots of a type and variant
    linear = [{ counts = { aerial_m = 1, ground = -2 }, max = 0 }]   # sum coefficient * count in [min, max]

A count term (the keys of ``min_robots``, ``stock`` and ``linear.counts``) names a robot type
(``ground``), a kind (``aerial``: every type of that kind; a type of the same name wins) or a type
and actuation variant (``"aerial_m V2"``); its value on a design is the number of such robots.

Which model is exact for which constraint (solvers.epsilon_sweep takes the path):

    row-separable   max_battery_wh, max_battery_kg       restrict the technologies a robot may carry,
                                                         given the energy E it needs (C = E stays optimal):
                                                         folded into each row's closed-form battery
                    max_total_battery_wh                 sum n_t C_t = the row's energy_wh (C = E): a row filter
                    max_robot_types, min_robots, stock,  functions of the row's counts and variants:
                    linear                               row filters
    coupled         same_battery_technology              the least-cost battery of one type depends on the
                    max_fleet_mass_kg                    others' (one chemistry, one mass budget): no
                                                         per-type closed form; the structured model
                                                         (solvers.pyomo_model) carries them

Within one design-table row only the cost depends on the battery choice (energy is sum n_t E_t
with C_t = E_t, time is the row's), so the exact design of a row under any of these constraints
is the least-cost feasible assignment of technologies (``least_cost_batteries``: B^K
assignments for K present types, ties by fleet mass then catalog order). That is the brute
force the structured model is cross-checked against, and how a solver's chosen row is turned
into its exact design.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from milpdesign.model.catalog import BatteryTech, Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.validation import Range, Table

if TYPE_CHECKING:
    import pandas as pd

    from milpdesign.model.problem import DesignProblem  # problem.py imports this module

# Relative slack on the fleet mass limit (as resources.MASS_TOLERANCE on a robot's): a fleet
# that fills it exactly stays feasible despite rounding in C / rho.
FLEET_MASS_TOLERANCE = 1e-9

RANGES = {
    "max_battery_wh": Range(0, 1e6, "Wh", low_open=True),
    "max_battery_kg": Range(0, 1e4, "kg", low_open=True),
    "max_fleet_mass_kg": Range(0, 1e7, "kg", low_open=True),
    "max_total_battery_wh": Range(0, 1e9, "Wh", low_open=True),
    "max_robot_types": Range(1, 1000, integer=True),
    "min_robots": Range(0, 1000, integer=True),
    "stock": Range(0, 1000, integer=True),
    "coefficient": Range(-1000, 1000),
    "bound": Range(-1e6, 1e6),
}
COUPLED = ("same_battery_technology", "max_fleet_mass_kg")
ROW_SEPARABLE = ("max_battery_wh", "max_battery_kg", "max_total_battery_wh", "max_robot_types", "min_robots",
                 "stock", "linear")


@dataclass(frozen=True)
class LinearCounts:
    """min <= sum_term coefficient * count(term) <= max (either bound may be None)."""

    counts: tuple[tuple[str, float], ...]
    min: float | None = None
    max: float | None = None

    def __str__(self) -> str:
        terms = " + ".join(f"{c:g} {term}" for term, c in self.counts).replace("+ -", "- ")
        lo = "" if self.min is None else f"{self.min:g} <= "
        hi = "" if self.max is None else f" <= {self.max:g}"
        return f"{lo}{terms}{hi}"


@dataclass(frozen=True)
class SideConstraints:
    """The ``[constraints]`` of a study (module docstring); empty fields are unconstrained."""

    same_battery_technology: bool = False
    max_battery_wh: dict = field(default_factory=dict)  # technology -> Wh per battery
    max_battery_kg: float | None = None
    max_fleet_mass_kg: float | None = None
    max_total_battery_wh: float | None = None
    max_robot_types: int | None = None
    min_robots: dict = field(default_factory=dict)  # count term -> least robots
    stock: dict = field(default_factory=dict)  # count term ("type variant") -> most robots
    linear: tuple[LinearCounts, ...] = ()

    # -- what is set ---------------------------------------------------------------------------
    def names(self) -> list[str]:
        """The constraints that are set, in the order of the fields."""
        return [f.name for f in fields(self) if getattr(self, f.name) not in (False, None, {}, ())]

    def __bool__(self) -> bool:
        return bool(self.names())

    @property
    def coupled(self) -> list[str]:
        """Set constraints no per-row closed form can carry (module docstring)."""
        return [n for n in self.names() if n in COUPLED]

    @property
    def limits_batteries(self) -> bool:
        return bool(self.max_battery_wh) or self.max_battery_kg is not None

    def only(self, name: str) -> SideConstraints:
        """These constraints with only ``name`` kept (what one constraint costs, in the report)."""
        return replace(SideConstraints(), **{name: getattr(self, name)})

    def describe(self) -> list[str]:
        """One line per set constraint, as it would be written in the study file."""
        out = []
        for name in self.names():
            value = getattr(self, name)
            if isinstance(value, bool):
                text = "true"
            elif isinstance(value, dict):
                text = "{ " + ", ".join(f"{_key(k)} = {v:g}" for k, v in value.items()) + " }"
            elif isinstance(value, tuple):
                text = "; ".join(str(x) for x in value)
            else:
                text = f"{value:g}"
            out.append(f"{name} = {text}")
        return out

    # -- validation against a catalog ------------------------------------------------------------
    def check(self, catalog: Catalog, path: Path | str = "constraints", key: str | None = "constraints") -> None:
        """Refuse technologies, types, kinds or variants ``catalog`` lacks (InputError naming them)."""
        techs = [b.technology for b in catalog.batteries]
        for tech in self.max_battery_wh:
            if tech not in techs:
                raise InputError(path, f"{tech!r} is not a battery technology of the catalog {catalog.source} "
                                 f"(it has {', '.join(techs)})", key=_sub(key, "max_battery_wh"), field=tech)
        for where, terms in [("min_robots", self.min_robots), ("stock", self.stock),
                             *((f"linear[{i}].counts", dict(c.counts)) for i, c in enumerate(self.linear))]:
            for term in terms:
                problem = term_problem(catalog, term)
                if problem:
                    raise InputError(path, problem, key=_sub(key, where), field=term)

    # -- row-separable parts -----------------------------------------------------------------------
    def battery_allows(self, tech: BatteryTech, energy_wh: float | np.ndarray) -> bool | np.ndarray:
        """Whether a ``tech`` battery holding ``energy_wh`` (float or array) meets the per-battery limits."""
        ok = np.ones(np.shape(energy_wh), dtype=bool)
        if tech.technology in self.max_battery_wh:
            ok &= np.asarray(energy_wh) <= self.max_battery_wh[tech.technology]
        if self.max_battery_kg is not None:
            ok &= np.asarray(energy_wh) / tech.rho_wh_per_kg <= self.max_battery_kg
        return ok if np.ndim(energy_wh) else bool(ok)

    def count_limits(self) -> list[tuple[str, LinearCounts]]:
        """min_robots, stock and linear as (name, LinearCounts), for filters and the structured model."""
        out = [(f"min_robots.{t}", LinearCounts(((t, 1.0),), min=float(n))) for t, n in self.min_robots.items()]
        out += [(f"stock.{t}", LinearCounts(((t, 1.0),), max=float(n))) for t, n in self.stock.items()]
        return out + [(f"linear[{i}]", c) for i, c in enumerate(self.linear)]

    def row_exclusions(self, table: pd.DataFrame, catalog: Catalog,
                       robot_types: Sequence[str]) -> dict[str, np.ndarray]:
        """Per row-separable count constraint, the mask of design-table rows it excludes
        (max_robot_types, min_robots.<t>, stock.<t>, linear[i], max_total_battery_wh). O(R * types)."""
        counts = {t: np.asarray(table[f"n_{t}"], dtype=float) for t in robot_types}
        out: dict[str, np.ndarray] = {}
        if self.max_robot_types is not None:
            present = sum(((n > 0).astype(int) for n in counts.values()), np.zeros(len(table), dtype=int))
            out["max_robot_types"] = present > self.max_robot_types
        for name, limit in self.count_limits():
            value = sum(c * term_counts(catalog, term, table, robot_types) for term, c in limit.counts)
            bad = np.zeros(len(table), dtype=bool)
            if limit.min is not None:
                bad |= value < limit.min
            if limit.max is not None:
                bad |= value > limit.max
            out[name] = bad
        if self.max_total_battery_wh is not None:
            energy = sum((np.where(counts[t] > 0, counts[t] * np.asarray(table[f"energy_wh_{t}"], dtype=float), 0.0)
                          for t in robot_types), np.zeros(len(table)))
            out["max_total_battery_wh"] = ~(energy <= self.max_total_battery_wh)
        return out


def _key(k: str) -> str:
    return k if k.replace("_", "").isalnum() else f'"{k}"'


def _sub(key: str | None, field: str) -> str:
    return f"{key}.{field}" if key else field


def term_problem(catalog: Catalog, term: str) -> str | None:
    """Why ``term`` names no robots of ``catalog`` (None when it is a type, kind or "type variant")."""
    kinds = sorted({a.kind for a in catalog.actuation})
    parts = term.split()
    if len(parts) == 1 and (term in catalog.robot_types or term in kinds):
        return None
    if len(parts) == 2 and parts[0] in catalog.robot_types:
        if parts[1] in catalog.variants(parts[0]):
            return None
        return (f"{parts[0]} has no actuation variant {parts[1]!r} in the catalog {catalog.source} "
                f"(it has {', '.join(catalog.variants(parts[0]))})")
    return (f"{term!r} is not a robot type, kind or 'type variant' of the catalog {catalog.source} (types: "
            f"{', '.join(catalog.robot_types)}; kinds: {', '.join(kinds)})")


def term_members(catalog: Catalog, term: str, robot_types: Collection[str]) -> list[tuple[str, str | None]]:
    """The (type, variant or None for any) pairs a count term covers among ``robot_types``."""
    parts = term.split()
    if len(parts) == 2:
        return [(parts[0], parts[1])] if parts[0] in robot_types else []
    if term in catalog.robot_types:
        return [(term, None)] if term in robot_types else []
    return [(t, None) for t in robot_types if catalog.actuation_module(t, catalog.variants(t)[0]).kind == term]


def term_counts(catalog: Catalog, term: str, table: pd.DataFrame, robot_types: Collection[str]) -> np.ndarray:
    """Robots ``term`` covers in every row of a design table."""
    out = np.zeros(len(table))
    for t, variant in term_members(catalog, term, robot_types):
        n = np.asarray(table[f"n_{t}"], dtype=float)
        if variant is not None:
            n = np.where(table[f"actuation_{t}"].astype(str).to_numpy() == variant, n, 0.0)
        out = out + n
    return out


# -- the exact design of one row under every constraint (brute force over technologies) ---------
@dataclass(frozen=True)
class RowBatteries:
    """The least-cost battery assignment of one row: technology per present type, cost, fleet mass."""

    batteries: dict  # type -> technology
    cost_usd: float
    mass_kg: float


def least_cost_batteries(catalog: Catalog, side: SideConstraints,
                         robots: Sequence[tuple[str, int, str, float]]) -> RowBatteries | None:
    """The least-cost technologies for ``robots`` ((type, count, variant, energy_wh) per present
    type, C = E) under the robot mass limits and every side constraint on batteries; None if none fits.

    Enumerates every assignment (B^K for K present types), so it is the reference the structured
    model is checked against. Costs sum as front.evaluate_design does; ties go to the lighter
    fleet, then to catalog order of the technologies type by type.
    """
    from milpdesign.model.resources import MASS_TOLERANCE, battery_mass_budget_kg

    options = []  # per robot group: [(order, tech, unit cost, unit mass)]
    for t, _, v, e in robots:
        a, s = catalog.actuation_module(t, v), catalog.sensing_module(t)
        limit_kg = battery_mass_budget_kg(catalog, t, v) + MASS_TOLERANCE * a.m_max_kg
        group = [(i, b.technology, (a.cost_usd + s.cost_usd) + e / b.alpha_wh_per_usd,
                  a.mass_kg + s.mass_kg + e / b.rho_wh_per_kg)
                 for i, b in enumerate(catalog.batteries)
                 if e / b.rho_wh_per_kg <= limit_kg and side.battery_allows(b, e)]
        if not group:
            return None
        options.append(group)
    best = None
    mass_limit = math.inf if side.max_fleet_mass_kg is None else side.max_fleet_mass_kg * (1 + FLEET_MASS_TOLERANCE)
    for choice in itertools.product(*options):
        if side.same_battery_technology and len({c[1] for c in choice}) > 1:
            continue
        cost = mass = 0.0
        for (_, n, _, _), (_, _, unit_cost, unit_mass) in zip(robots, choice):
            cost += n * unit_cost
            mass += n * unit_mass
        if mass > mass_limit:
            continue
        key = (cost, mass, tuple(c[0] for c in choice))
        if best is None or key < best[0]:
            best = (key, choice)
    if best is None:
        return None
    (cost, mass, _), choice = best
    return RowBatteries({r[0]: c[1] for r, c in zip(robots, choice)}, cost, mass)


# -- parsing --------------------------------------------------------------------------------------
def parse_side_constraints(t: Table) -> SideConstraints:
    """The ``[constraints]`` table (validated: InputError naming file, key and field)."""
    t.check_keys({f.name for f in fields(SideConstraints)})
    kw: dict[str, Any] = {}  # SideConstraints' keyword arguments, each of its field's type
    if "same_battery_technology" in t:
        kw["same_battery_technology"] = t.boolean("same_battery_technology")
    for name in ("max_battery_kg", "max_fleet_mass_kg", "max_total_battery_wh", "max_robot_types"):
        if name in t:
            kw[name] = t.number(name, RANGES[name])
    for name in ("max_battery_wh", "min_robots", "stock"):
        if name in t:
            table = t.table(name)
            kw[name] = {k: table.number(k, RANGES[name]) for k in table.data}
    if "stock" in kw:
        table = t.table("stock")
        for term in kw["stock"]:
            if len(term.split()) != 2:
                table.fail(term, f"a stock limit names a type and an actuation variant, e.g. \"aerial_m V2\", "
                           f"got {term!r}")
    linear = []
    for c in t.tables("linear"):
        c.check_keys({"counts", "min", "max"})
        counts = c.table("counts")
        if not counts.data:
            c.fail("counts", "empty: give at least one count term, e.g. counts = { ground = 1 }")
        lo, hi = c.number("min", RANGES["bound"], None), c.number("max", RANGES["bound"], None)
        if lo is None and hi is None:
            c.fail("max", "give max and/or min")
        if lo is not None and hi is not None and lo > hi:
            c.fail("min", f"min = {lo:g} exceeds max = {hi:g}")
        linear.append(LinearCounts(tuple((k, counts.number(k, RANGES["coefficient"])) for k in counts.data), lo, hi))
    if linear:
        kw["linear"] = tuple(linear)
    return SideConstraints(**kw)


def side_constraints_from(value: SideConstraints | dict | None) -> SideConstraints:
    """``SideConstraints`` from an API argument: one already, None, or a dict in the study file's
    form (``{"same_battery_technology": True, "max_battery_wh": {"LiPo": 100}}``)."""
    if value is None:
        return SideConstraints()
    if isinstance(value, SideConstraints):
        return value
    if not isinstance(value, dict):
        raise InputError("constraints", f"must be a dict of [constraints] keys or SideConstraints, got "
                         f"{type(value).__name__}")
    return parse_side_constraints(Table("constraints", None, value))


# -- why no design meets the side constraints -------------------------------------------------------
def row_robots(record: Mapping[str, Any] | pd.Series, robot_types: Iterable[str]) -> list[tuple[str, int, str, float]]:
    """(type, count, variant, energy_wh) of every present type of a design-table record."""
    return [(t, int(record[f"n_{t}"]), str(record[f"actuation_{t}"]), float(record[f"energy_wh_{t}"]))
            for t in robot_types if int(record[f"n_{t}"]) > 0]


def explain_side_infeasibility(problem: DesignProblem, admissible: list[dict]) -> str | None:
    """Which side constraint excludes every ``admissible`` record (simulated, within the fleet
    limits) and by how much, on one line; None when they admit some design together. Each
    constraint is tried alone first (the closest design and its shortfall are named), then all
    together. O(admissible * B^K)."""
    import pandas as pd

    side, catalog, types = problem.constraints.side, problem.catalog, problem.robot_types
    frame = pd.DataFrame(admissible)
    n = len(frame)
    counts = {t: frame[f"n_{t}"].astype(float).to_numpy() for t in types}
    for name, excluded in side.row_exclusions(frame, catalog, types).items():
        if not excluded.all():
            continue
        if name == "max_robot_types":
            assert side.max_robot_types is not None  # only set constraints exclude rows
            fewest = int(sum(((counts[t] > 0).astype(int) for t in types), np.zeros(n, dtype=int)).min())
            return (f"constraint max_robot_types = {side.max_robot_types} excludes every design: each of the "
                    f"{n} admissible fleets has at least {fewest} robot types ({fewest - side.max_robot_types} over)")
        if name == "max_total_battery_wh":
            assert side.max_total_battery_wh is not None  # only set constraints exclude rows
            energy = sum((counts[t] * frame[f"energy_wh_{t}"].astype(float).to_numpy() for t in types), np.zeros(n))
            least = float(energy.min())
            return (f"constraint max_total_battery_wh = {side.max_total_battery_wh:g} excludes every design: the "
                    f"least battery energy any admissible fleet needs is {least:.6g} Wh "
                    f"({least - side.max_total_battery_wh:.6g} Wh over)")
        limit = dict(side.count_limits())[name]
        value = sum((c * term_counts(catalog, term, frame, types) for term, c in limit.counts), np.zeros(n))
        if limit.min is not None and value.max() < limit.min:
            return (f"constraint {name} ({limit}) excludes every design: the admissible fleets reach at most "
                    f"{value.max():g} ({limit.min - value.max():g} short)")
        assert limit.max is not None  # every row is excluded: by the min, else by the max
        return (f"constraint {name} ({limit}) excludes every design: the admissible fleets have at least "
                f"{value.min():g} ({value.min() - limit.max:g} over)")
    robots = [row_robots(r, types) for r in admissible]
    for name in ("max_battery_wh", "max_battery_kg", "same_battery_technology", "max_fleet_mass_kg"):
        if name not in side.names():
            continue
        alone = side.only(name)
        if any(least_cost_batteries(catalog, alone, r) is not None for r in robots):
            continue
        return f"constraint {name_value(side, name)} excludes every design: {_shortfall(catalog, side, name, robots)}"
    if not any(least_cost_batteries(catalog, side, r) is not None
               for r, e in zip(robots, _count_admitted(side, frame, catalog, types)) if e):
        return (f"the side constraints {', '.join(side.names())} together exclude every design (each alone "
                f"admits some)")
    return None


def name_value(side: SideConstraints, name: str) -> str:
    return next(line for line in side.describe() if line.startswith(f"{name} = "))


def _count_admitted(side, frame, catalog, types) -> np.ndarray:
    ok = np.ones(len(frame), dtype=bool)
    for excluded in side.row_exclusions(frame, catalog, types).values():
        ok &= ~excluded
    return ok


def _shortfall(catalog: Catalog, side: SideConstraints, name: str, robots: list) -> str:
    """The design closest to meeting constraint ``name`` alone, and by how much it misses."""
    from milpdesign.model.resources import MASS_TOLERANCE, battery_mass_budget_kg

    def fits(t, v, e, b):  # the robot's own mass limit
        a = catalog.actuation_module(t, v)
        return e / b.rho_wh_per_kg <= battery_mass_budget_kg(catalog, t, v) + MASS_TOLERANCE * a.m_max_kg

    if name == "max_fleet_mass_kg":
        masses = []
        for r in robots:
            total = 0.0
            for t, n, v, e in r:
                a, s = catalog.actuation_module(t, v), catalog.sensing_module(t)
                light = [e / b.rho_wh_per_kg for b in catalog.batteries if fits(t, v, e, b)]
                total += n * (a.mass_kg + s.mass_kg + min(light, default=math.inf))
            masses.append(total)
        least = min(masses)
        assert side.max_fleet_mass_kg is not None  # name is a set constraint
        return (f"the lightest admissible fleet weighs {least:.6g} kg with batteries "
                f"({least - side.max_fleet_mass_kg:.6g} kg over)")
    if name == "same_battery_technology":
        return "no admissible fleet has a battery technology that fits every one of its robots"
    # a per-battery limit: the smallest excess over the limits among the fleets' worst robots
    best = None
    for r in robots:
        worst = None
        for t, _, v, e in r:
            excess = []
            for b in catalog.batteries:
                if not fits(t, v, e, b):
                    continue
                if name == "max_battery_wh":
                    cap = side.max_battery_wh.get(b.technology, math.inf)
                    excess.append((e - cap, f"{t} needs {e:.6g} Wh per battery, {b.technology} allows {cap:g} Wh"))
                else:
                    mass = e / b.rho_wh_per_kg
                    excess.append((mass - side.max_battery_kg,
                                   f"{t}'s lightest fitting battery ({b.technology}) weighs {mass:.6g} kg"))
            pick = min(excess, default=(math.inf, f"{t} fits no battery"))
            if worst is None or pick[0] > worst[0]:
                worst = pick
        if worst is not None and (best is None or worst[0] < best[0]):
            best = worst
    assert best is not None  # robots is not empty: the admissible records it excludes
    unit = "Wh" if name == "max_battery_wh" else "kg"
    return f"the closest fleet: {best[1]} ({best[0]:.6g} {unit} over)"
