"""Worked-example figures for reports: one fleet planned by every planner, and one plan executed.

The values come from :mod:`milpdesign.decisions.examples`; a figure on disk drawn from the same
runs (``figures.drawn_from``) is kept, and :func:`examples_current` tells the caller whether the
plans are needed at all.
"""
from __future__ import annotations

from pathlib import Path

from milpdesign.decisions.examples import ExamplePlans, ExampleRuns
from milpdesign.report.figures import drawn_from, inputs_digest
from milpdesign.report.map_figure import plot_plans, plot_trajectory

PLANNERS_PNG, TRAJECTORY_PNG = "planners.png", "trajectory.png"


def _planners_title(example: ExampleRuns) -> str:
    world = example.world
    return f"{example.fleet.label} on {world.name} ({world.width_m:g} m x {world.height_m:g} m)"


def _trajectory_title(example: ExampleRuns) -> str:
    return f"{example.planner} plan for {example.fleet.label}, executed (Reeds-Shepp, time-optimal)"


def _planners_digest(example: ExampleRuns) -> str:
    return inputs_digest("planner comparison", [spec.key for spec in example.specs.values()],
                         _planners_title(example))


def _trajectory_digest(example: ExampleRuns) -> str:
    return inputs_digest("example trajectory", example.specs[example.planner].key, _trajectory_title(example),
                         example.coverage_target)


def examples_current(example: ExampleRuns, out_dir: Path) -> bool:
    """True when both figures in ``out_dir`` were drawn from these runs (no plans needed)."""
    return (drawn_from(Path(out_dir) / PLANNERS_PNG, _planners_digest(example))
            and drawn_from(Path(out_dir) / TRAJECTORY_PNG, _trajectory_digest(example)))


def plot_planner_comparison(example: ExampleRuns, plans: ExamplePlans | None, out: Path) -> Path:
    """Every planner's waypoints and regions for the example fleet; ``plans`` may be None only
    when the figure at ``out`` was drawn from these runs."""
    digest = _planners_digest(example)
    if drawn_from(out, digest):  # the same runs: re-planning would draw the same picture
        return Path(out)
    if plans is None:
        raise ValueError(f"{out}: the example plans are needed to draw it")
    spec = next(iter(example.specs.values()))
    return plot_plans(spec.world, list(spec.robots), list(plans.plans.values()), list(plans.routes.values()), out,
                      title=_planners_title(example), digest=digest)


def plot_example_trajectory(example: ExampleRuns, plans: ExamplePlans | None, out: Path) -> Path:
    """The example planner's plan executed, coloured by speed, and the fleet's coverage over time."""
    digest = _trajectory_digest(example)
    if drawn_from(out, digest):
        return Path(out)
    if plans is None:
        raise ValueError(f"{out}: the example plans are needed to draw it")
    return plot_trajectory(example.world, list(plans.robots), list(plans.trajectories), plans.coverage_t_s,
                           plans.coverage_fraction, out, title=_trajectory_title(example),
                           coverage_target=example.coverage_target, digest=digest)
