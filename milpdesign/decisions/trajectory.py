"""Trajectory export: every sample of every robot of one run, as rows or a CSV file.

``milpdesign trajectory STUDY --planner P --fleet "1 aerial_m V1 + 2 ground V2" [--map M] --csv FILE``
and :func:`run_trajectories` / :func:`write_trajectory_csv`. The run is the study's own (same
map, starts, settings and seed as the one its design tables use, so the same run key). The
results store keeps energy curves, not paths, so the trajectories are recomputed: planner and
executor are deterministic for a spec, which gives the very trajectories the stored run was
scored on (:func:`simulation.run.execute_plan`).

Columns: ``robot`` (index in fleet order), ``robot_type``, ``t_s``, ``x_m``, ``y_m``,
``heading_rad`` (unwrapped), ``speed_mps`` (signed: negative while reversing), ``energy_wh``
(cumulative since t = 0).

"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

from simulation.model import Trajectory
from simulation.run import RunSpec, execute_plan, plan_run

from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import Study
from milpdesign.model.text import csv_cell
from milpdesign.tables.study_runs import study_run_spec

COLUMNS = ("robot", "robot_type", "t_s", "x_m", "y_m", "heading_rad", "speed_mps", "energy_wh")


@dataclass
class RunTrajectories:
    """One run's spec and its robots' trajectories (fleet order), with the planner's regions (shapely
    geometry per robot, empty when the planner assigns none) and where each robot launched."""

    spec: RunSpec
    robot_types: list[str]
    trajectories: list[Trajectory]
    notes: str = ""
    regions: list = field(default_factory=list)
    launch_xy: list = field(default_factory=list)

    def rows(self):
        """One tuple per sample, columns as :data:`COLUMNS`."""
        for index, (robot_type, traj) in enumerate(zip(self.robot_types, self.trajectories)):
            for values in zip(traj.t_s, traj.x_m, traj.y_m, traj.heading_rad, traj.v_mps, traj.energy_wh):
                yield (index, robot_type, *(float(v) for v in values))


def run_trajectories(study: Study, catalog: Catalog, planner: str, fleet: Fleet,
                     map_name: str | None = None, *, force: bool = False) -> RunTrajectories:
    """Plan and execute the study's run of ``planner`` x ``fleet`` on ``map_name`` (default: the
    first task map): the spec of :func:`~milpdesign.tables.design_table.study_run_spec`, so the run its
    design tables read.

    Raises InputError for a planner or map the study does not have, for a fleet outside the
    study's design space unless ``force`` (:meth:`~milpdesign.model.study.Study.check_fleet`), and
    for a run the planner or executor cannot make (e.g. more robots than the area has room to
    start, a robot that cannot avoid a blocked zone), naming the fleet."""
    study.check_fleet(catalog, fleet, force)
    spec = study_run_spec(study, catalog, planner, fleet, map_name)
    try:
        plan = plan_run(spec)
        trajectories = execute_plan(spec, plan)
    except InputError:
        raise
    except ValueError as exc:  # how planners and the executor refuse a run (a failed run when simulating)
        raise InputError(study.path, f"{planner} cannot run {fleet.label!r} on map {spec.world.name!r}: {exc}",
                         field="--fleet") from None
    return RunTrajectories(spec, [r.robot_type for r in spec.robots], trajectories, plan.notes,
                           list(plan.regions), plan.launch_points(spec.starts_xy))


def write_trajectory_csv(run: RunTrajectories, path: Path | str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        writer.writerows([csv_cell(v) for v in row] for row in run.rows())
    return path
