"""Executor: waypoints of one robot -> a dynamically feasible, timed trajectory with its energy.

Pipeline (paper Sec. 6, "Executor Details"; power model eq. (instant_power_calculation)):

1. Poses. The robot starts at ``start_xy`` heading towards its first waypoint. At a waypoint the
   heading is the bisector of the incoming and outgoing directions (the incoming direction at
   the last waypoint; the incoming one again when the path reverses exactly, which gives a
   straight reverse out of the waypoint). Why the bisector: it splits each turn evenly before
   and after the waypoint, so the path hugs the waypoint polyline symmetrically and a reversed
   waypoint list gives the same path reversed. The alternative "towards the next waypoint"
   rule puts the whole turn before the waypoint; on the benchmark's lawnmower and on random
   waypoints the bisector gives the shorter mission (benchmarks/bench_executor.py compares the
   two; docs/performance.md). Consecutive duplicate points are dropped.
   Before that, waypoints within ``merge_tolerance_m`` (default 2 % of the sensing radius) of the
   polyline through their neighbours are merged (Douglas-Peucker). Why: a shortest Reeds-Shepp
   path turns only at the minimum radius, so a heading change of even 0.1 degrees puts a
   min-radius arc at the waypoint and the speed limit there drops to min(sqrt(a_lat r), w r)
   (1 m/s for the medium aerial robot). Planners that place lanes of cells along a slanted region
   edge (AGD) or simplify a curve (MRTA) would otherwise stop at every waypoint of a nearly
   straight lane. Merging moves the path by at most the tolerance, a sliver of the swath; the
   evaluator scores the trajectory actually flown. This is a deviation from "join every pair of
   consecutive waypoints"; ``merge_tolerance_m=0`` restores it.
2. Geometry: shortest Reeds-Shepp paths of radius ``r_turn_m`` between consecutive poses,
   sampled at most ``ds_m`` apart (simulation.reeds_shepp.sample_chain).
3. Speed: minimum-time profile under v_max, lateral acceleration, turn rate, a_lon, and
   v = 0 at the start, the end and every cusp (simulation.speed_profile), with the points where
   the acceleration switches inside an interval inserted as samples, so the profile is the exact
   continuous optimum on the path and the acceleration is constant between samples.
4. Time and energy at constant acceleration per interval: dt = 2 ds / (v_i + v_{i+1}) and
   E = sum of dt * (P_idle + P_req) + c_vel * dt * (v_i^2 + v_i v_{i+1} + v_{i+1}^2) / 3
   + c_acc * |v_{i+1} - v_i|, the exact integral of
   P(t) = P_idle + P_req + c_vel v^2 + c_acc |a| when v is linear in t.

5. Blocked areas (polygon maps, ``world=``): links crossing a no-go zone that blocks the robot's
   kind (or a hole, for ground robots) become shortest paths around it, checked on the samples
   (see ``execute``).

Trajectory conventions: ``v_mps`` is signed (negative in reverse); ``a_mps2`` at sample i is the
constant d(v_mps)/dt on the interval from sample i to i+1, and 0 at the last sample (at rest);
``heading_rad`` is continuous (unwrapped); samples are at most ``ds_m`` apart along the path.

Example:
    >>> import numpy as np
    >>> from milpdesign.model.catalog import load_catalog
    >>> robot = load_catalog().robot_spec  # (type, variant) -> RobotSpec
    >>> traj = execute(robot("ground", "V1"), (0.0, 0.0), np.array([[100.0, 0.0]]))
    >>> round(traj.duration_s, 6)  # 5 s up to 5 m/s, 75 m cruise (15 s), 5 s down
    25.0
"""
from __future__ import annotations

import numpy as np

from simulation.avoidance import first_blocked_sample, route_waypoints
from simulation.geometry import blocked_area
from simulation.model import MapSpec, RobotSpec, Trajectory
from simulation.reeds_shepp import sample_chain
from simulation.speed_profile import BACKENDS, max_speed_sq_profile, speed_limit_sq

HEADING_RULES = ("bisector", "towards_next")
MERGE_TOLERANCE_FRACTION = 0.02  # of the sensing radius: the default waypoint-merge tolerance
CLEARANCE_TURNS = 2.0  # initial detour clearance around blocked areas, in turning radii (+ 1 m)
CLEARANCE_RETRIES = 3  # clearance doublings before a run that still enters a blocked area fails


def waypoint_poses(start_xy: tuple[float, float], waypoints: np.ndarray,
                   heading_rule: str = "bisector") -> np.ndarray:
    """Poses (K, 3) of the start and of the waypoints, consecutive duplicates removed.

    ``heading_rule``: "bisector" (default, see the module docstring) or "towards_next".
    Returns a single pose (heading 0) when every waypoint coincides with the start.
    """
    if heading_rule not in HEADING_RULES:
        raise ValueError(f"unknown heading rule {heading_rule!r}; known: {', '.join(HEADING_RULES)}")
    from simulation.kernels.executor import waypoint_poses as kernel
    points = np.vstack([np.asarray(start_xy, dtype=float).reshape(1, 2),
                        np.asarray(waypoints, dtype=float).reshape(-1, 2)])
    return kernel(points, heading_rule == "towards_next")


def merge_collinear(start_xy: tuple[float, float], waypoints: np.ndarray, tolerance_m: float) -> np.ndarray:
    """Waypoints without the nearly collinear ones: each dropped point lies within ``tolerance_m``
    of the straight segment that replaces it, and the path turns by less than 90 degrees there.

    Greedy sleeve: from the last kept point, extend the segment as far along the waypoints as
    every skipped point stays within the tolerance. Turns of 90 degrees or more (a lane end, a
    path doubling back on itself) are always kept, so revisits and cusps survive, which plain
    Douglas-Peucker would drop when the return leg lies on the outgoing one. The start and the last
    waypoint stay. O(k m) for k waypoints and runs of m merged points, compiled
    (simulation.kernels.executor), with :func:`_within_sleeve` judging the windows too close to call.

    >>> merge_collinear((0.0, 0.0), np.array([[5.0, 0.01], [10.0, 0.0], [10.0, 10.0]]), 0.1).tolist()
    [[10.0, 0.0], [10.0, 10.0]]
    >>> merge_collinear((0.0, 0.0), np.array([[30.0, 0.0], [20.0, 0.0], [40.0, 0.0]]), 0.1).tolist()
    [[30.0, 0.0], [20.0, 0.0], [40.0, 0.0]]
    """
    if tolerance_m <= 0.0 or len(waypoints) < 2:
        return waypoints
    points = np.vstack([np.asarray(start_xy, dtype=float).reshape(1, 2), waypoints])
    step = np.diff(points, axis=0)
    sharp = np.zeros(len(points), dtype=bool)
    sharp[1:-1] = np.einsum("ij,ij->i", step[:-1], step[1:]) <= 0.0  # turns of >= 90 degrees
    from simulation.kernels.executor import merge_collinear as kernel
    kept = np.empty(len(points), dtype=np.int64)
    n_kept, anchor, end, verdict = 0, 0, -1, -1
    while True:  # the kernel asks for _within_sleeve's verdict on the windows it cannot call itself
        n_kept, anchor, end, done = kernel(points, sharp, float(tolerance_m), kept, n_kept, anchor, end, verdict)
        if done:
            return points[kept[:n_kept]]
        verdict = int(_within_sleeve(points[anchor:end + 2], tolerance_m))


def _within_sleeve(points: np.ndarray, tolerance_m: float) -> bool:
    """Whether every interior point lies within ``tolerance_m`` of the segment first -> last."""
    a, b = points[0], points[-1]
    ab = b - a
    length_sq = float(ab @ ab)
    if length_sq == 0.0:
        return False
    s = np.clip((points[1:-1] - a) @ ab / length_sq, 0.0, 1.0)
    gap = points[1:-1] - (a + s[:, None] * ab)
    return bool(np.all(np.einsum("ij,ij->i", gap, gap) <= tolerance_m * tolerance_m))


def _check_inputs(robot: RobotSpec, waypoints: np.ndarray, backend: str, ds_m: float) -> np.ndarray:
    waypoints = np.asarray(waypoints, dtype=float)
    if waypoints.size == 0:
        return waypoints.reshape(0, 2)
    if waypoints.ndim != 2 or waypoints.shape[1] != 2:
        raise ValueError(f"waypoints must be a (k, 2) array, got shape {waypoints.shape}")
    if not np.isfinite(waypoints).all():
        raise ValueError("waypoints contain non-finite coordinates")
    if backend not in BACKENDS:
        raise ValueError(f"unknown speed-profile backend {backend!r}; known: {', '.join(BACKENDS)}")
    if not ds_m > 0.0:
        raise ValueError(f"ds_m must be positive, got {ds_m}")
    for name in ("v_max_mps", "a_lat_max_mps2", "a_lon_max_mps2", "r_turn_m", "turn_rate_max_radps"):
        if not getattr(robot, name) > 0.0:
            raise ValueError(f"robot {robot.label}: {name} must be positive, got {getattr(robot, name)}")
    return waypoints


class BlockedZoneError(ValueError):
    """A trajectory enters an area its robot's kind may not enter (the run is recorded as failed)."""


def execute(robot: RobotSpec, start_xy: tuple[float, float], waypoints: np.ndarray, *,
            backend: str = "forward_backward", ds_m: float = 1.0,
            heading_rule: str = "bisector", merge_tolerance_m: float | None = None,
            world: MapSpec | None = None) -> Trajectory:
    """Minimum-time Reeds-Shepp trajectory through ``waypoints`` (k, 2) from ``start_xy``.

    With ``world`` (a map with no-go zones, or holes for a ground robot), links that would cross
    what blocks the robot's kind are first replaced by shortest paths around it
    (:func:`simulation.avoidance.route_waypoints`, clearance ``CLEARANCE_TURNS`` turning radii
    plus 1 m), and the samples are checked; if one still lies inside, the clearance doubles, up
    to ``CLEARANCE_RETRIES`` times, and then BlockedZoneError names the time and place.

    Empty waypoints (or all equal to the start) give a one-sample trajectory at the start with
    zero duration and energy. ``backend``: "forward_backward" (default, exact, fastest) or
    "casadi" (IPOPT reference). ``heading_rule``: see waypoint_poses. ``merge_tolerance_m``: see
    merge_collinear (None: MERGE_TOLERANCE_FRACTION of the sensing radius; 0: keep all). Complexity O(k + L / ds_m)
    for a path of length L (compiled loops in simulation.kernels.executor and .reeds_shepp;
    measured: benchmarks/bench_executor.py).
    """
    waypoints = _check_inputs(robot, waypoints, backend, ds_m)
    if world is not None and not world.is_rectangle and not blocked_area(world, robot.kind).is_empty:
        return _execute_avoiding(robot, start_xy, waypoints, world, backend=backend, ds_m=ds_m,
                                 heading_rule=heading_rule, merge_tolerance_m=merge_tolerance_m)
    if merge_tolerance_m is None:
        merge_tolerance_m = MERGE_TOLERANCE_FRACTION * robot.sensing_radius_m
    poses = waypoint_poses(start_xy, merge_collinear(start_xy, waypoints, merge_tolerance_m), heading_rule)
    if len(poses) == 1:
        x, y = float(start_xy[0]), float(start_xy[1])
        one = lambda value: np.array([value], dtype=float)  # noqa: E731
        return Trajectory(one(0.0), one(x), one(y), one(poses[0, 2]), one(0.0), one(0.0), one(0.0))

    path = sample_chain(poses, robot.r_turn_m, ds_m)
    from simulation.kernels.executor import max_speed_sq, timed_trajectory
    limits = (float(robot.v_max_mps ** 2), float(robot.a_lat_max_mps2), float(robot.turn_rate_max_radps))
    if backend == "forward_backward":
        b = max_speed_sq(path.kappa_abs_per_m, path.interval_m, path.stop, *limits, float(robot.a_lon_max_mps2))
    else:
        b_max = speed_limit_sq(path.kappa_abs_per_m, robot.v_max_mps, *limits[1:])
        b_max[path.stop] = 0.0
        b = max_speed_sq_profile(path.interval_m, b_max, robot.a_lon_max_mps2, backend)
    return Trajectory(*timed_trajectory(
        path.x_m, path.y_m, path.heading_rad, path.kappa_abs_per_m, path.interval_m, path.curvature_per_m, path.gear,
        path.stop, np.ascontiguousarray(b, dtype=float), *limits, float(robot.a_lon_max_mps2),
        float(robot.p_idle_w + robot.p_req_w), float(robot.c_vel_ws2_per_m2), float(robot.c_acc_ws2_per_m)))


def detour_clearance_m(robot: RobotSpec) -> float:
    """The clearance of the first detours :func:`execute` tries around what blocks ``robot``."""
    return CLEARANCE_TURNS * robot.r_turn_m + 1.0


def _execute_avoiding(robot: RobotSpec, start_xy, waypoints: np.ndarray, world: MapSpec, **options) -> Trajectory:
    kind = robot.kind
    clearance_m = detour_clearance_m(robot)
    for _ in range(CLEARANCE_RETRIES + 1):
        routed = route_waypoints(world, kind, start_xy, waypoints, clearance_m)
        traj = execute(robot, start_xy, routed, **options)
        k = first_blocked_sample(world, kind, traj.x_m, traj.y_m)
        if k is None:
            return traj
        clearance_m *= 2.0
    raise BlockedZoneError(f"robot {robot.label} enters an area blocked for {kind} robots at t = {traj.t_s[k]:.1f} s, "
                           f"({traj.x_m[k]:.1f}, {traj.y_m[k]:.1f}) m")


def _interval_state(traj: Trajectory, tau_s: float) -> tuple[int, float]:
    """Index i of the interval [t_i, t_{i+1}) holding tau (0 < tau < duration) and tau - t_i."""
    i = int(np.searchsorted(traj.t_s, tau_s, side="right")) - 1
    return i, tau_s - float(traj.t_s[i])


def _check_tau(tau_s: float) -> None:
    if not tau_s >= 0.0:
        raise ValueError(f"tau_s must be a non-negative time, got {tau_s}")


def energy_at_wh(traj: Trajectory, tau_s: float) -> float:
    """Energy drawn up to min(tau, duration), in Wh.

    A robot that has finished its trajectory powers down, so the energy stays at its final
    value after the duration (it does not keep paying idle power while waiting). Between samples
    the energy is interpolated linearly in time: exact while cruising; elsewhere it misses only
    the curvature of the c_vel v^2 term, at most c_vel a_lon^2 dt^3 / 12 (under 5 J for the
    catalog robots at ds = 1 m). Trajectory does not carry the power coefficients, so an exact
    split of an interval's energy is not available here.
    """
    _check_tau(tau_s)
    if tau_s >= traj.duration_s:
        return float(traj.energy_wh[-1])
    i, into_s = _interval_state(traj, tau_s)
    dt = traj.t_s[i + 1] - traj.t_s[i]
    return float(traj.energy_wh[i] + (traj.energy_wh[i + 1] - traj.energy_wh[i]) * into_s / dt)


def truncate(traj: Trajectory, tau_s: float) -> Trajectory:
    """The trajectory cut at tau: the robot stops there (samples up to tau, the last exactly at tau).

    The cut sample is exact in time, speed and pose: within an interval the acceleration is
    constant, so the arc length travelled is v_i d + a d^2 / 2 and the pose follows the
    interval's constant-curvature piece (recovered from the chord and heading change). The last
    sample keeps the speed and acceleration the robot had at tau; energy as in energy_at_wh.
    tau >= duration returns the trajectory unchanged.
    """
    _check_tau(tau_s)
    if tau_s >= traj.duration_s:
        return traj
    i, into_s = _interval_state(traj, tau_s)
    keep = slice(0, i + 1)
    fields = [traj.t_s[keep], traj.x_m[keep], traj.y_m[keep], traj.heading_rad[keep],
              traj.v_mps[keep], traj.a_mps2[keep], traj.energy_wh[keep]]
    if into_s == 0.0:
        return Trajectory(*[np.array(f) for f in fields])

    dt = traj.t_s[i + 1] - traj.t_s[i]
    v_i, v_j = traj.v_mps[i], traj.v_mps[i + 1]
    accel = (v_j - v_i) / dt
    fraction = (v_i * into_s + 0.5 * accel * into_s ** 2) / (0.5 * (v_i + v_j) * dt)
    turn = traj.heading_rad[i + 1] - traj.heading_rad[i]
    dx, dy = traj.x_m[i + 1] - traj.x_m[i], traj.y_m[i + 1] - traj.y_m[i]
    # Interval arc length from its chord: |chord| = |s| sinc(turn / 2); the displacement after a
    # fraction f is f s sinc(f turn / 2) along heading_i + f turn / 2, i.e. the chord rotated.
    scale = fraction * np.sinc(fraction * turn / (2.0 * np.pi)) / np.sinc(turn / (2.0 * np.pi))
    rotate = -0.5 * (1.0 - fraction) * turn
    c, s = np.cos(rotate), np.sin(rotate)
    cut = [tau_s, traj.x_m[i] + scale * (c * dx - s * dy), traj.y_m[i] + scale * (s * dx + c * dy),
           traj.heading_rad[i] + fraction * turn, v_i + accel * into_s, accel,
           energy_at_wh(traj, tau_s)]
    return Trajectory(*[np.append(f, value) for f, value in zip(fields, cut)])
