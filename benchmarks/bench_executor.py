"""Executor benchmark: `python benchmarks/bench_executor.py` (from the repo root).

Workload: a lawnmower over the 400 m x 800 m map for the medium aerial robot (aerial_m V1,
sensing radius 12 m): sweep rows 24 m apart, a waypoint every 12 m along a row, 1 105
waypoints, ~13.6 km. Prints the Reeds-Shepp geometry time (ours vs rsplan, the baseline),
each speed-profile backend (CasADi on a prefix of the samples, since IPOPT on the full path
takes minutes), their ratio and agreement, the sample count, total execute() time, and the
two waypoint heading rules side by side. Timings are the best of a few repeats (one core).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import itertools

from simulation.executor import execute, waypoint_poses
from simulation.optional import require
from simulation.reeds_shepp import sample_chain, shortest_paths
from simulation.speed_profile import interval_times_s, max_speed_sq_profile, speed_limit_sq
from tests.support.fleets import robot as catalog_robot

CASADI_PREFIX_SAMPLES = 2000


def lawnmower(width_m: float, height_m: float, radius_m: float) -> np.ndarray:
    """Boustrophedon rows 2 r apart, a waypoint every r along each row."""
    rows = []
    along = np.arange(radius_m, height_m - radius_m + 1e-9, radius_m)
    for k, x in enumerate(np.arange(radius_m, width_m, 2.0 * radius_m)):
        y = along if k % 2 == 0 else along[::-1]
        rows.append(np.column_stack([np.full_like(y, x), y]))
    return np.vstack(rows)


def best_time_s(function, repeats: int = 5) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    robot = catalog_robot("aerial_m", "V1")
    start_xy = (200.0, 0.0)
    waypoints = lawnmower(400.0, 800.0, robot.sensing_radius_m)
    poses = waypoint_poses(start_xy, waypoints)
    print(f"workload: {robot.label}, lawnmower 400 m x 800 m, {len(waypoints)} waypoints")

    t_rs = best_time_s(lambda: shortest_paths(poses[:-1], poses[1:], robot.r_turn_m))
    t_sample = best_time_s(lambda: sample_chain(poses, robot.r_turn_m, 1.0))
    rsplan = require("rsplan", "crosscheck")
    start = time.perf_counter()
    rsplan_length = sum(rsplan.path(tuple(a), tuple(b), robot.r_turn_m, 0.0, 1.0, length_tolerance=0).total_length
                        for a, b in itertools.pairwise(poses))
    t_rsplan = time.perf_counter() - start
    ours_length = float(shortest_paths(poses[:-1], poses[1:], robot.r_turn_m).total_length_m.sum())
    print(f"RS shortest paths ({len(poses) - 1} pairs): ours {t_rs * 1e3:8.2f} ms | rsplan {t_rsplan * 1e3:8.1f} ms"
          f" | ratio {t_rsplan / t_rs:6.0f}x | lengths {ours_length:.3f} m vs {rsplan_length:.3f} m")
    print(f"RS geometry + sampling at ds = 1 m:  {t_sample * 1e3:8.2f} ms")

    path = sample_chain(poses, robot.r_turn_m, 1.0)
    b_max = speed_limit_sq(path.kappa_abs_per_m, robot.v_max_mps, robot.a_lat_max_mps2, robot.turn_rate_max_radps)
    b_max[path.stop] = 0.0
    n = len(b_max)
    t_fb = best_time_s(lambda: max_speed_sq_profile(path.interval_m, b_max, robot.a_lon_max_mps2))
    print(f"samples: {n}, path length {path.length_m:.1f} m")
    print(f"speed profile forward_backward, all {n} samples: {t_fb * 1e3:8.3f} ms")

    m = min(CASADI_PREFIX_SAMPLES, n)
    prefix_int, prefix_max = path.interval_m[: m - 1], b_max[:m].copy()
    prefix_max[-1] = 0.0  # the prefix ends at rest
    t_fb_prefix = best_time_s(lambda: max_speed_sq_profile(prefix_int, prefix_max, robot.a_lon_max_mps2))
    b_fb = max_speed_sq_profile(prefix_int, prefix_max, robot.a_lon_max_mps2)
    time_fb = interval_times_s(prefix_int, np.sqrt(b_fb)).sum()
    for backend in ("casadi", "cvxpy"):
        start = time.perf_counter()
        b_convex = max_speed_sq_profile(prefix_int, prefix_max, robot.a_lon_max_mps2, backend=backend)
        t_convex = time.perf_counter() - start
        time_convex = interval_times_s(prefix_int, np.sqrt(b_convex)).sum()
        print(f"speed profile on a {m}-sample prefix: forward_backward {t_fb_prefix * 1e3:8.3f} ms | {backend} "
              f"{t_convex * 1e3:8.1f} ms | ratio {t_convex / t_fb_prefix:8.0f}x | traversal time "
              f"{time_fb:.3f} s vs {time_convex:.3f} s ({100 * (time_convex / time_fb - 1):+.4f} %)")

    t_exec = best_time_s(lambda: execute(robot, start_xy, waypoints))
    traj = execute(robot, start_xy, waypoints)
    print(f"execute() total (default backend): {t_exec * 1e3:8.2f} ms | trajectory samples {len(traj.t_s)}"
          f" | duration {traj.duration_s:.1f} s | energy {traj.energy_wh[-1]:.2f} Wh")

    rng = np.random.default_rng(0)
    random_waypoints = rng.uniform([0.0, 0.0], [400.0, 800.0], size=(300, 2))
    for name, wps in (("lawnmower", waypoints), ("300 random waypoints", random_waypoints)):
        runs = {rule: execute(robot, start_xy, wps, heading_rule=rule) for rule in ("bisector", "towards_next")}
        b, t = runs["bisector"], runs["towards_next"]
        print(f"heading rule, {name}: bisector {b.duration_s:.1f} s / {b.energy_wh[-1]:.1f} Wh | towards_next "
              f"{t.duration_s:.1f} s / {t.energy_wh[-1]:.1f} Wh | time ratio {t.duration_s / b.duration_s:.4f}")


if __name__ == "__main__":
    main()
