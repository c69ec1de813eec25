"""Robotics phase diagrams: which design is optimal, as the mission changes.

The paper "Task-Driven Co-Design of Heterogeneous Multi-Robot Systems" closes by pointing to
*robotics phase diagrams*: maps of the task space on which each region is labelled with the kind
of design that is optimal there. :func:`phase` computes one on a grid of 1 or 2 task parameters:

    area_km2          the task's maps scaled to this area, aspect ratio kept (targets scaled
                      with them); changes the simulations: runs missing from the store are
                      simulated (resumable, parallel, optionally on a Dask cluster)
    coverage          the coverage every coverage requirement asks for
    targets_required  the number of targets every detection requirement asks for (integers)
    delta             the detection confidence every detection requirement asks for
    risk              the fraction of the study's sampled missions ([uncertainty]) a design must
                      meet (decisions.robust; the task's design table over the missions)
    max_time_s, max_cost_usd, max_energy_wh
                      budgets of the query

Only ``area_km2`` needs simulation; every other parameter re-queries the store (one design table
per distinct (area, coverage, targets, delta), shared by every budget cell). Each cell answers
one co-design query with the MILP: the design of least ``minimize`` under the cell's budgets, or
"infeasible" with the reason. A cell's *class* is its design's fleet mix ("aerial_l only",
"aerial_m + ground"), its planner, or the exact design, as ``classify`` asks.

Example
-------
>>> axis = Axis.parse("coverage=0.85:0.99:8")
>>> axis.name, len(axis.values), axis.values[0], axis.values[-1]
('coverage', 8, 0.85, 0.99)
>>> Axis.parse("targets_required=1:5:5").values
(1.0, 2.0, 3.0, 4.0, 5.0)
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
import pandas as pd

from simulation.geometry import free_area_m2

from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.front import FrontPoint
from milpdesign.model.objectives import BUDGETS, OBJECTIVES, UNITS
from milpdesign.model.problem import DesignProblem, explain_infeasibility
from milpdesign.model.study import Study, Task
from milpdesign.model.uncertainty import check_risk_sampled


class Parameter(NamedTuple):
    title: str  # name in text
    unit: str
    lowest: float  # admissible grid values
    highest: float
    integer: bool
    changes: str  # "map" (simulates), "requirement" (new design table) or "budget" (query only)


PARAMETERS = {
    "area_km2": Parameter("area", "km2", 1e-4, 25.0, False, "map"),
    "coverage": Parameter("coverage", "", 1e-3, 1.0, False, "requirement"),
    "targets_required": Parameter("targets required", "", 1, 10_000, True, "requirement"),
    "delta": Parameter("confidence delta", "", 1e-3, 1 - 1e-9, False, "requirement"),
    "risk": Parameter("risk level", "", 1e-3, 1.0, False, "requirement"),
    "max_time_s": Parameter("time budget", "s", 0.0, 1e7, False, "budget"),
    "max_cost_usd": Parameter("cost budget", "USD", 0.0, 1e9, False, "budget"),
    "max_energy_wh": Parameter("energy budget", "Wh", 0.0, 1e7, False, "budget"),
}
CLASSIFIERS = ("fleet-mix", "planner", "design")
INFEASIBLE = "infeasible"
MAX_AXES = 2
MAX_POINTS_PER_AXIS = 100


@dataclass(frozen=True)
class Axis:
    """One varied parameter and its grid values (evenly spaced, endpoints included)."""

    name: str
    values: tuple[float, ...]

    @classmethod
    def parse(cls, spec: str) -> Axis:
        """``PARAM=START:STOP:N`` -> Axis; one-line InputError (field '--vary') on bad specs."""
        name, sep, rest = spec.partition("=")
        name = name.strip()
        if not sep:
            raise InputError("--vary", f"expected PARAM=START:STOP:N, got {spec!r}")
        if name not in PARAMETERS:
            raise InputError("--vary", f"unknown parameter {name!r}; known: {', '.join(PARAMETERS)}")
        parts = rest.split(":")
        if len(parts) != 3:
            raise InputError("--vary", f"{name}: expected START:STOP:N, got {rest!r}")
        try:
            start, stop = float(parts[0]), float(parts[1])
            n = int(parts[2])
        except ValueError:
            raise InputError("--vary", f"{name}: START and STOP must be numbers and N an integer, "
                                       f"got {rest!r}") from None
        lo, hi, integer = PARAMETERS[name].lowest, PARAMETERS[name].highest, PARAMETERS[name].integer
        if not 2 <= n <= MAX_POINTS_PER_AXIS:
            raise InputError("--vary", f"{name}: N must be in 2..{MAX_POINTS_PER_AXIS}, got {n}")
        if not (math.isfinite(start) and math.isfinite(stop)) or not start < stop:
            raise InputError("--vary", f"{name}: need START < STOP, got {parts[0]}:{parts[1]}")
        if start < lo or stop > hi:
            raise InputError("--vary", f"{name}: values must lie in [{lo:g}, {hi:g}], got {start:g}:{stop:g}")
        values = np.linspace(start, stop, n)
        if integer:
            if not (start.is_integer() and stop.is_integer() and np.allclose(values, np.round(values))):
                raise InputError("--vary", f"{name}: needs integer grid values; {start:g}:{stop:g}:{n} gives "
                                           f"{', '.join(f'{v:g}' for v in values)}")
            values = np.round(values)
        # Round away linspace float noise so values print and compare as typed (0.85, not 0.8500000001).
        return cls(name, tuple(float(f"{v:.12g}") for v in values))

    @property
    def kind(self) -> str:
        return PARAMETERS[self.name].changes

    @property
    def title(self) -> str:
        return PARAMETERS[self.name].title

    def format(self, value: float) -> str:
        unit, integer = PARAMETERS[self.name].unit, PARAMETERS[self.name].integer
        text = f"{value:,.0f}" if integer or abs(value) >= 100 else f"{value:.3g}"
        return f"{text} {unit}".strip()


@dataclass(frozen=True)
class PhaseCell:
    """One grid cell: parameter values, the optimal design (None when infeasible) and its class."""

    params: dict  # axis name -> value
    design: FrontPoint | None
    label: str  # the class, or INFEASIBLE
    reason: str = ""  # why infeasible ("" otherwise)


@dataclass
class PhaseDiagram:
    """A phase diagram as a plain value: cells in grid order (last axis fastest), timings, counts."""

    study: str
    task: str
    axes: tuple[Axis, ...]
    minimize: str
    budgets: dict  # fixed budgets of every query (varied budgets are in the cells' params)
    classify: str
    cells: list[PhaseCell]
    runs: int  # distinct runs the diagram needs
    simulated_now: int  # of them, simulated by this call
    runs_cpu_s: float  # process CPU seconds the stored simulations of those runs took
    timings_s: dict = field(default_factory=dict)  # simulate, tables, queries

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes)

    def classes(self) -> list[str]:
        """Distinct classes in order of first appearance, "infeasible" last."""
        seen = list(dict.fromkeys(c.label for c in self.cells if c.label != INFEASIBLE))
        return seen + ([INFEASIBLE] if any(c.label == INFEASIBLE for c in self.cells) else [])

    def grid(self) -> np.ndarray:
        """Class labels as an array of ``shape``."""
        return np.array([c.label for c in self.cells], dtype=object).reshape(self.shape)

    def to_frame(self) -> pd.DataFrame:
        rows = []
        for c in self.cells:
            row = dict(c.params)
            row["class"] = c.label
            p = c.design
            row["planner"] = p.planner if p else ""
            row["fleet"] = p.fleet_label if p else ""
            for j in OBJECTIVES:
                row[j] = getattr(p, j) if p else math.nan
            row["reason"] = c.reason
            rows.append(row)
        return pd.DataFrame(rows)


def _scaled_map(world, area_km2: float):
    """``world`` scaled to ``area_km2`` of free area with its shape kept (targets, holes, zones and
    depots scale with it).

    The map keeps its name (and so its runs in the store) when the area is its own.
    """
    factor = math.sqrt(area_km2 * 1e6 / free_area_m2(world))
    if abs(factor - 1.0) < 1e-12:
        return world
    return world.scaled(factor, f"{world.name} @ {area_km2:g} km2")


def _scaled_study(study: Study, task: Task, area_km2: float | None) -> tuple[Study, Task]:
    """The study restricted to its main design space (no comparisons) with ``task``'s maps scaled."""
    if area_km2 is None:
        return replace(study, comparisons=(), tasks=(task,)), task
    maps = dict(study.maps)
    renamed = {}
    for name in {r.map for r in task.requirements}:
        scaled = _scaled_map(study.maps[name], area_km2)
        maps[scaled.name] = scaled
        renamed[name] = scaled.name
    task = replace(task, requirements=tuple(replace(r, map=renamed[r.map]) for r in task.requirements))
    return replace(study, maps=maps, comparisons=(), tasks=(task,)), task


def _with_requirements(task: Task, params: dict) -> Task:
    """``task`` with the varied requirement parameters of ``params`` applied to every requirement."""
    reqs = []
    for r in task.requirements:
        if r.coverage is not None and "coverage" in params:
            r = replace(r, coverage=params["coverage"])
        if r.detect_k is not None:
            if "targets_required" in params:
                r = replace(r, detect_k=int(params["targets_required"]))
            if "delta" in params:
                r = replace(r, detect_delta=params["delta"])
        reqs.append(r)
    return replace(task, requirements=tuple(reqs), risk=params.get("risk", task.risk))


def _check_axes(axes, study: Study, task: Task) -> None:
    if not 1 <= len(axes) <= MAX_AXES:
        raise InputError("--vary", f"give 1 or {MAX_AXES} parameters to vary, got {len(axes)}")
    names = [a.name for a in axes]
    if len(set(names)) != len(names):
        raise InputError("--vary", f"parameter varied twice: {', '.join(names)}")
    has_cov = any(r.coverage is not None for r in task.requirements)
    has_det = any(r.detect_k is not None for r in task.requirements)
    for a in axes:
        if a.name == "coverage" and not has_cov:
            raise InputError("--vary", f"task {task.name!r} of {study.name} has no coverage requirement")
        if a.name == "risk":
            check_risk_sampled(study.uncertainty.scenarios, f"risk (varied on study {study.name})", "--vary", "risk")
        if a.name in ("targets_required", "delta") and not has_det:
            raise InputError("--vary", f"task {task.name!r} of {study.name} has no detection requirement")
        if a.name == "targets_required":
            n_targets = min(len(study.maps[r.map].targets_xy) for r in task.requirements if r.detect_k is not None)
            if a.values[-1] > n_targets:
                raise InputError("--vary", f"targets_required up to {a.values[-1]:g} but the map has only "
                                           f"{n_targets} targets")


def classify_design(point: FrontPoint, classify: str) -> str:
    """The class of a design: its fleet mix, planner, or the exact design."""
    if classify == "planner":
        return point.planner
    if classify == "design":
        return f"{point.planner}: {point.fleet_label}"
    mix = [t for t, d in point.types.items() if d.count > 0]
    return f"{mix[0]} only" if len(mix) == 1 else " + ".join(mix)


def phase(study: Study, catalog: Catalog, *, axes, task: Task | None = None, minimize: str = "cost_usd",
          budgets: dict | None = None, classify: str = "fleet-mix", cache_dir=None, workers=None,
          scheduler=None, progress: bool = True) -> PhaseDiagram:
    """The phase diagram of ``study`` over ``axes`` (1 or 2 :class:`Axis`); see the module docstring.

    ``task`` defaults to the study's first task; ``budgets`` (``max_cost_usd`` ...) hold in every
    cell (a varied budget overrides its fixed value). Cost: the missing runs of every scaled map,
    then one design table per distinct (area, requirement) combination and one MILP query per cell.
    """
    from milpdesign.decisions.robust import task_table
    from milpdesign.solvers.milp_model import DesignMILP
    from milpdesign.tables.store_access import open_store, simulate_study
    from milpdesign.tables.study_runs import study_specs

    axes = tuple(axes)
    task = task or study.tasks[0]
    budgets = dict(budgets or {})
    if minimize not in OBJECTIVES:
        raise InputError("--minimize", f"unknown objective {minimize!r}; expected one of {', '.join(OBJECTIVES)}")
    if classify not in CLASSIFIERS:
        raise InputError("--classify", f"unknown class {classify!r}; expected one of {', '.join(CLASSIFIERS)}")
    _check_axes(axes, study, task)

    areas = next((a.values for a in axes if a.kind == "map"), (None,))
    timings = {"simulate": 0.0, "tables": 0.0, "queries": 0.0}
    runs, simulated = set(), 0
    scaled = {}
    for area in areas:
        s_study, s_task = _scaled_study(study, task, area)
        tick = time.perf_counter()
        summary = simulate_study(s_study, catalog, cache_dir=cache_dir, workers=workers, scheduler=scheduler,
                                 progress=progress)
        timings["simulate"] += time.perf_counter() - tick
        simulated += summary.done
        runs.update(spec.key for spec in study_specs(s_study, catalog))
        scaled[area] = (s_study, s_task)

    budget_names = set(BUDGETS.values())
    cells = []
    models = {}  # (area, requirement params) -> DesignMILP, shared by every budget cell
    with open_store(cache_dir) as store:
        runs_cpu_s = store.cpu_seconds(runs)
        for combo in itertools.product(*(a.values for a in axes)):
            params = {a.name: v for a, v in zip(axes, combo)}
            area = params.get("area_km2")
            s_study, s_task = scaled[area]
            req_params = {k: v for k, v in params.items() if PARAMETERS[k].changes == "requirement"}
            key = (area, tuple(sorted(req_params.items())))
            if key not in models:
                tick = time.perf_counter()
                table = task_table(s_study, _with_requirements(s_task, req_params), catalog, store)
                timings["tables"] += time.perf_counter() - tick
                tick = time.perf_counter()
                models[key] = DesignMILP(DesignProblem(table, catalog, study.constraints))
                timings["queries"] += time.perf_counter() - tick
            milp = models[key]
            cell_budgets = {**budgets, **{k: v for k, v in params.items() if k in budget_names}}
            bounds = {objective: cell_budgets[name] for objective, name in BUDGETS.items() if name in cell_budgets}
            tick = time.perf_counter()
            point = milp.minimize(minimize, bounds=bounds)
            timings["queries"] += time.perf_counter() - tick
            if point is None:
                problem = DesignProblem(milp.problem.table, catalog, study.constraints.with_budgets(**cell_budgets))
                cells.append(PhaseCell(params, None, INFEASIBLE, explain_infeasibility(problem)))
            else:
                cells.append(PhaseCell(params, point, classify_design(point, classify)))
    return PhaseDiagram(study.name, task.name, axes, minimize, budgets, classify, cells, len(runs), simulated,
                        runs_cpu_s, timings)


# ------------------------------------------------------------------------------------------------
# Words: the regions and their boundaries
# ------------------------------------------------------------------------------------------------
def budget_text(name: str, value: float) -> str:
    """'time budget 900 s' for a budget name and value."""
    return f"{PARAMETERS[name].title} of {value:,.6g} {PARAMETERS[name].unit}"


def _span(axis: Axis, indices: list[int]) -> str:
    lo, hi = axis.values[min(indices)], axis.values[max(indices)]
    return axis.format(lo) if lo == hi else f"{axis.format(lo)} to {axis.format(hi)}"


def _runs_along(labels) -> list[tuple[str, int, int]]:
    """Maximal runs of equal labels: (label, first index, last index)."""
    out = []
    for i, label in enumerate(labels):
        if out and out[-1][0] == label:
            out[-1] = (label, out[-1][1], i)
        else:
            out.append((label, i, i))
    return out


def _describe_line(axis: Axis, labels) -> str:
    """'aerial_l only up to 0.24 km2, aerial_m + aerial_l from 0.43 km2' along one axis."""
    runs = _runs_along(labels)
    if len(runs) == 1:
        return f"{runs[0][0]} throughout"
    parts = []
    for k, (label, i, j) in enumerate(runs):
        if i == j:
            parts.append(f"{label} at {axis.format(axis.values[i])}")
        elif k == 0:
            parts.append(f"{label} up to {axis.format(axis.values[j])}")
        elif k == len(runs) - 1:
            parts.append(f"{label} from {axis.format(axis.values[i])}")
        else:
            parts.append(f"{label} from {axis.format(axis.values[i])} to {axis.format(axis.values[j])}")
    return ", ".join(parts)


def summary_lines(diagram: PhaseDiagram) -> list[str]:
    """The diagram in words: each class's share of cells, then the boundaries along the first axis
    for each band of the second axis over which they do not change."""
    grid = diagram.grid()
    n = grid.size
    lines = []
    for label in diagram.classes():
        count = int(np.count_nonzero(grid == label))
        where = []
        for a, axis in enumerate(diagram.axes):
            idx = sorted({int(i) for i in np.argwhere(grid == label)[:, a]})
            where.append(f"{axis.title} {_span(axis, idx)}")
        lines.append(f"- In {count} of the {n} cells the answer is {label} ({', '.join(where)}).")
    first = diagram.axes[0]
    if len(diagram.axes) == 1:
        lines.append(f"- Along {first.title}: {_describe_line(first, list(grid))}.")
        return lines
    second = diagram.axes[1]
    bands = _runs_along([_describe_line(first, list(grid[:, j])) for j in range(len(second.values))])
    for text, i, j in bands:
        lines.append(f"- At {second.title} {_span(second, list(range(i, j + 1)))}, along {first.title}: {text}.")
    return lines


def describe(diagram: PhaseDiagram) -> str:
    """A short Markdown summary of the diagram (the query, the regions, the cost of computing it)."""
    query = f"least {diagram.minimize.split('_')[0]} ({UNITS[diagram.minimize]})"
    if diagram.budgets:
        query += " within a " + " and a ".join(budget_text(k, v) for k, v in diagram.budgets.items())
    t = diagram.timings_s
    grid = " x ".join(f"{len(a.values)} {a.name}" for a in diagram.axes)
    return "\n".join([
        f"Query per cell: the design of {query} for task \"{diagram.task}\" of {diagram.study}; "
        f"class: {diagram.classify}. Grid: {grid} ({len(diagram.cells)} cells). Classes and the "
        f"boundaries between them, in words (a boundary lies between the two grid values named):",
        "",
        *summary_lines(diagram),
        "",
        f"Computed from {diagram.runs:,} runs, whose simulation took {diagram.runs_cpu_s:,.0f} CPU-s once "
        f"(stored; {diagram.simulated_now:,} simulated by this call); this call: "
        f"{t.get('simulate', 0):.1f} s simulating or checking the store, "
        f"{t.get('tables', 0):.1f} s building design tables, "
        f"{t.get('queries', 0):.1f} s building MILPs and answering {len(diagram.cells)} queries.",
    ])
