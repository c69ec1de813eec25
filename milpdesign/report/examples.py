"""Worked examples for reports: one fleet planned by every planner and executed.

The fleet comes from the study itself (a report passes a design of its front; without one,
``analysis.example_fleet`` picks from the study's design space), so any catalog works. These re-run
a single (cheap) simulation for the picture, only when the figure on disk was drawn from other runs
(``figures.drawn_from``); the fronts never depend on them.
"""
from __future__ import annotations

from pathlib import Path

from simulation.evaluator import coverage_curve, first_visit_times_s, free_cell_mask
from simulation.run import execute_plan, plan_run

from milpdesign.model.catalog import Catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import Study
from milpdesign.report.analysis import example_coverage_target, example_fleet, example_map
from milpdesign.report.figures import drawn_from, inputs_digest
from milpdesign.report.map_figure import plot_plans, plot_trajectory
from milpdesign.tables.design_table import study_run_spec


def _specs(study: Study, catalog: Catalog, fleet: Fleet | None, planners) -> tuple[Fleet, list]:
    """The study's own run specs of ``fleet`` (default: the example fleet) on the example map, one
    per planner: re-planning them gives exactly the stored runs (starts, coverage targets)."""
    fleet = fleet or example_fleet(study, catalog)
    return fleet, [study_run_spec(study, catalog, p, fleet, example_map(study)) for p in planners]


def plot_planner_comparison(study: Study, catalog: Catalog, out: Path, fleet: Fleet | None = None) -> Path:
    fleet, specs = _specs(study, catalog, fleet, study.planners)
    world = specs[0].world
    title = f"{fleet.label} on {world.name} ({world.width_m:g} m x {world.height_m:g} m)"
    digest = inputs_digest("planner comparison", [spec.key for spec in specs], title)
    if drawn_from(out, digest):  # the same runs: re-planning would draw the same picture
        return Path(out)
    return plot_plans(world, list(specs[0].robots), [plan_run(spec) for spec in specs], out, title=title,
                      digest=digest)


def plot_example_trajectory(study: Study, catalog: Catalog, planner: str, out: Path,
                            fleet: Fleet | None = None) -> Path:
    fleet, (spec,) = _specs(study, catalog, fleet, [planner])
    title = f"{planner} plan for {fleet.label}, executed (Reeds-Shepp, time-optimal)"
    target = example_coverage_target(study)
    digest = inputs_digest("example trajectory", spec.key, title, target)
    if drawn_from(out, digest):
        return Path(out)
    world, robots = spec.world, list(spec.robots)
    trajectories = execute_plan(spec, plan_run(spec))
    first_visit = first_visit_times_s(world, trajectories, [r.sensing_radius_m for r in robots], spec.cell_m)
    first_visit = first_visit[free_cell_mask(world, spec.cell_m)]  # a polygon map's area to cover
    t_s, fraction = coverage_curve(first_visit)
    return plot_trajectory(world, robots, trajectories, t_s, fraction, out, title=title, coverage_target=target,
                           digest=digest)
