"""One simulation run: planner -> executor -> evaluator, as plain values with a content key.

A :class:`RunSpec` holds everything that determines a run (map with its hidden targets, planner
name, robots in fleet order, start positions, raster cell, exposure time step, path sampling step,
planner seed, and for a sampled mission its :class:`~simulation.scenarios.Scenario`: the speed,
power and dropout perturbations the executor applies to the plan). Its :attr:`RunSpec.key` is
the SHA-256 of a canonical JSON of those values plus :data:`simulation.SIMULATION_VERSION`, so
equal specs share a key across processes and machines, and any change of input or of the
simulation code version gives a new key.

:func:`simulate` runs the three stages and returns a :class:`RunResult`: per robot its type,
variant, waypoint count, trajectory duration and cumulative energy curve; the evaluator's
:class:`~simulation.evaluator.Evaluation`; seconds per stage; the planner's notes; and
``status`` "ok" or "failed" (with the last line of the traceback). It never raises on a bad run.

Energy curves. A trajectory samples its cumulative energy about every ``ds_m`` metres (10^3-4 x
10^4 samples). We keep only the knots a piecewise-linear interpolant needs to stay within
``ENERGY_RTOL`` (10 ppm) of the executor's own piecewise-linear curve at every sample, plus
``ENERGY_ATOL_WH``; straight legs at constant speed draw constant power and need no knots, turns
and speed changes do (measured: 7-30 % of the samples remain). Between samples both curves are
linear, so the bound holds at every tau: ``RobotRun.energy_at_wh(tau)`` matches
``simulation.executor.energy_at_wh(traj, tau)`` to 1e-5 relative (energy drawn up to
``min(tau, duration)``). The store keeps the knots as float32 (``simulation.store``), which adds
at most ~2.5e-7 relative: 1e-5 + 2.5e-7 overall for a curve read back from the store.

Example
-------
>>> from simulation.model import MapSpec
>>> from milpdesign.model.catalog import load_catalog
>>> robot = load_catalog().robot_spec  # (type, variant) -> RobotSpec
>>> world = MapSpec("M1", 400.0, 800.0)
>>> spec = RunSpec.build(world, "DARP", [robot("ground", "V1")], cell_m=2.0, dt_s=1.0, ds_m=1.0, seed=0)
>>> len(spec.key), spec.key == RunSpec.build(world, "DARP", [robot("ground", "V1")]).key
(64, True)
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from simulation import SIMULATION_VERSION
from simulation.evaluator import Evaluation
from simulation.geometry import GEOMETRY_VERSION, default_starts_xy
from simulation.model import MapSpec, Plan, RobotSpec, Trajectory, robot_kind
from simulation.planners import PLANNER_VERSIONS, POLYGON_PLANNER_VERSIONS
from simulation.scenarios import Scenario

if TYPE_CHECKING:
    from simulation.planners.replan import Flight

ENERGY_RTOL = 1e-5  # relative error bound of a stored energy curve (pointwise)
ENERGY_ATOL_WH = 1e-6  # absolute slack near t = 0 where the energy is ~0
STAGES = ("planner", "executor", "evaluator")


# --------------------------------------------------------------------------------------------
# Run specification and its key
# --------------------------------------------------------------------------------------------
def _floats(values) -> list:
    return [float(v) for v in values]


_dumps = json.JSONEncoder(sort_keys=True, separators=(",", ":"), allow_nan=False).encode


@functools.lru_cache(maxsize=64)
def _canonical_map(world: MapSpec) -> dict:
    """The map's content; polygon fields (and simulation.geometry.GEOMETRY_VERSION) only when
    present, so rectangle keys never change. Cached: a study builds thousands of specs on a few maps."""
    out = {"name": world.name, "width_m": float(world.width_m), "height_m": float(world.height_m),
           "targets_xy": [_floats(xy) for xy in world.targets_xy]}
    if not world.is_rectangle:
        out["geometry_version"] = GEOMETRY_VERSION
    if world.boundary_xy:
        out["boundary_xy"] = [_floats(xy) for xy in world.boundary_xy]
    if world.holes_xy:
        out["holes_xy"] = [[_floats(xy) for xy in hole] for hole in world.holes_xy]
    if world.no_go:
        out["no_go"] = [{"polygon_xy": [_floats(xy) for xy in z.polygon_xy], "blocks": list(z.blocks)}
                        for z in world.no_go]
    if world.starts_xy:
        out["starts_xy"] = [_floats(xy) for xy in world.starts_xy]
    return out


@functools.lru_cache(maxsize=64)
def _map_json(world: MapSpec) -> str:
    return _dumps(_canonical_map(world))


@functools.lru_cache(maxsize=4096)
def _robot_canonical(robot: RobotSpec) -> dict:
    # The kind enters only when it differs from the name rule, so keys made before robots carried
    # a kind (every paper robot) are unchanged.
    values = ((f.name, getattr(robot, f.name)) for f in dataclasses.fields(robot)
              if not (f.name == "kind" and robot.kind == robot_kind(robot.robot_type)))
    return {k: (float(v) if isinstance(v, (int, float)) else str(v)) for k, v in values}


@functools.lru_cache(maxsize=4096)
def _robot_json(robot: RobotSpec) -> str:
    return _dumps(_robot_canonical(robot))


@dataclass(frozen=True)
class Legs:
    """The legs of a mission besides its coverage (a task's ``launch_and_return``). Every robot
    that flies a plan (an idle robot never launches) first climbs vertically to ``altitude_m`` at
    its start when it is aerial, then flies its plan, then flies back from its last waypoint to its
    start (the executor: a Reeds-Shepp path and the time-optimal speed profile, from rest facing
    the start) and, aerial, descends as it climbed. A vertical leg is flown at ``climb_mps`` from
    rest to rest under the executor's power model: it takes h / v_c and draws
    (P_idle + P_req + c_vel v_c^2) h / v_c + 2 c_acc v_c (the speed jumps to v_c and back to 0).
    The robot stays at its start's (x, y) meanwhile. Ground robots have no vertical leg."""

    altitude_m: float = 0.0
    climb_mps: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.altitude_m) and self.altitude_m >= 0.0):
            raise ValueError(f"altitude_m must be finite and >= 0, got {self.altitude_m!r}")
        if not (math.isfinite(self.climb_mps) and self.climb_mps > 0.0):
            raise ValueError(f"climb_mps must be positive and finite, got {self.climb_mps!r}")

    def canonical(self) -> dict:
        return {"altitude_m": float(self.altitude_m), "climb_mps": float(self.climb_mps)}

    def vertical(self, robot: RobotSpec) -> tuple[float, float]:
        """(time_s, energy_wh) of one vertical leg of ``robot`` (0, 0 for a ground robot). O(1).

        >>> from milpdesign.model.catalog import load_catalog
        >>> Legs(30.0, 2.0).vertical(load_catalog().robot_spec("aerial_m", "V1"))
        (15.0, 0.3661111111111111)
        """
        if robot.kind != "aerial" or self.altitude_m == 0.0:
            return 0.0, 0.0
        v = self.climb_mps
        time_s = self.altitude_m / v
        power_w = robot.p_idle_w + robot.p_req_w + robot.c_vel_ws2_per_m2 * v * v
        return time_s, (power_w * time_s + 2.0 * robot.c_acc_ws2_per_m * v) / 3600.0


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines one simulated run (a plain, hashable, picklable value).

    ``robots`` and ``starts_xy`` are in fleet order (one start per robot). ``world`` is the map
    including its hidden targets (only the evaluator reads them). ``coverage_target`` is set only
    for planners that stop at a coverage target (``simulation.planners.coverage_target``); it
    enters the key only when set, so other planners' keys do not depend on it; so does the
    planner's version (``simulation.planners.PLANNER_VERSIONS``, the heterogeneity-aware planners).
    """

    world: MapSpec
    planner: str
    robots: tuple[RobotSpec, ...]
    starts_xy: tuple[tuple[float, float], ...]
    cell_m: float = 2.0
    dt_s: float = 1.0
    ds_m: float = 1.0
    seed: int = 0
    coverage_target: float | None = None
    # A sampled mission (simulation.scenarios): execution perturbations flown on the plan of
    # ``starts_xy``. It enters the key only when set, so deterministic runs keep their keys.
    scenario: Scenario | None = None
    # The launch and return legs (a task's launch_and_return): flown only when set, and only then
    # in the key, so runs without them keep their keys.
    legs: Legs | None = None

    def __post_init__(self):
        if not self.robots:
            raise ValueError("a run needs at least one robot")
        if len(self.starts_xy) != len(self.robots):
            raise ValueError(f"{len(self.robots)} robots but {len(self.starts_xy)} start positions")
        for name in ("cell_m", "dt_s", "ds_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive and finite, got {value!r}")
        if int(self.seed) != self.seed:
            raise ValueError(f"seed must be an integer, got {self.seed!r}")
        if self.coverage_target is not None and not 0.0 < self.coverage_target <= 1.0:
            raise ValueError(f"coverage_target must be in (0, 1], got {self.coverage_target!r}")
        if self.legs is not None and self.scenario is not None:
            raise ValueError("launch and return legs are flown on nominal runs only, not with a scenario")
        if self.scenario is not None and len(self.scenario.speed_factors) != len(self.robots):
            raise ValueError(f"scenario {self.scenario.index} perturbs {len(self.scenario.speed_factors)} robots, "
                             f"the run has {len(self.robots)}")

    @classmethod
    def build(cls, world: MapSpec, planner: str, robots: Sequence[RobotSpec], starts_xy=None, *,
              cell_m: float = 2.0, dt_s: float = 1.0, ds_m: float = 1.0, seed: int = 0,
              coverage_target: float | None = None, scenario: Scenario | None = None,
              legs: Legs | None = None) -> RunSpec:
        """A spec from lists; ``starts_xy`` defaults to :func:`simulation.model.default_starts_xy`."""
        robots = tuple(robots)
        if starts_xy is None:
            starts_xy = default_starts_xy(world, len(robots))
        starts = tuple((float(x), float(y)) for x, y in starts_xy)
        target = None if coverage_target is None else float(coverage_target)
        return cls(world, planner, robots, starts, float(cell_m), float(dt_s), float(ds_m), int(seed), target,
                   scenario, legs)

    def canonical(self) -> dict:
        """The JSON-ready content the key hashes: numbers as floats, robots as field dicts."""
        content = self._scalar_content()
        content["map"] = dict(_canonical_map(self.world))
        content["robots"] = [dict(_robot_canonical(r)) for r in self.robots]
        return content

    def _scalar_content(self) -> dict:
        """:meth:`canonical` without the map and the robots."""
        content = {
            "simulation_version": SIMULATION_VERSION,
            "planner": self.planner,
            "starts_xy": [_floats(xy) for xy in self.starts_xy],
            "cell_m": float(self.cell_m), "dt_s": float(self.dt_s), "ds_m": float(self.ds_m),
            "seed": int(self.seed),
        }
        if self.coverage_target is not None:
            content["coverage_target"] = float(self.coverage_target)
        if self.planner in PLANNER_VERSIONS:
            content["planner_version"] = PLANNER_VERSIONS[self.planner]
        if self.planner in POLYGON_PLANNER_VERSIONS and not self.world.is_rectangle:
            content["polygon_planner_version"] = POLYGON_PLANNER_VERSIONS[self.planner]
        if self.scenario is not None:
            content["scenario"] = self.scenario.canonical()
        if self.legs is not None:
            content["legs"] = self.legs.canonical()
        return content

    def canonical_json(self) -> str:
        """Sorted keys, no whitespace, shortest round-trip float repr: byte-stable across runs.

        Equal to ``json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))``, built
        from fragments cached per RobotSpec and MapSpec (a study repeats a few robots and maps
        thousands of times; the map and robot dicts are not rebuilt for it)."""
        content = self._scalar_content()
        content["map"] = _map_json(self.world)
        content["robots"] = "[" + ",".join(_robot_json(r) for r in self.robots) + "]"
        return "{" + ",".join(f"{_dumps(name)}:{content[name] if name in ('map', 'robots') else _dumps(content[name])}"
                              for name in sorted(content)) + "}"

    @functools.cached_property
    def key(self) -> str:
        """SHA-256 (hex) of :meth:`canonical_json`, computed once per instance. O(size of the spec)."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()

    @functools.cached_property
    def plan_key(self) -> str:
        """SHA-256 of what the planner reads (map geometry without the hidden targets, planner and
        its version, robots, starts, seed, coverage target): runs with equal plan keys fly the same
        plan, so a scenario that perturbs execution only, or launch and return legs, reuse the
        nominal run's plan."""
        content = self.canonical()
        content["map"] = dict(content["map"], targets_xy=[])
        for name in ("cell_m", "dt_s", "ds_m", "scenario", "legs"):
            content.pop(name, None)
        return hashlib.sha256(_dumps(content).encode()).hexdigest()


# --------------------------------------------------------------------------------------------
# Energy curves
# --------------------------------------------------------------------------------------------
def simplify_energy_curve(t_s, energy_wh, *, rtol: float = ENERGY_RTOL,
                          atol_wh: float = ENERGY_ATOL_WH) -> tuple[np.ndarray, np.ndarray]:
    """Knots of a piecewise-linear curve within ``rtol * E + atol_wh`` of every sample.

    Dyadic refinement: start from the two end samples; while some sample is off its
    interpolant by more than its tolerance, split every knot interval holding such a sample at
    its middle sample. An interval of adjacent samples reproduces the original exactly, so this
    terminates, and the bound holds on exit by construction. O(n log n) per round for n samples,
    O(log n) rounds, in the compiled :func:`simulation.kernels.energy_curve.dyadic_knots`. The
    knots are within ~1.5x of a greedy maximal-chord simplification.

    >>> t = np.arange(0.0, 101.0); e = 2.0 * t   # constant power: two knots suffice
    >>> [a.tolist() for a in simplify_energy_curve(t, e)]
    [[0.0, 100.0], [0.0, 200.0]]
    """
    t = np.asarray(t_s, float)
    e = np.asarray(energy_wh, float)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(f"time and energy arrays must be 1-D of one length, got {t.shape} and {e.shape}")
    if len(t) <= 2:
        return t.copy(), e.copy()
    if np.any(t[1:] < t[:-1]):  # the kernel walks the knots forward in time
        raise ValueError("time must be non-decreasing")
    from simulation.kernels.energy_curve import dyadic_knots  # numba: loaded only when simulating

    knots = dyadic_knots(np.ascontiguousarray(t), np.ascontiguousarray(e), rtol * np.abs(e) + atol_wh)
    return t[knots], e[knots]


@dataclass(eq=False)
class RobotRun:
    """One robot of a run: what the design table needs, without the full trajectory."""

    robot_type: str
    variant: str
    n_waypoints: int
    duration_s: float
    energy_t_s: np.ndarray  # knots of the cumulative energy curve (first 0, last duration_s)
    energy_wh: np.ndarray

    @property
    def final_energy_wh(self) -> float:
        return float(self.energy_wh[-1]) if len(self.energy_wh) else 0.0

    def energy_at_wh(self, tau_s: float) -> float:
        """Energy drawn up to ``min(tau_s, duration_s)`` (the robot stops when its trajectory
        ends); ``tau_s = inf`` gives the whole trajectory's energy. O(log knots)."""
        if not len(self.energy_t_s):
            return 0.0
        if tau_s >= self.duration_s:
            return self.final_energy_wh
        return float(np.interp(max(tau_s, 0.0), self.energy_t_s, self.energy_wh))


# --------------------------------------------------------------------------------------------
# Run result
# --------------------------------------------------------------------------------------------
@dataclass(eq=False)
class RunResult:
    """Outcome of one run. ``runtimes_s`` maps each stage (planner, executor, evaluator) to
    elapsed seconds; ``total_s`` is the whole run's elapsed time including setup and ``cpu_s``
    its process CPU time (the two differ when other processes compete for the cores). Failed
    runs have ``error`` set (the traceback's last line) and no robots or evaluation.
    """

    key: str
    status: str  # "ok" | "failed"
    planner: str
    map_name: str
    robots: tuple[RobotRun, ...] = ()
    evaluation: Evaluation | None = None
    runtimes_s: dict = field(default_factory=lambda: {s: 0.0 for s in STAGES})
    total_s: float = 0.0
    cpu_s: float = 0.0
    notes: str = ""
    error: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    # Plain-data view for storage: a JSON-safe dict plus named float64 arrays.
    def to_record(self) -> tuple[dict, dict]:
        meta = {"key": self.key, "status": self.status, "planner": self.planner, "map_name": self.map_name,
                "runtimes_s": {k: float(v) for k, v in self.runtimes_s.items()}, "total_s": float(self.total_s),
                "cpu_s": float(self.cpu_s), "notes": self.notes, "error": self.error,
                "robots": [{"robot_type": r.robot_type, "variant": r.variant, "n_waypoints": int(r.n_waypoints),
                            "duration_s": float(r.duration_s)} for r in self.robots],
                "final_coverage": None if self.evaluation is None else float(self.evaluation.final_coverage)}
        arrays = {}
        for i, r in enumerate(self.robots):
            arrays[f"energy_t_s.{i}"] = np.asarray(r.energy_t_s, float)
            arrays[f"energy_wh.{i}"] = np.asarray(r.energy_wh, float)
        if self.evaluation is not None:
            ev = self.evaluation
            arrays["coverage_fractions"] = np.asarray(ev.coverage_fractions, float)
            arrays["coverage_times_s"] = np.asarray(ev.coverage_times_s, float)
            arrays["exposure_t_s"] = np.asarray(ev.exposure_t_s, float)
            arrays["exposure"] = np.asarray(ev.exposure, float).reshape(-1, len(ev.exposure_t_s))
        return meta, arrays

    @classmethod
    def from_record(cls, meta: dict, arrays: dict) -> RunResult:
        robots = tuple(RobotRun(r["robot_type"], r["variant"], r["n_waypoints"], r["duration_s"],
                                arrays[f"energy_t_s.{i}"], arrays[f"energy_wh.{i}"])
                       for i, r in enumerate(meta["robots"]))
        evaluation = None
        if meta.get("final_coverage") is not None:
            evaluation = Evaluation(arrays["coverage_fractions"], arrays["coverage_times_s"], meta["final_coverage"],
                                    arrays["exposure_t_s"], arrays["exposure"])
        return cls(key=meta["key"], status=meta["status"], planner=meta["planner"], map_name=meta["map_name"],
                   robots=robots, evaluation=evaluation, runtimes_s=dict(meta["runtimes_s"]),
                   total_s=meta["total_s"], cpu_s=meta.get("cpu_s", 0.0), notes=meta["notes"], error=meta["error"])


def error_line(exc: BaseException) -> str:
    """The last line of the traceback: ``"ValueError: bad thing"``."""
    return traceback.format_exception_only(type(exc), exc)[-1].strip()


def failed_result(spec: RunSpec, error: str, **partial) -> RunResult:
    return RunResult(key=spec.key, status="failed", planner=spec.planner, map_name=spec.world.name,
                     error=error, **partial)


PLAN_MEMO_SIZE = 4  # plans kept per process: the runs of one plan arrive together (study order)
_plans: dict = {}  # plan key -> Plan, most recent last


def plan_run(spec: RunSpec) -> Plan:
    """The planner stage of a run: one waypoint array per robot (checked). Plans are deterministic
    in :attr:`RunSpec.plan_key`, so the last ``PLAN_MEMO_SIZE`` plans of this process are reused:
    the scenarios of a run that only perturb execution skip the planner (the plan is read, never
    modified, by the stages after it)."""
    plan = _plans.pop(spec.plan_key, None)
    if plan is None:
        plan = _make_plan(spec)
    _plans[spec.plan_key] = plan
    while len(_plans) > PLAN_MEMO_SIZE:
        del _plans[next(iter(_plans))]
    return plan


def _make_plan(spec: RunSpec) -> Plan:
    from simulation.planners import get_planner
    options = {} if spec.coverage_target is None else {"coverage_target": spec.coverage_target}
    plan = get_planner(spec.planner)(list(spec.robots), spec.world, list(spec.starts_xy), spec.seed, **options)
    if len(plan.waypoints) != len(spec.robots):
        raise ValueError(f"planner {spec.planner} returned {len(plan.waypoints)} waypoint arrays "
                         f"for {len(spec.robots)} robots")
    return plan


def execute_plan(spec: RunSpec, plan: Plan) -> list[Trajectory]:
    """The executor stage of a run: every robot's trajectory, in fleet order (deterministic, so
    the same spec gives the same trajectories the stored run was scored on)."""
    return fly_plan(spec, plan).trajectories


def fly_plan(spec: RunSpec, plan: Plan) -> Flight:
    """The executor stage with what it flew: trajectories, waypoints given per robot and notes.
    A scenario with ``replan`` set re-plans the survivors at each failure
    (:func:`simulation.planners.replan.fly_with_replanning`); otherwise each failed robot just
    stops (:func:`perturb_trajectories`)."""
    from simulation.executor import execute
    from simulation.planners.replan import Flight, fly_with_replanning
    flown = perturbed_robots(spec)
    trajectories = [execute(robot, start_xy, np.asarray(wp, float).reshape(-1, 2), ds_m=spec.ds_m, world=spec.world)
                    for robot, start_xy, wp in zip(flown, plan.launch_points(spec.starts_xy), plan.waypoints)]
    waypoints = [len(wp) for wp in plan.waypoints]
    scenario = spec.scenario
    if scenario is None:
        if spec.legs is not None:
            trajectories = [fly_legs(robot, start_xy, traj, spec.legs, ds_m=spec.ds_m, world=spec.world)
                            for robot, start_xy, traj in zip(flown, plan.launch_points(spec.starts_xy),
                                                             trajectories, strict=True)]
        return Flight(trajectories, waypoints, [])
    if not (scenario.replan and len(spec.robots) > 1):
        return Flight(perturb_trajectories(scenario, trajectories), waypoints, [])
    powered = [dataclasses.replace(t, energy_wh=t.energy_wh * p) if p != 1.0 else t
               for t, p in zip(trajectories, scenario.power_factors, strict=True)]
    return fly_with_replanning(spec.planner, spec.world, spec.robots, flown, powered, waypoints,
                               scenario.power_factors, scenario.dropout_s, cell_m=spec.cell_m, ds_m=spec.ds_m,
                               seed=spec.seed, coverage_target=spec.coverage_target)


def _hover(x_m: float, y_m: float, heading_rad: float, time_s: float, energy_wh: float) -> Trajectory:
    """Two samples at (x, y) ``time_s`` apart drawing ``energy_wh``: a vertical leg seen from above."""
    def pair(a, b):
        return np.array([a, b], dtype=float)
    return Trajectory(pair(0.0, time_s), pair(x_m, x_m), pair(y_m, y_m), pair(heading_rad, heading_rad),
                      pair(0.0, 0.0), pair(0.0, 0.0), pair(0.0, energy_wh))


def fly_legs(robot: RobotSpec, start_xy, traj: Trajectory, legs: Legs, *, ds_m: float,
             world: MapSpec | None = None) -> Trajectory:
    """``traj`` (a robot's plan flown from ``start_xy``) with the climb before it and the return
    and descent after it (:class:`Legs`); a one-sample trajectory (an idle robot) as it is.
    O(samples of the return)."""
    from simulation.executor import execute
    from simulation.planners.replan import continued
    if len(traj.t_s) <= 1:
        return traj
    up_s, up_wh = legs.vertical(robot)
    x0, y0 = float(start_xy[0]), float(start_xy[1])
    if up_s > 0.0:
        traj = continued(_hover(x0, y0, float(traj.heading_rad[0]), up_s, up_wh), traj, up_s)
    end = (float(traj.x_m[-1]), float(traj.y_m[-1]))
    back = execute(robot, end, np.array([[x0, y0]]), ds_m=ds_m, world=world)
    traj = continued(traj, back, traj.duration_s)
    if up_s > 0.0:
        traj = continued(traj, _hover(x0, y0, float(traj.heading_rad[-1]), up_s, up_wh), traj.duration_s)
    return traj


def perturbed_robots(spec: RunSpec) -> tuple[RobotSpec, ...]:
    """The robots as they fly: the scenario's speed factor scales each top speed (the plan, made
    with the catalog's speeds, is unchanged); the spec's own robots without a scenario."""
    if spec.scenario is None:
        return spec.robots
    return tuple(dataclasses.replace(r, v_max_mps=r.v_max_mps * f) if f != 1.0 else r
                 for r, f in zip(spec.robots, spec.scenario.speed_factors))


def perturb_trajectories(scenario: Scenario, trajectories: list[Trajectory]) -> list[Trajectory]:
    """Each robot's energy draw scaled by its power factor (the same motion costs more), then its
    trajectory cut at its dropout time (the robot stops there and covers nothing after; the
    others fly on as planned, no replanning)."""
    from simulation.executor import truncate
    out = []
    for traj, power, dropout_s in zip(trajectories, scenario.power_factors, scenario.dropout_s):
        if power != 1.0:
            traj = dataclasses.replace(traj, energy_wh=traj.energy_wh * power)
        out.append(truncate(traj, dropout_s) if dropout_s < traj.duration_s else traj)
    return out


def simulate(spec: RunSpec) -> RunResult:
    """Plan, execute every robot's waypoints, evaluate; time each stage. Never raises on a bad
    run: the result is then ``status="failed"`` with the error line and stage times so far.

    Cost: the sum of the three stages plus the energy-curve simplification (O(n log^2 n) per robot
    for n samples, :func:`simplify_energy_curve`); measured per stage: docs/performance.md.
    """
    from simulation.evaluator import evaluate

    start, cpu_start = time.perf_counter(), time.process_time()
    runtimes = {s: 0.0 for s in STAGES}
    notes = ""
    try:
        tic = time.perf_counter()
        try:
            plan = plan_run(spec)
        finally:
            runtimes["planner"] = time.perf_counter() - tic
        notes = plan.notes
        tic = time.perf_counter()
        try:
            flight = fly_plan(spec, plan)
        finally:
            runtimes["executor"] = time.perf_counter() - tic
        runtimes["planner"] += flight.replan_s  # the survivors' re-plans are planner time
        runtimes["executor"] -= flight.replan_s
        trajectories = flight.trajectories
        notes = "; ".join([plan.notes] * bool(plan.notes) + flight.notes)
        tic = time.perf_counter()
        try:
            evaluation = evaluate(spec.world, list(spec.robots), trajectories, cell_m=spec.cell_m, dt_s=spec.dt_s)
        finally:
            runtimes["evaluator"] = time.perf_counter() - tic
        robots = []
        for robot, n_waypoints, traj in zip(spec.robots, flight.waypoints, trajectories):
            knots_t, knots_e = simplify_energy_curve(traj.t_s, traj.energy_wh)
            robots.append(RobotRun(robot.robot_type, robot.variant, int(n_waypoints), traj.duration_s,
                                   knots_t, knots_e))
    except Exception as exc:  # a failed run is data, not a crash of the batch
        return failed_result(spec, error_line(exc), runtimes_s=runtimes, notes=notes,
                             total_s=time.perf_counter() - start, cpu_s=time.process_time() - cpu_start)
    return RunResult(key=spec.key, status="ok", planner=spec.planner, map_name=spec.world.name,
                     robots=tuple(robots), evaluation=evaluation, runtimes_s=runtimes,
                     total_s=time.perf_counter() - start, cpu_s=time.process_time() - cpu_start, notes=notes)
