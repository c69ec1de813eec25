"""Worked examples for reports: one fleet planned by every planner and executed.

The fleet comes from the study itself (a report passes a design of its front; without one,
``analysis.example_fleet`` picks from the study's design space), so any catalog works. These re-run
a single (cheap) simulation for the picture; the fronts never depend on them.
"""
from __future__ import annotations

from pathlib import Path

from simulation.evaluator import coverage_curve, first_visit_times_s, free_cell_mask
from simulation.executor import execute
from simulation.model import default_starts_xy
from simulation.planners import get_planner

from ..catalog import Catalog
from ..fleet import Fleet
from ..study import Study
from .analysis import example_coverage_target, example_fleet, example_map
from .figures import plot_plans, plot_trajectory


def _setup(study: Study, catalog: Catalog, fleet: Fleet | None):
    fleet = fleet or example_fleet(study, catalog)
    world = study.maps[example_map(study)]
    robots = [catalog.robot_spec(t, v) for t, v in fleet.robots()]
    return world, robots, default_starts_xy(world, len(robots)), fleet


def plot_planner_comparison(study: Study, catalog: Catalog, out: Path, fleet: Fleet | None = None) -> Path:
    world, robots, starts, fleet = _setup(study, catalog, fleet)
    plans = [get_planner(p)(robots, world, starts, study.simulation.seed) for p in study.planners]
    return plot_plans(world, robots, plans, out,
                      title=f"{fleet.label} on {world.name} ({world.width_m:g} m x {world.height_m:g} m)")


def plot_example_trajectory(study: Study, catalog: Catalog, planner: str, out: Path,
                            fleet: Fleet | None = None) -> Path:
    world, robots, starts, fleet = _setup(study, catalog, fleet)
    sim = study.simulation
    plan = get_planner(planner)(robots, world, starts, sim.seed)
    trajectories = [execute(r, s, w, ds_m=sim.ds_m, world=world) for r, s, w in zip(robots, starts, plan.waypoints)]
    first_visit = first_visit_times_s(world, trajectories, [r.sensing_radius_m for r in robots], sim.cell_m)
    first_visit = first_visit[free_cell_mask(world, sim.cell_m)]  # a polygon map's area to cover
    t_s, fraction = coverage_curve(first_visit)
    return plot_trajectory(world, robots, trajectories, t_s, fraction, out,
                           title=f"{planner} plan for {fleet.label}, executed (Reeds-Shepp, time-optimal)",
                           coverage_target=example_coverage_target(study))
