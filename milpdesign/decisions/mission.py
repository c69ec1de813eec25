"""Mission export: one design's executed paths as waypoint missions in longitude/latitude.

:func:`plan_mission` takes the study's own run of one planner x fleet on one map (the run its
design tables scored: :func:`milpdesign.decisions.trajectory.run_trajectories`), i.e. the executed
paths (waypoints joined by Reeds-Shepp curves, detours around what blocks each robot), and turns
each robot's path into a waypoint list an autopilot or a navigation stack can follow:

1. **Thinning** (:func:`thin_path`): Douglas-Peucker on the executed samples, with two rules added
   for a mission: a leg is accepted only when every sample it replaces lies within the tolerance
   of the leg (point-to-segment distance, so a Reeds-Shepp cusp where the path reverses is kept),
   and, for a robot that may not enter a blocked area (ground robots: holes and zones that block
   ground), only when the straight leg stays out of that area's interior (shrunk by 1 mm, as
   :mod:`simulation.avoidance` tests visibility). A leg failing either rule is split at its
   farthest sample. The waypoints are a subset of the executed samples.
2. **Budget** (:func:`fit_budget`): the smallest tolerance from ``tolerance_m`` up whose thinned
   path has at most ``max_waypoints`` waypoints (geometric growth, then bisection), so every robot's
   mission fits an autopilot's mission memory; the deviation actually reached is measured
   (max distance of an executed sample from its leg) and stated with the mission.
3. **Items** (aerial robots): MAVLink mission items as QGroundControl and ArduPilot/PX4 read them:
   NAV_TAKEOFF (22) at the launch point to ``altitude_m`` above home, DO_CHANGE_SPEED (178) with the
   planned ground speed (the executed path's top speed, that of its straight legs: the autopilot
   slows for turns itself, as the executor's time-optimal speed profile does), one NAV_WAYPOINT
   (16) per waypoint, and NAV_RETURN_TO_LAUNCH (20). Altitudes are relative to home
   (MAV_FRAME_GLOBAL_RELATIVE_ALT = 3). Each leg's mean executed speed and arrival time are kept
   with the waypoints (the CSV file) for a navigation stack that follows a timed list.

The return leg of RETURN_TO_LAUNCH and the climb are not part of the simulated run (the design's
time and energy end where its path ends). The file writers are in
:mod:`milpdesign.report.mission_files`. Coordinates go back to longitude/latitude through the map's
origin (:mod:`milpdesign.model.georef`); a map in plain metres (no origin) is refused.

Cost: one planner + executor run (as the trajectory export), then O(n log n) numpy work per robot
for n executed samples per thinning, times ~10-20 thinnings when the budget binds.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import shapely

from simulation.geometry import blocked_area
from simulation.model import MapSpec

from milpdesign.decisions.trajectory import RunTrajectories, run_trajectories
from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.fleet import Fleet
from milpdesign.model.georef import to_lonlat
from milpdesign.model.limits import MISSION_ALTITUDE
from milpdesign.model.study import Study

log = logging.getLogger(__name__)

# MAVLink MAV_CMD and MAV_FRAME values (common.xml)
NAV_WAYPOINT = 16
NAV_RETURN_TO_LAUNCH = 20
NAV_TAKEOFF = 22
DO_CHANGE_SPEED = 178
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
SPEED_TYPE_GROUND = 1  # DO_CHANGE_SPEED param1: ground speed

DEFAULT_ALTITUDE_M = 40.0
DEFAULT_MAX_WAYPOINTS = 500  # per robot; well inside ArduPilot's and PX4's mission storage
DEFAULT_TOLERANCE_M = 0.5  # the deviation the thinning starts from
_SHRINK_M = 1e-3  # a leg may run along a blocked area's edge, not into it


@dataclass(frozen=True)
class MissionItem:
    """One MAVLink mission item: command, frame and its seven parameters (param1-4, then latitude,
    longitude, altitude for navigation items; NaN = "no change", e.g. the yaw of a waypoint)."""

    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]


@dataclass
class RobotMission:
    """One robot's mission: the thinned waypoints (a subset of its executed samples) and their items."""

    index: int  # in fleet order
    robot_type: str
    variant: str
    kind: str  # aerial | ground
    launch_xy: tuple[float, float]
    executed_xy: np.ndarray  # (n, 2) every executed sample, map metres
    keep: np.ndarray  # indices of the waypoints among the executed samples (first 0, last n - 1)
    t_s: np.ndarray  # (k,) when the executed path reaches each waypoint
    leg_speed_mps: np.ndarray  # (k,) mean speed of the leg ending at each waypoint (0 for the first)
    reverse: np.ndarray  # (k,) whether that leg is driven in reverse (most of its samples)
    cruise_mps: float  # the executed path's top speed (its straight legs), to 0.01 m/s
    tolerance_m: float  # the thinning tolerance that met the budget
    max_deviation_m: float  # measured: the largest distance of an executed sample from its leg
    lonlat: np.ndarray  # (k, 2) the waypoints in WGS84 degrees
    launch_lonlat: tuple[float, float]
    items: list[MissionItem] = field(default_factory=list)  # aerial robots only

    @property
    def waypoints_xy(self) -> np.ndarray:
        return self.executed_xy[self.keep]

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1]) if len(self.t_s) else 0.0

    @property
    def length_m(self) -> float:
        return float(np.hypot(*np.diff(self.executed_xy, axis=0).T).sum())

    @property
    def aerial(self) -> bool:
        return self.kind == "aerial"


@dataclass
class Mission:
    """A design's missions on one map: one :class:`RobotMission` per robot, in fleet order."""

    study: str
    planner: str
    fleet: Fleet
    world: MapSpec
    run_key: str
    altitude_m: float
    max_waypoints: int
    robots: list[RobotMission]
    regions: list  # shapely geometry per robot in map metres (the planner's; may be empty)
    notes: str = ""

    def lonlat(self, xy) -> np.ndarray:
        """(n, 2) map metres -> (n, 2) WGS84 longitude, latitude."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        lon, lat = to_lonlat(self.world.origin, xy[:, 0], xy[:, 1])
        return np.column_stack([lon, lat])


# --------------------------------------------------------------------------------------------
# Thinning
# --------------------------------------------------------------------------------------------
def _segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of every point to the segment a-b (not the infinite line)."""
    ab = b - a
    length2 = float(ab @ ab)
    rel = points - a
    t = np.zeros(len(points)) if length2 == 0.0 else np.clip(rel @ ab / length2, 0.0, 1.0)
    return np.hypot(*(rel - t[:, None] * ab).T)


def thin_path(xy: np.ndarray, tolerance_m: float, blocked=None) -> tuple[np.ndarray, float]:
    """(kept indices, max deviation): Douglas-Peucker of the polyline ``xy`` at ``tolerance_m``,
    where a leg is also split when it meets ``blocked`` (a prepared shapely geometry the robot may
    not enter, already shrunk; None: no such rule). The first and last samples are always kept."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    n = len(xy)
    if n <= 2:
        return np.arange(n), 0.0
    keep = np.zeros(n, bool)
    keep[[0, n - 1]] = True
    deviation = 0.0
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        d = _segment_distances(xy[i + 1:j], xy[i], xy[j])
        k = int(np.argmax(d))
        split = d[k] > tolerance_m
        if not split and blocked is not None:
            split = bool(shapely.intersects(blocked, shapely.linestrings(xy[[i, j]])))
            k = k if d[k] > 0 else (j - i) // 2 - 1
        if split:
            m = i + 1 + k
            keep[m] = True
            stack += [(i, m), (m, j)]
        else:
            deviation = max(deviation, float(d[k]))
    return np.flatnonzero(keep), deviation


def fit_budget(xy: np.ndarray, max_waypoints: int, tolerance_m: float = DEFAULT_TOLERANCE_M,
               blocked=None) -> tuple[np.ndarray, float, float]:
    """(kept indices, tolerance, max deviation): the path thinned at the smallest tolerance from
    ``tolerance_m`` up (to 1 % by bisection) that keeps at most ``max_waypoints`` samples.

    Raises ValueError when even a tolerance as large as the path's extent needs more waypoints
    (possible only with ``blocked``: the legs that avoid it need their own waypoints)."""
    if max_waypoints < 2:
        raise ValueError(f"a waypoint budget needs at least 2 waypoints, got {max_waypoints}")
    keep, deviation = thin_path(xy, tolerance_m, blocked)
    if len(keep) <= max_waypoints:
        return keep, tolerance_m, deviation
    extent = float(np.ptp(xy, axis=0).max()) + 1.0
    low, high = tolerance_m, tolerance_m
    while True:
        high *= 2.0
        best = thin_path(xy, high, blocked)
        if len(best[0]) <= max_waypoints:
            break
        low = high
        if high > extent:
            raise ValueError(f"no tolerance thins the path to {max_waypoints} waypoints (it needs "
                             f"{len(best[0])} to avoid what blocks it)")
    while high - low > 0.01 * high:
        middle = 0.5 * (low + high)
        trial = thin_path(xy, middle, blocked)
        if len(trial[0]) <= max_waypoints:
            high, best = middle, trial
        else:
            low = middle
    return best[0], high, best[1]


def blocked_shrunk(world: MapSpec, kind: str):
    """The area robots of ``kind`` may not enter, shrunk by 1 mm and prepared (None when empty)."""
    area = blocked_area(world, kind)
    if area.is_empty:
        return None
    area = area.buffer(-_SHRINK_M, join_style="mitre")
    shapely.prepare(area)
    return area


# --------------------------------------------------------------------------------------------
# Mission items
# --------------------------------------------------------------------------------------------
def _legs(traj, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arrival time, mean speed and reverse flag of each leg ending at a kept sample."""
    t = np.asarray(traj.t_s, float)[keep]
    xy = np.column_stack([traj.x_m, traj.y_m])
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])[keep]
    dt = np.diff(t)
    speed = np.concatenate([[0.0], np.divide(np.diff(along), dt, out=np.zeros_like(dt), where=dt > 0)])
    v = np.asarray(traj.v_mps, float)
    reverse = np.zeros(len(keep), bool)
    for k in range(1, len(keep)):
        reverse[k] = np.mean(v[keep[k - 1] + 1:keep[k] + 1] < 0) > 0.5
    return t, speed, reverse


def mission_items(lonlat: np.ndarray, launch_lonlat, cruise_mps: float, altitude_m: float) -> list[MissionItem]:
    """Takeoff, the cruise speed, one NAV_WAYPOINT per waypoint after the launch point, return to launch."""
    nan = math.nan
    lon0, lat0 = launch_lonlat
    return [MissionItem(NAV_TAKEOFF, FRAME_GLOBAL_RELATIVE_ALT, (0.0, 0.0, 0.0, nan, lat0, lon0, altitude_m)),
            MissionItem(DO_CHANGE_SPEED, FRAME_MISSION, (SPEED_TYPE_GROUND, cruise_mps, -1.0, 0.0, 0.0, 0.0, 0.0)),
            *(MissionItem(NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT, (0.0, 0.0, 0.0, nan, float(lat), float(lon),
                                                                   altitude_m)) for lon, lat in lonlat[1:]),
            MissionItem(NAV_RETURN_TO_LAUNCH, FRAME_MISSION, (0.0,) * 7)]


def plan_mission(study: Study, catalog: Catalog, planner: str, fleet: Fleet, map_name: str | None = None, *,
                 altitude_m: float = DEFAULT_ALTITUDE_M, max_waypoints: int = DEFAULT_MAX_WAYPOINTS,
                 tolerance_m: float = DEFAULT_TOLERANCE_M, run: RunTrajectories | None = None,
                 force: bool = False) -> Mission:
    """The missions of ``planner`` x ``fleet`` on ``map_name`` (default: the first task map).

    Raises InputError for a map without a georeference (give its area as GeoJSON or KML in
    longitude/latitude, or name its ``crs``), bad export settings (``altitude_m`` in
    MISSION_ALTITUDE), or a fleet outside the study's design space unless ``force``
    (:meth:`~milpdesign.model.study.Study.check_fleet`). Logs a warning for each robot whose
    waypoint budget forced a tolerance above ``tolerance_m``, with the deviation reached."""
    if isinstance(altitude_m, bool) or not isinstance(altitude_m, (int, float)):
        raise InputError(study.path, f"the altitude above home must be a number of metres, got {altitude_m!r}",
                         field="--altitude-m")
    problem = MISSION_ALTITUDE.problem(altitude_m)
    if problem:
        raise InputError(study.path, f"the altitude above home {problem}", field="--altitude-m")
    if isinstance(max_waypoints, bool) or not isinstance(max_waypoints, int) or max_waypoints < 2:
        raise InputError(study.path, f"the waypoint budget must be an integer >= 2, got {max_waypoints!r}",
                         field="--max-waypoints")
    if not (math.isfinite(tolerance_m) and tolerance_m > 0):
        raise InputError(study.path, f"the tolerance must be a positive number of metres, got {tolerance_m!r}",
                         field="--tolerance-m")
    map_name = map_name or study.task_maps()[0]
    world = study.maps.get(map_name)
    if world is not None and world.origin is None:
        raise InputError(study.path, f"map {map_name!r} has no georeference (it is in plain metres): give its area "
                         "as geojson or kml in longitude/latitude, or name the crs of its metres", field="--map")
    study.check_fleet(catalog, fleet, force)
    run = run or run_trajectories(study, catalog, planner, fleet, map_name, force=force)
    world = run.spec.world
    mission = Mission(study.name, planner, fleet, world, run.spec.key, float(altitude_m), max_waypoints, [],
                      run.regions, run.notes)
    blocked = {}
    for index, (robot, traj, launch) in enumerate(zip(run.spec.robots, run.trajectories, run.launch_xy)):
        xy = np.column_stack([traj.x_m, traj.y_m])
        if robot.kind not in blocked:
            blocked[robot.kind] = blocked_shrunk(world, robot.kind)
        try:
            keep, tol, deviation = fit_budget(xy, max_waypoints, tolerance_m, blocked[robot.kind])
        except ValueError as exc:
            raise InputError(study.path, f"robot {index} ({robot.label}): {exc}", field="--max-waypoints") from None
        if tol > tolerance_m:
            log.warning("robot %d (%s): %d waypoints keep its mission within %.2f m of the executed path, not "
                        "%g m; raise --max-waypoints (%d) to follow the path closer", index, robot.label, len(keep),
                        deviation, tolerance_m, max_waypoints)
        t_s, speed, reverse = _legs(traj, keep)
        lonlat = mission.lonlat(xy[keep])
        launch_lonlat = tuple(float(v) for v in mission.lonlat([launch])[0])
        cruise = round(float(np.max(np.abs(traj.v_mps))), 2)
        rm = RobotMission(index, robot.robot_type, robot.variant, robot.kind, (float(launch[0]), float(launch[1])),
                          xy, keep, t_s, speed, reverse, cruise, tol, deviation, lonlat, launch_lonlat)
        if rm.aerial:
            rm.items = mission_items(lonlat, launch_lonlat, rm.cruise_mps, float(altitude_m))
        mission.robots.append(rm)
    return mission
