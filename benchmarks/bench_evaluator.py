"""Time simulation.evaluator.evaluate() on lawnmower runs over the paper's 400 m x 800 m map.

Baseline beside it: the shapely polygon union (exact_coverage_fraction) of the same swaths,
which gives the final coverage only, not coverage over time.

Cases:
  realistic  3 robots (aerial_m, ground, aerial_l), each a lawnmower over its own vertical strip
             with lanes 1.8 r apart, sampled 1 m apart, 5 targets;
  stress     9 robots (3 of each type), each a lawnmower over the whole map with lanes ~21 m
             apart (~15 km each, the brief's upper bound), 10 targets;
  wandering  9 robots on smooth 5 km random walks (ergodic-planner-like), 10 targets.
Lawnmower turns are semicircles flown at the lateral-acceleration limit.

Run: python benchmarks/bench_evaluator.py
"""
from __future__ import annotations

import sys
from functools import partial
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # tests/ helpers and the repo's packages

import time

import numpy as np

from simulation.evaluator import evaluate, exact_coverage_fraction, exposure_curves, first_visit_times_s
from simulation.model import MapSpec, Trajectory
from tests.support.fleets import robot

WIDTH_M, HEIGHT_M = 400.0, 800.0


def sampled(xy: np.ndarray, speed_mps: np.ndarray) -> Trajectory:
    """Trajectory through points ``xy`` (about 1 m apart) with the given speed at each point."""
    seg_m = np.hypot(*np.diff(xy, axis=0).T)
    t_s = np.concatenate([[0.0], np.cumsum(2 * seg_m / (speed_mps[:-1] + speed_mps[1:]))])
    z = np.zeros(len(xy))
    return Trajectory(t_s, xy[:, 0], xy[:, 1], z, speed_mps, z, z)


def lawnmower(x0_m: float, x1_m: float, lane_m: float, rob, phase_m: float = 0.0) -> Trajectory:
    """Vertical lanes from x0 to x1 at v_max, joined by semicircular turns (outside the lanes'
    ends) flown at the lateral-acceleration speed limit; sampled about 1 m apart."""
    lanes = np.arange(x0_m + phase_m, x1_m + 1e-9, lane_m)
    turn_speed_mps = min(rob.v_max_mps, np.sqrt(rob.a_lat_max_mps2 * lane_m / 2))
    points, speeds = [], []
    for i, x in enumerate(lanes):
        y = np.linspace(0.0, HEIGHT_M, int(HEIGHT_M) + 1)
        points.append(np.column_stack([np.full_like(y, x), y if i % 2 == 0 else y[::-1]]))
        speeds.append(np.full(len(y), rob.v_max_mps))
        if i + 1 < len(lanes):
            theta = np.linspace(np.pi, 0.0, max(3, int(np.pi * lane_m / 2)))[1:-1]
            cy, sign = (HEIGHT_M, 1.0) if i % 2 == 0 else (0.0, -1.0)
            points.append(np.column_stack([x + lane_m / 2 + lane_m / 2 * np.cos(theta),
                                           cy + sign * lane_m / 2 * np.sin(theta)]))
            speeds.append(np.full(len(theta), turn_speed_mps))
    return sampled(np.vstack(points), np.concatenate(speeds))


def wander(rng, rob, length_m: float) -> Trajectory:
    """A smooth random walk (ergodic-planner-like), reflected at the map edges, 1 m samples."""
    n = int(length_m)
    heading = np.cumsum(rng.normal(0.0, 0.05, n))
    xy = np.cumsum(np.column_stack([np.cos(heading), np.sin(heading)]), axis=0)
    xy += rng.uniform((0, 0), (WIDTH_M, HEIGHT_M))
    size = np.array([WIDTH_M, HEIGHT_M])
    xy = size - np.abs(np.mod(xy, 2 * size) - size)  # reflect into the map
    return sampled(xy, np.full(n, rob.v_max_mps))


def realistic(rng):
    robots = [robot("aerial_m"), robot("ground"), robot("aerial_l")]
    strip_m = WIDTH_M / len(robots)
    trajs = [lawnmower(i * strip_m, (i + 1) * strip_m, 1.8 * r.sensing_radius_m, r,
                       phase_m=0.9 * r.sensing_radius_m) for i, r in enumerate(robots)]
    return robots, trajs, 5


def stress(rng):
    robots = [robot(t) for t in ("aerial_m", "ground", "aerial_l") for _ in range(3)]
    trajs = [lawnmower(0.0, WIDTH_M, 21.0, r, phase_m=2.3 * i) for i, r in enumerate(robots)]
    return robots, trajs, 10


def wandering(rng):
    robots = [robot(t) for t in ("aerial_m", "ground", "aerial_l") for _ in range(3)]
    return robots, [wander(rng, r, 5000.0) for r in robots], 10


def best_of(repeats: int, fn):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - start)
    return min(times), value


def main() -> None:
    rng = np.random.default_rng(7)
    print(f"{'case':<10} {'robots':>6} {'km':>6} {'samples':>8} {'evaluate s':>10} {'raster s':>9} "
          f"{'exposure s':>10} {'shapely s':>9} {'shapely/eval':>12} {'raster cov':>10} {'exact cov':>9} "
          f"{'diff pp':>7}")
    for name, case in (("realistic", realistic), ("stress", stress), ("wandering", wandering)):
        robots, trajs, n_targets = case(rng)
        targets = tuple(map(tuple, rng.uniform((0, 0), (WIDTH_M, HEIGHT_M), (n_targets, 2))))
        world = MapSpec(name, WIDTH_M, HEIGHT_M, targets_xy=targets)
        radii = [r.sensing_radius_m for r in robots]
        path_km = sum(float(np.hypot(np.diff(t.x_m), np.diff(t.y_m)).sum()) for t in trajs) / 1000
        samples = sum(len(t.t_s) for t in trajs)
        t_eval, ev = best_of(3, partial(evaluate, world, robots, trajs))
        t_raster, _ = best_of(3, partial(first_visit_times_s, world, trajs, radii, 2.0))
        t_exposure, _ = best_of(3, partial(exposure_curves, world.targets_xy, robots, trajs, ev.exposure_t_s))
        t_shapely, exact = best_of(1, partial(exact_coverage_fraction, world, trajs, radii))
        print(f"{name:<10} {len(robots):>6} {path_km:>6.1f} {samples:>8} {t_eval:>10.3f} {t_raster:>9.3f} "
              f"{t_exposure:>10.3f} {t_shapely:>9.3f} {t_shapely / t_eval:>12.1f} {ev.final_coverage:>10.4f} "
              f"{exact:>9.4f} {100 * (ev.final_coverage - exact):>7.3f}")


if __name__ == "__main__":
    main()
