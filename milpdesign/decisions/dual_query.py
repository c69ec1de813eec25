"""The dual query (the paper's FixResMaxFun): fix the resources, maximise the functionality.

The primal query fixes a task (e.g. 95 % coverage) and minimises cost, energy or time. The dual
fixes budgets (cost, time, optionally energy) and asks for the design with the most
functionality reachable within them:

- ``coverage``: the fraction of the map covered by the time budget, read from each run's stored
  coverage curve (on the 0.001 grid the evaluator stores: the largest i / 1000 whose first-reach
  time is <= the budget);
- ``targets``: the number of hidden targets detected with confidence delta (the task's
  ``detect_delta``) by the time budget.

Each (planner, fleet) of the study's design space (its fleet limits, ``row_admissible``) is one
candidate. Its mission ends when it has reached its best value within the budget, at tau <= T
(the same "robots stop when the requirement is met" rule as the design table), so its energy per
robot is the energy drawn up to tau (max over the type's robots, and over maps for several), each
robot type gets the least-cost battery holding it (``resources.design_robot``; a mass-infeasible
battery excludes the candidate), and cost / energy must be within their budgets. Among candidates of
equal value the least (cost, energy, time) wins. Duality check: the answer's value v is exactly the
largest threshold whose primal query (least cost with coverage v, same budgets) is feasible; the
tests verify that against the MILP.

Tasks with several maps: the value is the least over the maps (each map a deployment of the same
hardware with the same time budget). Cost: one summary read per run (and, for targets, its energy
curves) plus O(designs x maps).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simulation.store import ResultStore, RunSummary

from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.fleet import Fleet
from milpdesign.model.front import FrontPoint, TypeDesign, designed_point, point_json
from milpdesign.model.problem import Constraints, row_admissible
from milpdesign.model.resources import InfeasibleRobot, design_robot
from milpdesign.model.study import Requirement, Study, Task
from milpdesign.tables.design_table import check_stored, energy_by_type_at
from milpdesign.tables.store_access import select_task, store_for
from milpdesign.tables.study_runs import StudyRuns

MEASURES = ("coverage", "targets")


@dataclass(frozen=True)
class Candidate:
    """One (planner, fleet) at one time budget: its value and the design that realises it."""

    value: float  # coverage fraction or targets detected
    point: FrontPoint  # cost, energy, time (tau <= budget), batteries sized by the resource model


@dataclass(frozen=True)
class DualAnswer:
    measure: str
    task: str
    budgets: dict  # budget name -> bound
    best: Candidate
    candidates: int  # how many designs met the budgets

    def to_json(self, catalog: Catalog | None = None) -> dict:
        """A JSON-ready dict: the budgets, the best value and its design (``point_json``)."""
        return {"task": self.task, "measure": self.measure, "budgets": dict(self.budgets),
                "value": float(self.best.value), "designs_within_budgets": self.candidates,
                "design": point_json(self.best.point, catalog)}

    def __str__(self) -> str:
        p = self.best.point
        value = f"{self.best.value:.3f}" if self.measure == "coverage" else f"{self.best.value:g}"
        batteries = "; ".join(f"{d.count} x {t} {d.actuation}: {d.battery} {d.capacity_wh:,.1f} Wh"
                              for t, d in p.types.items() if d.count)
        budgets = ", ".join(f"{k} <= {v:g}" for k, v in self.budgets.items())
        return (f"# {self.task}: most {self.measure} with " + budgets
                + f" ({self.candidates} designs within the budgets)\n"
                f"{self.measure}: {value}\nplanner: {p.planner}\nfleet: {p.fleet_label}\nbatteries: {batteries}\n"
                f"cost_usd: {p.cost_usd:.2f}\nenergy_wh: {p.energy_wh:.2f}\ntime_s: {p.time_s:.1f}")


class NoBudgetDesign(Exception):
    """No design meets the budgets (the message says which budget binds)."""


def _value_at(result: RunSummary, measure: str, requirement: Requirement, time_s: float) -> float:
    """The value one run has reached by ``time_s``: coverage on the stored grid, or targets detected."""
    ev = result.evaluation
    if measure == "coverage":  # the times never decrease: the levels reached are a prefix
        reached = int(np.searchsorted(ev.coverage_times_s, time_s, side="right"))
        return (reached - 1) / (len(ev.coverage_times_s) - 1) if reached else 0.0
    delta = requirement.detect_delta
    k = 0
    while k < len(ev.exposure) and ev.time_to_detect_s(k + 1, delta) <= time_s:
        k += 1
    return float(k)


def _requirements(study: Study, task: Task, measure: str) -> list[Requirement]:
    if measure not in MEASURES:
        raise InputError("--maximize", f"unknown measure {measure!r}; expected one of {', '.join(MEASURES)}")
    if measure == "coverage":
        return [r for r in task.requirements if r.coverage is not None] or [
            Requirement(m) for m in dict.fromkeys(r.map for r in task.requirements)]
    reqs = [r for r in task.requirements if r.detect_k is not None]
    if not reqs:
        raise InputError(study.path, f"task {task.name!r} has no detection requirement, so there are no targets "
                         "to maximise", field="tasks")
    return reqs


@dataclass
class DesignRuns:
    """The stored runs of every admissible (planner, fleet) on the maps a measure reads."""

    measure: str
    task: str
    requirements: list
    designs: list  # (planner, fleet, [RunSummary per requirement])
    curves: dict  # key -> RunResult: the energy curves of runs read between coverage levels (targets)

    def candidates(self, catalog: Catalog, time_s: float, sized: dict | None = None) -> list[Candidate]:
        """Every design that can run within ``time_s``, with its value and sized batteries.

        A design's candidate depends on its value only (the deployments stop once they hold it),
        so ``sized`` (a dict kept across calls with the same catalog, e.g. one per time budget)
        remembers it per (design, value) and a design whose value is the same at another budget
        is not sized again."""
        sized = {} if sized is None else sized
        return [c for i, value in self.values(time_s) if (c := self.candidate(catalog, i, value, sized)) is not None]

    def values(self, time_s: float) -> list[tuple[int, float]]:
        """(design index, value reached by ``time_s``) of every design whose runs all succeeded."""
        return [(i, min(_value_at(r, self.measure, q, time_s) for r, q in zip(results, self.requirements)))
                for i, (_, _, results) in enumerate(self.designs) if all(r.ok for r in results)]

    def floors_usd(self, catalog: Catalog) -> list[float]:
        """Per design, its cost with empty batteries: a lower bound on its cost at any value, summed
        in the order ``designed_point`` sums (so it is <= that cost in floating point too)."""
        floors = []
        for _, fleet, _ in self.designs:
            counts = {t: n for t, _, n in fleet.groups}
            variants = {t: v for t, v, _ in fleet.groups}
            floor = 0.0
            for t in catalog.robot_types:
                if counts.get(t):
                    floor += counts[t] * (catalog.actuation_module(t, variants[t]).cost_usd
                                          + catalog.sensing_module(t).cost_usd)
            floors.append(floor)
        return floors

    def candidate(self, catalog: Catalog, i: int, value: float, sized: dict) -> Candidate | None:
        """Design ``i`` holding ``value`` (None when a robot's battery is too heavy), remembered in
        ``sized`` (see :meth:`candidates`)."""
        if (i, value) not in sized:
            planner, fleet, results = self.designs[i]
            sized[(i, value)] = self._sized(catalog, planner, fleet, results, value)
        return sized[(i, value)]

    def _sized(self, catalog: Catalog, planner: str, fleet: Fleet, results: list, value: float) -> Candidate | None:
        """The design holding ``value``: each deployment stops once it holds it on its map; None when
        a robot's battery is too heavy."""
        taus = [_time_to(r, self.measure, q, value) for r, q in zip(results, self.requirements)]
        energy = {t: 0.0 for t, _, _ in fleet.groups}
        for result, tau_s in zip(results, taus):
            for t, e in energy_by_type_at(result, tau_s, self.curves).items():
                energy[t] = max(energy[t], e)
        tau_s = max(taus)
        types = {t: TypeDesign(0) for t in catalog.robot_types}
        robots = {}
        try:  # C = E with the least-cost battery, then the one design -> objectives rule
            for t, v, n in fleet.groups:
                robots[t] = design_robot(catalog, t, v, energy[t])
                types[t] = TypeDesign(n, v, robots[t].battery, energy[t])
        except InfeasibleRobot:
            return None
        return Candidate(value, designed_point(planner, types, robots, tau_s))


def _time_to(result: RunSummary, measure: str, requirement: Requirement, value: float) -> float:
    """Earliest time ``result`` reaches ``value`` (0 for a zero value)."""
    if value <= 0:
        return 0.0
    ev = result.evaluation
    if measure == "coverage":
        return ev.time_to_coverage_s(value)
    return ev.time_to_detect_s(round(value), requirement.detect_delta)


def load_design_runs(study: Study, catalog: Catalog, store, measure: str, task: Task | None = None,
                     constraints: Constraints | None = None, *, runs: StudyRuns | None = None) -> DesignRuns:
    """The stored runs the dual query reads (no simulation; MissingResultsError when absent).
    ``runs``: the job's runs (None builds them)."""
    task = task or study.tasks[0]
    constraints = constraints or study.constraints
    requirements = _requirements(study, task, measure)
    maps = sorted({q.map for q in requirements})
    runs = (runs or StudyRuns.build(study, catalog)).on_maps(maps)
    keys = [s.key for *_, s in runs]
    results = store.summaries(keys, exposure=measure == "targets")
    check_stored(results, runs, task, store)
    # detection times fall between coverage levels: those energies come from the curves
    curves = store.get_many(keys) if measure == "targets" else {}
    by_cell = {(f, p, m): results[s.key] for f, p, m, s in runs}
    designs = []
    for planner, fleet in dict.fromkeys((p, f) for f, p, _, _ in runs):
        if row_admissible(_row(planner, fleet), constraints):
            designs.append((planner, fleet, [by_cell[(fleet, planner, q.map)] for q in requirements]))
    return DesignRuns(measure, task.name, requirements, designs, curves)


def _row(planner: str, fleet: Fleet) -> dict:
    """A design-table-shaped row for the fleet limits (feasibility is the dual query's own business)."""
    row = {"planner": planner, "feasible": True, "time_s": 0.0}
    for t, v, n in fleet.groups:
        row[f"n_{t}"], row[f"actuation_{t}"] = n, v
    return row


def best_design(runs: DesignRuns, catalog: Catalog, *, max_cost_usd: float, max_time_s: float,
                max_energy_wh: float | None = None) -> DualAnswer:
    """The design of most ``runs.measure`` within the budgets; NoBudgetDesign when none meets them."""
    budgets = {"max_cost_usd": max_cost_usd, "max_time_s": max_time_s}
    if max_energy_wh is not None:
        budgets["max_energy_wh"] = max_energy_wh
    every = runs.candidates(catalog, max_time_s)
    within = [c for c in every if c.point.cost_usd <= max_cost_usd
              and (max_energy_wh is None or c.point.energy_wh <= max_energy_wh)]
    if not within:
        if not every:
            why = f"no design of the {len(runs.designs)} can run (failed runs or batteries too heavy)"
        else:
            cost = min(c.point.cost_usd for c in every)
            energy = min(c.point.energy_wh for c in every)
            why = (f"max_cost_usd = {max_cost_usd:g} is below the least cost {cost:.6g} USD"
                   if cost > max_cost_usd else
                   f"max_energy_wh = {max_energy_wh:g} is below the least energy {energy:.6g} Wh"
                   if max_energy_wh is not None and energy > max_energy_wh else
                   "the cost and energy budgets together exclude every design")
        raise NoBudgetDesign(f"{runs.task}: {why} (at max_time_s = {max_time_s:g})")
    best = min(within, key=lambda c: (-c.value, *c.point.objectives()))
    return DualAnswer(runs.measure, runs.task, budgets, best, len(within))


def reachable_curve(runs: DesignRuns, catalog: Catalog, time_s: float,
                    sized: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(cost budgets, best value reachable within each) at time budget ``time_s``: an exact step
    function, one step per cost at which the best value rises. O(designs log designs).
    ``sized``: see :meth:`DesignRuns.candidates`.

    Designs are sized in decreasing value, and one is skipped when its floor (cost with empty
    batteries) is no less than the least cost of a sized design of at least its value: it costs
    at least as much for no more value, so it is no step (or the same step) of the curve."""
    sized = {} if sized is None else sized
    floors = runs.floors_usd(catalog)
    kept, least_usd = [], math.inf
    for i, value in sorted(runs.values(time_s), key=lambda iv: (-iv[1], floors[iv[0]])):
        if floors[i] >= least_usd:
            continue
        c = runs.candidate(catalog, i, value, sized)
        if c is not None:
            kept.append(c)
            least_usd = min(least_usd, c.point.cost_usd)
    cands = sorted(kept, key=lambda c: (c.point.cost_usd, -c.value))
    costs, values, best = [], [], -math.inf
    for c in cands:
        if c.value > best:
            best = c.value
            costs.append(c.point.cost_usd)
            values.append(c.value)
    return np.array(costs), np.array(values)


def maximize_study(study: Study, catalog: Catalog, *, measure: str, budgets: dict, cache_dir=None,
                   task: str | None = None, runs: StudyRuns | None = None, store: ResultStore | None = None
                   ) -> DualAnswer:
    """The dual query on one task of a study (default the first task), read from the results store.

    ``budgets`` needs ``max_cost_usd`` and ``max_time_s``; ``max_energy_wh`` is optional.
    """
    for name in ("max_cost_usd", "max_time_s"):
        if budgets.get(name) is None:
            raise InputError("--" + name.replace("_", "-"), f"required with --maximize {measure}")
    chosen = select_task(study, task)
    with store_for(store, cache_dir) as store:
        design_runs = load_design_runs(study, catalog, store, measure, chosen, runs=runs)
    return best_design(design_runs, catalog, max_cost_usd=budgets["max_cost_usd"], max_time_s=budgets["max_time_s"],
                       max_energy_wh=budgets.get("max_energy_wh"))


TIME_BUDGETS_S = (300.0, 600.0, 1200.0)


@dataclass(frozen=True)
class ReachableCoverage:
    """Per time budget, the best coverage reachable as a step function of the cost budget."""

    task: str
    maps: tuple[str, ...]
    required: float  # the task's (largest) required coverage, drawn dashed
    curves: dict  # time budget (s) -> (cost budgets USD, best coverage fraction), both ascending

    def least_cost_usd(self, time_s: float, coverage: float) -> float | None:
        """The least cost budget at which ``coverage`` is reachable within ``time_s`` (None: never)."""
        costs, values = self.curves[time_s]
        reached = np.flatnonzero(values >= coverage - 1e-9)
        return float(costs[reached[0]]) if len(reached) else None


def reachable_coverage(study: Study, catalog: Catalog, store, *, time_budgets_s=TIME_BUDGETS_S,
                       task: Task | None = None, runs: StudyRuns | None = None) -> ReachableCoverage:
    """The curves of :func:`plot_reachable` for ``task`` (default the study's first), from ``store``."""
    task = task or study.tasks[0]
    runs = load_design_runs(study, catalog, store, "coverage", task, runs=runs)
    required = max(r.coverage for r in task.requirements if r.coverage is not None)
    sized = {}  # designs whose coverage is the same at several budgets are sized once
    return ReachableCoverage(task.name, tuple(dict.fromkeys(q.map for q in runs.requirements)), required,
                             {float(t): reachable_curve(runs, catalog, t, sized) for t in time_budgets_s})
