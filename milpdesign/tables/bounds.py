"""Lower bounds on a design-table row before (or without) simulating it: per (planner, fleet),
a mission time and each robot type's energy that the simulated row cannot go below.

A bound table has the design table's columns (:func:`milpdesign.model.problem.design_table_columns`)
with ``time_s`` a lower bound on the row's mission time and ``energy_wh_<type>`` a lower bound on
its type's energy, ``feasible`` True (a bound does not know that a run fails), plus
``fleet_energy_wh`` and ``fleet_battery_usd``: lower bounds on the fleet's summed energy
(sum over types of n_t E_t) and on its summed battery cost, which can be larger than the sums of
the per-type bounds when the fleet mixes types. The resource model turns these into lower
bounds on cost (module costs exact, battery cost increasing in the energy it holds,
milpdesign.model.resources) and on mass feasibility (a type whose energy bound fits no battery
cannot be built at its true energy either).

Two bounds, both for every planner (they read only the catalog, the map, the task and, for the
second, the run's own plan and execution):

``physics_bounds`` (catalog, map, task; O(rows x robots)). Coverage on the raster counts cell
centres within r_s of the path flown so far (simulation.evaluator). Every such centre's cell lies
within r_s + d of the path, d the cell's half diagonal, so by time t robot i has covered at most
(2 (r_i + d) s_i(t) + pi (r_i + d)^2) / cell_area centres, s_i(t) <= v_i t the path length it
flew (the evaluator moves robots along chords no longer than the path, at the executor's times).
A requirement of coverage c needs ceil(c_grid N) of the N cells (c_grid: c rounded up to the
0.001 grid, the evaluator's rule), hence

    time_s >= (needed x cell_area - sum_i pi (r_i + d)^2) / sum_i 2 (r_i + d) v_i.

Energy: a robot draws at least P_idle + P_req while it moves (the power model's other terms are
non-negative) and nothing once its trajectory ends, so with m_i <= time_s its moving time up to
the mission time, sum_i 2 (r_i + d) v_i m_i >= the numerator above. A one-type fleet's busiest
robot therefore moved at least the time bound (E_t >= P0_t x time bound); a mixed fleet's types
get 0 each, and the fleet's summed energy is at least the numerator x min_i P0_i / (2 (r_i + d)
v_i) (the cheapest way to sweep it), its battery cost that divided by the catalog's best Wh per
USD. Detection requirements bound nothing (0).

``run_bounds`` (the row's plan and execution, no evaluation at the raster). A raster centre
within r of the path lies in a 2 x 2-cell block whose centre is within r + g of the same path
point (g the block's half diagonal), so the free centres of the blocks that disks of radius
r + g reach bound the covered centres at every time; the first time that bound reaches the
needed cells bounds the coverage time (:func:`coarse_coverage_time_bound_s`, a raster pass on a
quarter of the cells). Energies are each robot's exact energy curve at that time (energy never
decreases, and the mission time is at least the bound). A detection requirement's time is the
evaluator's own exposure curves on the run's time grid (:func:`detection_time_bound_s`: exact, a
pass over the targets only). The lanes' overlap, the turns and the
speed profile are all in the flown trajectories, which is what makes this bound tight; its cost
is the plan, the dominant stage of a run (docs/lazy.md).

Both are checked against every stored run of the bundled studies the tests can afford
(tests/tables/test_bounds.py).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from simulation.evaluator import COVERAGE_GRID_STEPS, first_visit_times_s, free_cell_mask, raster_shape
from simulation.model import MapSpec, RobotSpec, Trajectory
from simulation.run import ENERGY_RTOL

from milpdesign.model.catalog import Catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.problem import design_table_columns
from milpdesign.model.study import Requirement, Study, Task

# Extra reach on top of the cell's half diagonal, in cells: the evaluator may extend a swath by
# its sagitta tolerance (simulation.evaluator._SWATH_TOLERANCE_CELLS) and rounding; 0.05 cell
# covers both with room.
REACH_SLACK_CELLS = 0.05
# Energy bounds are scaled by this: a stored energy curve may lie up to simulation.run.ENERGY_RTOL
# (plus float32 rounding) below the executor's exact one the bounds read.
ENERGY_SLACK = 1.0 - 10.0 * ENERGY_RTOL


def needed_cells(world: MapSpec, cell_m: float, coverage: float) -> tuple[int, float]:
    """(cells a coverage of ``coverage`` needs, one cell's area in m^2) on the evaluator's raster:
    ceil(k N / 1000) for k = ceil(1000 coverage), N the scored cells (the free ones on a polygon
    map), the evaluator's own rule (simulation.evaluator.evaluate)."""
    _, _, ch, cw = raster_shape(world, cell_m)
    n_cells = int(free_cell_mask(world, cell_m).sum())
    step = min(COVERAGE_GRID_STEPS, math.ceil(coverage * COVERAGE_GRID_STEPS - 1e-9))
    return -(-step * n_cells // COVERAGE_GRID_STEPS), ch * cw


def reach_m(world: MapSpec, cell_m: float) -> float:
    """How far beyond its sensing radius a robot's swath can count a cell: the half diagonal of
    a raster cell plus REACH_SLACK_CELLS cells."""
    _, _, ch, cw = raster_shape(world, cell_m)
    return 0.5 * math.hypot(ch, cw) + REACH_SLACK_CELLS * max(ch, cw)


def _swept_need_m2(robots: Sequence[RobotSpec], world: MapSpec, cell_m: float,
                   coverage: float) -> tuple[float, np.ndarray]:
    """(area the robots' swaths must still sweep beyond their start disks, per robot its sweep
    width 2 (r_i + d))."""
    needed, cell_area = needed_cells(world, cell_m, coverage)
    d = reach_m(world, cell_m)
    radii = np.array([r.sensing_radius_m for r in robots], float) + d
    return needed * cell_area - float(np.sum(math.pi * radii * radii)), 2.0 * radii


def coverage_time_bound_s(robots: Sequence[RobotSpec], world: MapSpec, cell_m: float, coverage: float) -> float:
    """Physics lower bound on the time ``robots`` need to reach ``coverage`` on ``world`` (module
    docstring). O(robots)."""
    need_m2, widths = _swept_need_m2(robots, world, cell_m, coverage)
    rate = float(np.sum(widths * np.array([r.v_max_mps for r in robots], float)))
    return max(0.0, need_m2 / rate)


def _requirement_bound(robots: Sequence[RobotSpec], world: MapSpec, cell_m: float, requirement: Requirement,
                       wh_per_usd: float) -> tuple[float, dict, float, float]:
    """(time bound, type -> energy bound, fleet energy bound, fleet battery-cost bound) of one
    requirement; ``wh_per_usd``: the catalog's cheapest battery energy."""
    types = {r.robot_type for r in robots}
    if requirement.coverage is None:
        return 0.0, dict.fromkeys(types, 0.0), 0.0, 0.0
    time_s = coverage_time_bound_s(robots, world, cell_m, requirement.coverage)
    need_m2, widths = _swept_need_m2(robots, world, cell_m, requirement.coverage)
    p0_w = np.array([r.p_idle_w + r.p_req_w for r in robots], float)
    per_m2_wh = p0_w / (widths * np.array([r.v_max_mps for r in robots], float)) / 3600.0  # per robot
    fleet_wh = ENERGY_SLACK * max(0.0, need_m2) * float(per_m2_wh.min())
    energy = dict.fromkeys(types, 0.0)
    if len(types) == 1:
        energy[robots[0].robot_type] = ENERGY_SLACK * float(p0_w[0]) * time_s / 3600.0
    return time_s, energy, fleet_wh, fleet_wh / wh_per_usd


def physics_bounds(study: Study, task: Task, catalog: Catalog, rows: Sequence[tuple[str, Fleet]]) -> pd.DataFrame:
    """The bound table (module docstring) of ``rows`` ((planner, fleet) pairs, in that order) for
    ``task``: the physics bound, the same for every planner. O(rows x robots x requirements)."""
    wh_per_usd = max(b.alpha_wh_per_usd for b in catalog.batteries)
    cell_m = study.simulation.cell_m
    records = []
    cache: dict = {}
    for planner, fleet in rows:
        if fleet not in cache:
            robots = [catalog.robot_spec(t, v) for t, v in fleet.robots()]
            parts = [_requirement_bound(robots, study.maps[r.map], cell_m, r, wh_per_usd) for r in task.requirements]
            cache[fleet] = parts
        records.append(bound_record(catalog, planner, fleet, cache[fleet]))
    return bound_frame(catalog, records)


def bound_record(catalog: Catalog, planner: str, fleet: Fleet,
                 parts: Sequence[tuple[float, dict, float, float]]) -> dict:
    """One bound-table row from per-requirement (time, type -> energy, fleet energy, fleet battery
    cost) bounds: the mission's time is the largest requirement's, a type's battery holds its
    largest deployment, and so does the fleet's (the multi-requirement rule of
    milpdesign.tables.design_table)."""
    row: dict = {"planner": planner}
    groups = {t: (v, n) for t, v, n in fleet.groups}
    for t in catalog.robot_types:
        v, n = groups.get(t, ("", 0))
        row[f"n_{t}"], row[f"actuation_{t}"] = n, v
    row["feasible"] = True
    row["time_s"] = max((p[0] for p in parts), default=0.0)
    for t in catalog.robot_types:
        row[f"energy_wh_{t}"] = max((p[1].get(t, 0.0) for p in parts), default=0.0) if t in groups else 0.0
    row["reason"] = ""
    row["fleet_energy_wh"] = max((p[2] for p in parts), default=0.0)
    row["fleet_battery_usd"] = max((p[3] for p in parts), default=0.0)
    return row


BOUND_EXTRA_COLUMNS = ("fleet_energy_wh", "fleet_battery_usd")


def bound_frame(catalog: Catalog, records: list[dict]) -> pd.DataFrame:
    """Bound records as a DataFrame with the design table's columns and dtypes plus BOUND_EXTRA_COLUMNS."""
    types = catalog.robot_types
    frame = pd.DataFrame(records, columns=[*design_table_columns(types), *BOUND_EXTRA_COLUMNS])
    return frame.astype({"feasible": bool, "time_s": float, **{f"n_{t}": int for t in types},
                         **{f"energy_wh_{t}": float for t in types}, "fleet_energy_wh": float,
                         "fleet_battery_usd": float})


# Slack of the coarse raster bound: its reach grows by this many coarse cells beyond the coarse
# cell's half diagonal (each evaluator pass may thin or miss by 0.01 of its own cell), and its
# time falls by this many seconds (the evaluator's linear-time thinning errs by at most a
# thousandth of a second).
COARSE_REACH_SLACK_CELLS = 0.05
# Energy bounds are scaled by this: a stored energy curve may lie up to simulation.run.ENERGY_RTOL
# (plus float32 rounding) below the executor's exact one the bounds read.
ENERGY_SLACK = 1.0 - 10.0 * ENERGY_RTOL
COARSE_TIME_SLACK_S = 0.01
COARSE_FACTOR = 2  # coarse cell = 2 x 2 raster cells


def coarse_coverage_time_bound_s(robots: Sequence[RobotSpec], trajectories: Sequence[Trajectory], world: MapSpec,
                                 cell_m: float, coverage: float, factor: int = COARSE_FACTOR) -> float:
    """Lower bound on the time ``trajectories`` take to reach ``coverage`` on the evaluator's
    raster, from a raster ``factor`` times coarser and sensing disks grown to match.

    A raster cell centre within r of the path lies in a coarse cell whose centre is within
    r + g of the same path point, g the coarse cell's half diagonal; so at any time the covered
    raster centres are at most the free raster centres of the coarse cells covered by disks of
    radius r + g (plus slack). The first time that count reaches the needed cells is a lower bound
    on the raster coverage time. Needs the raster to tile into ``factor`` x ``factor`` blocks,
    else ``factor`` 1 (the raster itself, disks grown by the slack only). inf when even the grown
    disks never reach the coverage (the row is infeasible). O(evaluator's raster pass / factor^2)."""
    n_rows, n_cols, ch, cw = raster_shape(world, cell_m)
    if n_rows % factor or n_cols % factor or raster_shape(world, factor * cell_m)[:2] != (n_rows // factor,
                                                                                           n_cols // factor):
        factor = 1
    free = free_cell_mask(world, cell_m)
    weights = free.reshape(n_rows // factor, factor, n_cols // factor, factor).sum(axis=(1, 3)).ravel()
    grow_m = 0.5 * math.hypot(factor * ch, factor * cw) * (factor > 1) + COARSE_REACH_SLACK_CELLS * factor * max(ch, cw)
    needed, _ = needed_cells(world, cell_m, coverage)
    if needed == 0:
        return 0.0
    first = first_visit_times_s(world, trajectories, [r.sensing_radius_m + grow_m for r in robots],
                                factor * cell_m).ravel()
    order = np.argsort(first, kind="stable")
    counts = np.cumsum(weights[order])
    reach = np.flatnonzero(counts >= needed)
    if not len(reach) or not math.isfinite(first[order[reach[0]]]):
        return math.inf
    return max(0.0, float(first[order[reach[0]]]) - COARSE_TIME_SLACK_S)


def detection_time_bound_s(robots: Sequence[RobotSpec], trajectories: Sequence[Trajectory], world: MapSpec,
                           dt_s: float, k: int, delta: float) -> float:
    """Lower bound on the time ``trajectories`` take to detect ``k`` targets with confidence
    ``delta``: the evaluator's own exposure curves (simulation.evaluator.evaluate on the run's
    time grid, its coverage raster reduced to one cell, which the exposure does not read), less
    COARSE_TIME_SLACK_S; 0 on a map where one cell has no free centre. O(targets x time grid)."""
    from simulation.evaluator import evaluate

    try:
        one_cell = evaluate(world, list(robots), list(trajectories), cell_m=max(world.width_m, world.height_m),
                            dt_s=dt_s)
    except ValueError:  # the single cell's centre lies outside a polygon map's area
        return 0.0
    return max(0.0, one_cell.time_to_detect_s(k, delta) - COARSE_TIME_SLACK_S)


def run_bound_parts(robots: Sequence[RobotSpec], trajectories: Sequence[Trajectory], world: MapSpec,
                    cell_m: float, requirement: Requirement, dt_s: float = 1.0) -> tuple[float, dict, float, float]:
    """(time bound, type -> energy bound, 0, 0) of one requirement from a run's executed
    trajectories: the larger of the coarse raster's coverage time bound and the detection time
    bound (``dt_s``: the run's exposure time step), each type's largest exact energy at it
    (energy never decreases; inf gives the whole trajectory's)."""
    from simulation.executor import energy_at_wh

    types = {r.robot_type for r in robots}
    time_s = 0.0
    if requirement.coverage is not None:
        time_s = coarse_coverage_time_bound_s(robots, trajectories, world, cell_m, requirement.coverage)
    if requirement.detect_k is not None and requirement.detect_delta is not None and not math.isinf(time_s):
        time_s = max(time_s, detection_time_bound_s(robots, trajectories, world, dt_s, requirement.detect_k,
                                                    requirement.detect_delta))
    energy = dict.fromkeys(types, 0.0)
    for robot, tr in zip(robots, trajectories, strict=True):
        if len(tr.t_s):
            energy[robot.robot_type] = max(energy[robot.robot_type], ENERGY_SLACK * energy_at_wh(tr, time_s))
    return time_s, energy, 0.0, 0.0


def run_bounds(study: Study, task: Task, catalog: Catalog, rows: Sequence[tuple[str, Fleet]], specs_of, *,
               progress: bool = False) -> pd.DataFrame:
    """The bound table of ``rows`` from their runs' plans and executions (no evaluator pass at
    the raster: the coarse one of :func:`coarse_coverage_time_bound_s`), each row also at least
    its physics bound. ``specs_of(planner, fleet)`` -> {map name: RunSpec}. In this process (a
    progress bar on stderr with ``progress``); O(a run's planner + executor per row and map)."""
    from simulation.progress import progress_bar
    from simulation.run import execute_plan, plan_run

    records = []
    for planner, fleet in progress_bar(rows, desc="bounding", unit="row", disable=not progress):
        specs = specs_of(planner, fleet)
        flown: dict = {}  # map -> trajectories: requirements on one map share its run
        parts = []
        for requirement in task.requirements:
            spec = specs[requirement.map]
            if requirement.map not in flown:
                try:
                    flown[requirement.map] = execute_plan(spec, plan_run(spec))
                except Exception:  # a run that fails is the simulation's to record; the physics bound stands
                    flown[requirement.map] = None
            if flown[requirement.map] is not None:
                parts.append(run_bound_parts(list(spec.robots), flown[requirement.map], spec.world, spec.cell_m,
                                             requirement, spec.dt_s))
        records.append(bound_record(catalog, planner, fleet, parts))
    frame = bound_frame(catalog, records)
    physics = physics_bounds(study, task, catalog, rows)
    for column in ("time_s", *(f"energy_wh_{t}" for t in catalog.robot_types), *BOUND_EXTRA_COLUMNS):
        frame[column] = np.maximum(frame[column].to_numpy(), physics[column].to_numpy())
    return frame
