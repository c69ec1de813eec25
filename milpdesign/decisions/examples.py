"""Worked examples for reports and figures, as values: one fleet planned by every planner on the
example map and one plan executed (:class:`ExampleRuns`, :class:`ExamplePlans`), and a fleet flown
on a map with targets, with when each target is detected (:class:`StoredDetections`, read from
the design's stored run, and :class:`SimulatedDetections`, flown again for the figure).

The runs are the study's own (same specs, hence the same keys as the stored runs): re-planning
them gives exactly the stored runs' plans. No front depends on these values; they are what the
planner, trajectory and detection figures draw.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simulation.evaluator import Evaluation, coverage_curve, exposure_curves, first_visit_times_s, free_cell_mask
from simulation.model import MapSpec, Plan, RobotSpec, Trajectory
from simulation.run import RunSpec, execute_plan, plan_run

from milpdesign.decisions.analysis import example_coverage_target, example_fleet, example_map
from milpdesign.decisions.mission import Mission
from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import MissingResultsError
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import Study
from milpdesign.tables.study_runs import study_run_spec


@dataclass(frozen=True)
class ExampleRuns:
    """The worked example: ``fleet`` on the example map, one stored run per planner (``specs``,
    in the study's planner order), ``planner`` the one whose plan is executed, and the first
    task's coverage threshold there (None: detection only)."""

    fleet: Fleet
    planner: str
    specs: dict[str, RunSpec]
    coverage_target: float | None

    @property
    def world(self) -> MapSpec:
        return next(iter(self.specs.values())).world


def example_runs(study: Study, catalog: Catalog, planner: str, fleet: Fleet | None = None,
                 planners=None, force: bool = False) -> ExampleRuns:
    """The example runs of ``fleet`` (default: :func:`~milpdesign.decisions.analysis.example_fleet`)
    for ``planners`` (default: the study's) with ``planner`` executed. A given fleet outside the
    study's design space is refused unless ``force``, as by the trajectory and the mission
    (:meth:`~milpdesign.model.study.Study.check_fleet`). O(planners)."""
    if fleet is not None:
        study.check_fleet(catalog, fleet, force)
    fleet = fleet or example_fleet(study, catalog)
    planners = list(study.planners if planners is None else planners)
    specs = {p: study_run_spec(study, catalog, p, fleet, example_map(study)) for p in planners}
    return ExampleRuns(fleet, planner, specs, example_coverage_target(study))


@dataclass(frozen=True)
class ExamplePlans:
    """Every planner's plan of an :class:`ExampleRuns` and the executed plan of its ``planner``
    with the fleet's coverage curve over the map's free area; ``routes``: per planner, each
    robot's plan as flown (:func:`flown_routes`)."""

    plans: dict[str, Plan]
    robots: tuple[RobotSpec, ...]
    trajectories: tuple[Trajectory, ...]
    coverage_t_s: np.ndarray
    coverage_fraction: np.ndarray
    routes: dict[str, tuple[np.ndarray, ...]]


def flown_routes(spec: RunSpec, plan: Plan) -> tuple[np.ndarray, ...]:
    """Per robot, the polyline (k, 2) in metres its plan is flown along: from its launch point
    through its waypoints, with the detours the executor first routes around what blocks the
    robot's kind (:func:`simulation.avoidance.route_waypoints` at
    :func:`simulation.executor.detour_clearance_m`; the rare retry with a larger clearance is not
    followed). The executed trajectory adds the Reeds-Shepp turns. O(waypoints) per robot plus a
    shortest path per blocked link."""
    from simulation.avoidance import route_waypoints
    from simulation.executor import detour_clearance_m
    routes = []
    for robot, start_xy, wps in zip(spec.robots, plan.launch_points(spec.starts_xy), plan.waypoints):
        wps = np.asarray(wps, float).reshape(-1, 2)
        routed = route_waypoints(spec.world, robot.kind, start_xy, wps, detour_clearance_m(robot))
        routes.append(np.vstack([np.asarray(start_xy, float).reshape(1, 2), routed]))
    return tuple(routes)


def plan_examples(example: ExampleRuns) -> ExamplePlans:
    """Plan every run of ``example``, route each plan as flown, and execute its planner's plan
    (one simulation per planner)."""
    plans = {p: plan_run(spec) for p, spec in example.specs.items()}
    routes = {p: flown_routes(example.specs[p], plan) for p, plan in plans.items()}
    spec = example.specs[example.planner]
    world, robots = spec.world, list(spec.robots)
    trajectories = execute_plan(spec, plans[example.planner])
    first_visit = first_visit_times_s(world, trajectories, [r.sensing_radius_m for r in robots], spec.cell_m)
    first_visit = first_visit[free_cell_mask(world, spec.cell_m)]  # a polygon map's area to cover
    t_s, fraction = coverage_curve(first_visit)
    return ExamplePlans(plans, tuple(robots), tuple(trajectories), t_s, fraction, routes)


@dataclass(frozen=True)
class Detection:
    """When and by whom one target is detected (``time_s`` inf: never)."""

    target_xy: tuple[float, float]
    time_s: float
    robot: int | None  # index of the robot nearest the target at that moment (None: never detected)


@dataclass(frozen=True)
class SimulatedDetections:
    """A fleet flown on a map with targets: trajectories, the time grid, each target's detection
    probability over it (``p_hit``: targets x grid) and its :class:`Detection`."""

    world: MapSpec
    robots: tuple[RobotSpec, ...]
    trajectories: tuple[Trajectory, ...]
    t_grid: np.ndarray
    p_hit: np.ndarray
    detections: tuple[Detection, ...]


def detection_map(study: Study, map_name: str | None = None) -> tuple[str, float]:
    """(map, delta): the first map with targets (or ``map_name``) and the delta a task asks on it
    (0.95 when no task asks for detection there)."""
    if map_name is None:
        map_name = next((m.name for m in study.maps.values() if m.targets_xy), None)
        if map_name is None:
            raise ValueError(f"study {study.name} has no map with targets")
    deltas = [r.detect_delta for t in study.tasks for r in t.requirements
              if r.map == map_name and r.detect_delta is not None]
    return map_name, deltas[0] if deltas else 0.95


@dataclass(frozen=True)
class StoredDetections:
    """A design's stored run on a map with targets (``spec``: the study's own run, so its key is
    the stored run's) and when each target of the map is detected with confidence ``delta``
    (``times_s``, one per target in map order; inf: never)."""

    map_name: str
    spec: RunSpec
    delta: float
    times_s: tuple[float, ...]


def target_detection_times_s(evaluation: Evaluation, delta: float) -> tuple[float, ...]:
    """Per target, the time its cumulative exposure in ``evaluation`` reaches ``-ln(1 - delta)``
    (inf: never), located as the design table does (``Evaluation.time_to_detect_s`` on that
    target alone). O(targets x grid)."""
    t_grid, exposure = evaluation.exposure_t_s, evaluation.exposure
    return tuple(Evaluation(np.zeros(1), np.zeros(1), 0.0, t_grid, exposure[i:i + 1]).time_to_detect_s(1, delta)
                 for i in range(len(exposure)))


def stored_detections(study: Study, catalog: Catalog, planner: str, fleet: Fleet, map_name: str, delta: float,
                      store) -> StoredDetections:
    """The detection times of ``fleet`` with ``planner`` on the map, read from its run in ``store``
    (a :class:`simulation.store.ResultStore`; no simulation): equal to those of
    :func:`simulate_detections`, which flies the same spec again. Raises MissingResultsError when
    the run is not stored or failed."""
    spec = study_run_spec(study, catalog, planner, fleet, map_name)
    run = store.summaries([spec.key], exposure=True).get(spec.key)
    if run is None or not run.ok:
        raise MissingResultsError(f"the run of {fleet.label} with {planner} on {map_name} is not stored"
                                  + ("" if run is None else f" as a success ({run.error})"))
    return StoredDetections(map_name, spec, delta, target_detection_times_s(run.evaluation, delta))


def simulate_detections(study: Study, catalog: Catalog, planner: str, fleet: Fleet, map_name: str,
                        delta: float) -> SimulatedDetections:
    """Plan and execute ``fleet`` on the map. A target counts as detected when the fleet's
    cumulative exposure reaches ``-ln(1 - delta)``, i.e. ``P_hit >= delta``, located exactly as
    the design table does (``Evaluation.time_to_detect_s`` on that target alone)."""
    from simulation.kernels.numeric import exp  # the C library's exp on every CPU

    spec = study_run_spec(study, catalog, planner, fleet, map_name)
    world, robots, sim = spec.world, list(spec.robots), study.simulation
    trajectories = execute_plan(spec, plan_run(spec))
    horizon_s = max(t.duration_s for t in trajectories)
    t_grid = np.arange(math.ceil(horizon_s / sim.dt_s) + 1) * sim.dt_s
    exposure = exposure_curves(world.targets_xy, robots, trajectories, t_grid)
    detections = []
    times_s = target_detection_times_s(Evaluation(np.zeros(1), np.zeros(1), 0.0, t_grid, exposure), delta)
    for xy, time_s in zip(world.targets_xy, times_s):
        robot = None
        if math.isfinite(time_s):
            where = [(np.interp(time_s, tr.t_s, tr.x_m), np.interp(time_s, tr.t_s, tr.y_m)) for tr in trajectories]
            robot = int(np.argmin([math.dist(w, xy) for w in where]))
        detections.append(Detection(tuple(xy), time_s, robot))
    p_hit = 1.0 - exp(np.ascontiguousarray(-exposure, dtype=float).ravel()).reshape(exposure.shape)
    return SimulatedDetections(world, tuple(robots), tuple(trajectories), t_grid, p_hit, tuple(detections))


@dataclass(frozen=True)
class ReportRuns:
    """The simulations a study report's figures draw, computed by the job before the report is
    written: the worked example (``plans`` None when its figures on disk are current), the
    detections of the first detection task's knee design read from its stored run and flown again
    (``simulated``) only when its figure on disk is not current, and the knee's missions on a
    georeferenced example map."""

    example: ExampleRuns
    plans: ExamplePlans | None
    detections: StoredDetections | None
    simulated: SimulatedDetections | None
    mission: Mission | None
