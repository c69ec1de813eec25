"""The paper's co-design graph for our fleet problem, solved with antichains (paper Sec. 5, Fig. 2).

Blocks (functionality -> resources), wired as in the paper with one Robot DP per type and a count
wire (Sec. 6 remark "Connection to the formal co-design model"):

    PEE           task -> (fleet, time_s, required energy per robot type)
                  The planner-executor-evaluator block, a catalog read from the design table:
                  one implementation per admissible row (planner + fleet). The planner is an
                  implementation choice, not a resource.
    Battery[t]    capacity c -> (cost_usd, mass_kg): the antichain over technologies of
                  (c / alpha_b, c / rho_b), exact for every real c (no capacity grid): C = c is
                  minimal because cost and mass grow with C.
    Robot[t, v]   capacity c -> cost_usd: actuation v + sensing + battery in parallel, summed,
                  then the mass constraint m <= m_max(v) as a resource budget.
    Slot[t]       (variant, count n, capacity c) -> (n * cost, n * c): a Switch over the variant
                  (the null robot when the type is absent) and the count wire scaling.
    Capacity[t]   (slot, required energy e) -> (cost, energy): the feedback loop
                  "battery capacity c >= required energy e", least fixed point by Kleene
                  iteration from c = 0. Here e does not depend on c (the power model has no mass
                  term), so the chain settles after 3 iterations (c = 0, c = e, confirm).
    Fleet composer  (fleet, e per type) -> (cost_usd, energy_wh): the slots in parallel, summed.
    Downstream    PEE resources -> the selected objectives, through the fleet composer, the
                  budgets (max_cost_usd, max_energy_wh, max_time_s as a Limit) and a projection.

FixFunMinRes(task) = Series(PEE, Downstream).h(task): Min over the admissible rows of the
downstream antichain. The fleet wire carries the fleet identity with the discrete order. The
paper orders fleets by injective domination; under that order a row would also be realisable by
larger fleets with extra idle robots, which cost strictly more for the same energy and time, so
the front does not change.

Tie rule: among designs with exactly the same objective vector, the Front keeps the one with the
smallest design-table position (iloc). Every Min keeps the first of exact duplicates and the PEE
lists rows in table order, so the union is Min-ed in iloc order. Rows are pruned inside the PEE
only by a row of the same fleet with <= time (when time is an objective) and <= energies; such a
row is strictly better in cost and energy, hence also in any objective set that holds cost_usd or
energy_wh (every set of 2 or 3 objectives does).

Float agreement: cost and energy are accumulated in the order of front.evaluate_design
((actuation + sensing) + battery per robot, count times that, types in problem order), so each
point's DP resources equal evaluate_design of its design bit for bit; solve_antichain re-checks
this for every point (PyMCDP's implementation-recovery bug) and returns the evaluated values.
"""
from __future__ import annotations

import math
import time

import numpy as np

from milpdesign.model.errors import NoDesignError
from milpdesign.model.front import Front, FrontPoint, TypeDesign, evaluate_design
from milpdesign.model.objectives import OBJECTIVES, check_objectives
from milpdesign.model.problem import DesignProblem, explain_infeasibility, row_admissible
from milpdesign.model.resources import MASS_TOLERANCE
from milpdesign.solvers.antichain.antichains import maximize, minimize
from milpdesign.solvers.antichain.dp import (
    DP,
    Catalog,
    Leaf,
    Limit,
    Loop,
    Memo,
    MonotoneMap,
    Parallel,
    Series,
    SolveStats,
    Switch,
    identity,
    leaves,
)
from milpdesign.solvers.antichain.posets import INF, Discrete, Naturals, Product, Reals

R = Reals()
N = Naturals()
UNIT = Discrete(("unit",))
TASK = Discrete(("task",))
ABSENT = ""  # the variant label of an absent type (the paper's null robot)


class BatteryDP(DP):
    """capacity_wh -> (cost_usd, mass_kg) over battery technologies, exactly for any capacity.

    h(c) = Min{(c / alpha_b, c / rho_b)}. For c > 0 the nondominated technologies do not depend
    on c (both coordinates scale with c), so they are found once by comparing (alpha, rho) and
    each query only scales and re-checks them: O(width). Ties keep catalog order, matching
    resources.design_robot (cost, then mass, then order). h_dual((cost, mass)) is the single
    maximal capacity max_b min(cost * alpha_b, mass * rho_b).

    Example: LiPo (250 Wh/kg, 2.5 Wh/USD) and NiH2 (45, 10.5) at c = 100 Wh give
    (40 USD, 0.4 kg) and (9.52 USD, 2.22 kg): both minimal.
    """

    def __init__(self, batteries, name: str = "battery"):
        self.F, self.R, self.name = R, Product(R, R), name
        self.techs = tuple(batteries)
        if not self.techs:
            raise ValueError("battery catalog is empty")
        kept = []
        for i, a in enumerate(self.techs):
            dominated = any(
                b.alpha_wh_per_usd >= a.alpha_wh_per_usd and b.rho_wh_per_kg >= a.rho_wh_per_kg
                and (j < i or b.alpha_wh_per_usd > a.alpha_wh_per_usd or b.rho_wh_per_kg > a.rho_wh_per_kg)
                for j, b in enumerate(self.techs) if j != i)
            if not dominated:
                kept.append(a)
        self.candidates = tuple(kept)

    def h(self, f, stats=None):
        if f < 0 or math.isnan(f):
            raise ValueError(f"capacity must be >= 0, got {f}")
        techs = self.techs[:1] if f == 0 else self.candidates
        points = [(f / b.alpha_wh_per_usd, f / b.rho_wh_per_kg) for b in techs]
        return self._out(stats, minimize(self.R, points, [Leaf(self.name, b.technology) for b in techs]))

    def h_dual(self, r, stats=None):
        cost_usd, mass_kg = r
        caps = [min(cost_usd * b.alpha_wh_per_usd, mass_kg * b.rho_wh_per_kg) for b in self.techs]
        return self._out(stats, maximize(self.F, caps, [Leaf(self.name, b.technology) for b in self.techs]))


def robot_dp(catalog, robot_type: str, variant: str) -> DP:
    """Robot[t, v]: capacity_wh -> cost_usd, the least cost over batteries under m <= m_max.

    Series(fork, Parallel(actuation, sensing, battery), sum, mass limit, keep cost). Infeasible
    (empty) when no technology carries c within the mass limit.
    """
    t = robot_type
    act = Catalog(Discrete(catalog.variants(t)), Product(R, R),
                  [(a.variant, (a.cost_usd, a.mass_kg), a.variant) for a in catalog.actuation if a.robot_type == t],
                  name=f"actuation[{t}]")
    s = catalog.sensing_module(t)
    sense = Catalog(UNIT, Product(R, R), [("unit", (s.cost_usd, s.mass_kg), s.module)], name=f"sensing[{t}]")
    battery = BatteryDP(catalog.batteries, name=f"battery[{t}]")
    modules = Parallel(act, sense, battery)
    fork = MonotoneMap(R, modules.F, lambda c: (variant, "unit", c))
    total = MonotoneMap(modules.R, Product(R, R),
                        lambda parts: ((parts[0][0] + parts[1][0]) + parts[2][0],
                                       (parts[0][1] + parts[1][1]) + parts[2][1]))
    m_max_kg = catalog.actuation_module(t, variant).m_max_kg
    mass_limit = Limit(Product(R, R), (INF, m_max_kg + MASS_TOLERANCE * m_max_kg), name=f"mass_limit[{t}]")
    keep_cost = MonotoneMap(Product(R, R), R, lambda cm: cm[0])
    chain = Series(Series(Series(Series(fork, modules), total), mass_limit), keep_cost, name=f"robot[{t},{variant}]")
    return Memo(chain)


def slot_dp(catalog, robot_type: str) -> DP:
    """Slot[t]: ((variant, count), capacity_wh) -> (n * cost_usd, n * capacity_wh).

    A Switch over the variant; the absent variant is the null robot (zero cost and energy).
    """
    t = robot_type
    branches = {ABSENT: MonotoneMap(Product(N, R), Product(R, R), lambda nc: (0.0, 0.0))}
    for v in catalog.variants(t):
        robot = robot_dp(catalog, t, v)
        pair = Parallel(identity(N), Parallel(robot, identity(R)))
        split = MonotoneMap(Product(N, R), pair.F, lambda nc: (nc[0], (nc[1], nc[1])))
        scale = MonotoneMap(pair.R, Product(R, R), lambda x: (x[0] * x[1][0], x[0] * x[1][1]))
        branches[v] = Series(Series(split, pair), scale)
    return Switch(branches, name=f"slot[{t}]")


def capacity_loop(catalog, robot_type: str) -> Loop:
    """Capacity[t]: ((variant, count, e), c) -> ((cost, energy), e), looped on c >= e."""
    slot = slot_dp(catalog, robot_type)
    variant_poset = slot.F.factors[0]
    f1 = Product(variant_poset, N, R)
    inner_body = Parallel(slot, identity(R))
    rewire = MonotoneMap(Product(f1, R), inner_body.F,
                         lambda fc: ((fc[0][0], (fc[0][1], fc[1])), fc[0][2]))
    return Loop(Series(rewire, inner_body), name=f"capacity[{robot_type}]")


def fleet_composer(catalog, robot_types, fleet_poset: Discrete) -> DP:
    """(fleet, e per type) -> (cost_usd, energy_wh): per-type capacity loops in parallel, summed."""
    loops = Parallel(*(capacity_loop(catalog, t) for t in robot_types))
    split = MonotoneMap(Product(fleet_poset, Product(*([R] * len(robot_types)))), loops.F,
                        lambda fe: tuple((v, n, e) for (v, n), e in zip(fe[0], fe[1])))

    def add(parts):
        cost_usd, energy_wh = 0.0, 0.0
        for c, e in parts:
            cost_usd += c
            energy_wh += e
        return cost_usd, energy_wh

    return Series(Series(split, loops), MonotoneMap(loops.R, Product(R, R), add), name="fleet_composer")


def build_graph(problem: DesignProblem, objectives=OBJECTIVES):
    """The co-design graph as one DP task -> objectives, and the PEE's row labels.

    Returns (dp, pee): ``dp.h("task")`` is the front antichain; ``pee`` is the PEE catalog.
    """
    objectives = check_objectives(objectives)
    types = tuple(problem.robot_types)
    c = problem.constraints
    table = problem.table
    with_time = "time_s" in objectives
    entries = []
    side_excluded = np.zeros(len(table), dtype=bool)  # count side constraints: row filters at the PEE
    for excluded in c.side.row_exclusions(table, problem.catalog, types).values():
        side_excluded |= excluded
    for iloc, row in enumerate(table.to_dict("records")):
        if not row_admissible(row, c, types) or side_excluded[iloc]:
            continue
        time_s = float(row["time_s"])
        if c.max_time_s is not None and time_s > c.max_time_s:
            continue  # time passes through unchanged: filter at the source
        fleet = tuple((str(row[f"actuation_{t}"]) if int(row[f"n_{t}"]) > 0 else ABSENT, int(row[f"n_{t}"]))
                      for t in types)
        for t, (v, n) in zip(types, fleet):
            if n > 0 and v not in problem.catalog.variants(t):
                raise ValueError(f"design table row {iloc}: unknown actuation_{t} {v!r}")
        # The null robot needs no energy: absent types carry e = 0 whatever the table says.
        energies = tuple(float(row[f"energy_wh_{t}"]) if n > 0 else 0.0 for t, (_, n) in zip(types, fleet))
        if any(not math.isfinite(e) or e < 0 for e in energies):
            raise ValueError(f"design table row {iloc}: energies must be finite and >= 0, got {energies}")
        resources = (fleet,) + ((time_s,) if with_time else ()) + energies
        entries.append(("task", resources, (iloc, str(row["planner"]))))
    fleet_poset = Discrete(tuple(dict.fromkeys(r[0] for _, r, _ in entries)))
    pee_R = Product(fleet_poset, *([R] if with_time else []), *([R] * len(types)))
    pee = Catalog(TASK, pee_R, entries, name="pee")

    composer = fleet_composer(problem.catalog, types, fleet_poset)
    k = len(types)
    if with_time:
        body = Parallel(composer, identity(R))
        wire = MonotoneMap(pee_R, body.F, lambda x: ((x[0], tuple(x[2:2 + k])), x[1]))
        flat = MonotoneMap(body.R, Product(R, R, R), lambda x: (x[0][0], x[0][1], x[1]))
        budget = (_budget(c.max_cost_usd), _budget(c.max_energy_wh), _budget(c.max_time_s))
        names = ("cost_usd", "energy_wh", "time_s")
    else:
        body = composer
        wire = MonotoneMap(pee_R, body.F, lambda x: (x[0], tuple(x[1:1 + k])))
        flat = MonotoneMap(body.R, Product(R, R), lambda x: x)
        budget = (_budget(c.max_cost_usd), _budget(c.max_energy_wh))
        names = ("cost_usd", "energy_wh")
    limit = Limit(flat.R, budget, name="budgets")
    pick = tuple(names.index(o) for o in objectives)
    project = MonotoneMap(limit.R, Product(*([R] * len(objectives))), lambda x: tuple(x[i] for i in pick))
    downstream = Series(Series(Series(Series(wire, body), flat), limit), project, name="downstream")
    return Series(pee, downstream, name="front"), pee


def _budget(value) -> float:
    return INF if value is None else float(value)


def solve_antichain(problem: DesignProblem, objectives=OBJECTIVES) -> Front:
    """FixFunMinRes(task) on the co-design graph: the exact Pareto front over ``objectives``.

    Complexity: one PEE catalog pass and Pareto-min (O(rows log rows) per fleet), one downstream
    evaluation per PEE point (3 Kleene iterations per present type, O(#batteries) each), one
    Pareto-min of the union (sweep/staircase for 2/3 objectives). Memory O(rows).

    Each point's design (planner, per type count, actuation, battery, capacity = the row's
    energy_wh_t) is re-evaluated with front.evaluate_design; a mismatch with the DP's resources
    beyond 1e-9 relative raises RuntimeError. An empty antichain (no design) raises
    errors.NoDesignError with problem.explain_infeasibility's reason, as the other solvers do.
    stats: widths of the intermediate antichains (``width_*``), Kleene iterations, wall times.

    Example::

        front = solve_antichain(DesignProblem(table, load_catalog()), ("cost_usd", "time_s"))
    """
    objectives = check_objectives(objectives)
    side = problem.constraints.side
    unsupported = [n for n in side.names() if n in ("max_battery_wh", "max_battery_kg", *side.coupled)]
    if unsupported:
        raise ValueError(f"the antichain solver assumes each type's battery is chosen alone (monotone per "
                         f"robot); it does not take {', '.join(unsupported)}: use solver milp, pyomo or enumerate")
    start = time.perf_counter()
    graph, pee = build_graph(problem, objectives)
    built = time.perf_counter()
    stats = SolveStats()
    chain = graph.h("task", stats)
    solved = time.perf_counter()
    if chain.empty:
        raise NoDesignError(explain_infeasibility(problem))
    table, types = problem.table, tuple(problem.robot_types)
    points = []
    for values, impl in chain:
        points.append(_realise(problem, table, types, objectives, values, impl))
    iterations = [n for runs in stats.kleene_iterations.values() for n in runs]
    front_stats = {
        "rows": len(table),
        "admissible_rows": len(pee.entries),
        "width_pee": stats.max_width.get("pee", 0),
        "width_downstream_max": stats.max_width.get("downstream", 0),
        "width_front": len(chain),
        "width_max_by_dp": dict(sorted(stats.max_width.items())),
        "kleene_loops": len(iterations),
        "kleene_iterations_total": sum(iterations),
        "kleene_iterations_max": max(iterations, default=0),
        "kleene_iterations_by_loop": {k: max(v) for k, v in sorted(stats.kleene_iterations.items())},
        "robot_cache_hits": stats.cache_hits,
        "build_s": built - start,
        "solve_s": solved - built,
        "wall_s": time.perf_counter() - start,
    }
    return Front(objectives, points, solver="antichain", stats=front_stats)


def _realise(problem, table, types, objectives, values, impl) -> FrontPoint:
    """The design behind one front point, checked against the catalog (evaluate_design)."""
    parts = leaves(impl)
    iloc, planner = parts["pee"]
    row = table.iloc[iloc]
    designs = {}
    for t in types:
        variant = parts[f"slot[{t}]"]
        if variant == ABSENT:
            designs[t] = TypeDesign(0)
            continue
        capacity_wh = parts[f"capacity[{t}].feedback"]
        if capacity_wh != float(row[f"energy_wh_{t}"]):
            raise RuntimeError(f"row {iloc}: capacity {capacity_wh} of {t} differs from the required energy")
        designs[t] = TypeDesign(int(row[f"n_{t}"]), variant, parts[f"battery[{t}]"], capacity_wh)
    point = evaluate_design(problem.catalog, planner, designs, float(row["time_s"]))
    for name, value in zip(objectives, values):
        check = getattr(point, name)
        if abs(check - value) > 1e-9 * max(1.0, abs(check)):
            raise RuntimeError(f"row {iloc}: design gives {name} = {check}, the DP said {value}")
    return point
