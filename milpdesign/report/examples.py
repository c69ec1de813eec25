"""Worked examples for reports: one representative fleet planned by every planner and executed.

These re-run a single (cheap) simulation for the picture; the fronts never depend on them.
"""
from __future__ import annotations

from pathlib import Path

from simulation.evaluator import coverage_curve, first_visit_times_s, free_cell_mask
from simulation.executor import execute
from simulation.model import default_starts_xy
from simulation.planners import get_planner

from ..catalog import Catalog
from ..study import Fleet, Study, fleet_label, fleet_robot_types
from .figures import plot_plans, plot_trajectory

# One robot of each type, in the variants of the Case Study II "fixed robots" baseline.
REPRESENTATIVE_FLEET: Fleet = (("aerial_m", "V2", 1), ("aerial_l", "V1", 1), ("ground", "V2", 1))


def _setup(study: Study, catalog: Catalog, fleet: Fleet):
    world = study.maps[study.task_maps()[0]]
    robots = [catalog.robot_spec(t, v) for t, v in fleet_robot_types(fleet)]
    return world, robots, default_starts_xy(world, len(robots))


def plot_planner_comparison(study: Study, catalog: Catalog, out: Path, fleet: Fleet = REPRESENTATIVE_FLEET) -> Path:
    world, robots, starts = _setup(study, catalog, fleet)
    plans = [get_planner(p)(robots, world, starts, study.simulation.seed) for p in study.planners]
    return plot_plans(world, robots, plans, out,
                      title=f"{fleet_label(fleet)} on {world.name} ({world.width_m:g} m x {world.height_m:g} m)")


def plot_example_trajectory(study: Study, catalog: Catalog, planner: str, out: Path,
                            fleet: Fleet = REPRESENTATIVE_FLEET) -> Path:
    world, robots, starts = _setup(study, catalog, fleet)
    sim = study.simulation
    plan = get_planner(planner)(robots, world, starts, sim.seed)
    trajectories = [execute(r, s, w, ds_m=sim.ds_m, world=world) for r, s, w in zip(robots, starts, plan.waypoints)]
    first_visit = first_visit_times_s(world, trajectories, [r.sensing_radius_m for r in robots], sim.cell_m)
    first_visit = first_visit[free_cell_mask(world, sim.cell_m)]  # a polygon map's area to cover
    t_s, fraction = coverage_curve(first_visit)
    return plot_trajectory(world, robots, trajectories, t_s, fraction, out,
                           title=f"{planner} plan for {fleet_label(fleet)}, executed (Reeds-Shepp, time-optimal)")
