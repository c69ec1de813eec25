"""Planner runtimes for fleets of 1, 3, 6 and 9 robots on 400 m x 800 m and on a holed polygon.

    python benchmarks/bench_planners.py [--repeat 3]

Prints, per planner and fleet size, the best-of-N wall time (DARP-W and AGD-W cold: their per-process
memo of sub-fleet plans emptied before each call), the total number of waypoints and
the ratio to the issue's per-call budget (AGD, DARP, AGD-W and DARP-W 2 s, MRTA 5 s), then side by side the
best time on a holed L-shaped polygon of the same free area (320 000 m^2: a 200 m x 200 m hole and
a 100 m x 100 m zone blocking ground robots) and its ratio to the rectangle (goal: within 2x).
Fleets cycle through the robot types and both variants so that they are heterogeneous.
"""
from __future__ import annotations

import argparse
import time

from simulation.geometry import default_starts_xy, free_area_m2
from simulation.model import MapSpec, NoGoZone
from simulation.planners import PLANNER_MODULES, get_planner
from simulation.planners.weighted import clear_subfleet_plans

from milpdesign.model.catalog import load_catalog

BUDGET_S = {"AGD": 2.0, "DARP": 2.0, "MRTA": 5.0, "AGD-W": 2.0, "DARP-W": 2.0}
# Robot i of a fleet is KINDS[i % 6]: every type appears by the third robot, both variants by the sixth.
KINDS = [("aerial_m", "V1"), ("aerial_l", "V2"), ("ground", "V1"), ("aerial_m", "V2"), ("aerial_l", "V1"),
         ("ground", "V2")]


# L-shape 600 x 400 + 300 x 400 = 360 000 m^2 minus a 200 m x 200 m hole: the rectangle's area.
HOLED = MapSpec("L-holed", 600.0, 800.0, (), ((0, 0), (600, 0), (600, 400), (300, 400), (300, 800), (0, 800)),
                (((50, 450), (250, 450), (250, 650), (50, 650)),),
                (NoGoZone(((400, 100), (500, 100), (500, 200), (400, 200)), ("ground",)),))


def best_time_s(plan, fleet, world, repeat: int):
    starts = default_starts_xy(world, len(fleet))
    best = float("inf")
    for _ in range(repeat):
        clear_subfleet_plans()  # DARP-W / AGD-W memoise sub-fleet plans: time a cold run
        t0 = time.perf_counter()
        result = plan(fleet, world, starts, 0)
        best = min(best, time.perf_counter() - t0)
    return best, result


def mixed_fleet(catalog, n: int):
    return [catalog.robot_spec(*KINDS[i % len(KINDS)]) for i in range(n)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    catalog = load_catalog()
    world = MapSpec("M1", 400.0, 800.0)
    assert abs(free_area_m2(HOLED) - free_area_m2(world)) < 1e-6 * free_area_m2(world)
    print(f"{'planner':8} {'robots':>6} {'best s':>8} {'waypoints':>9} {'/budget':>8} {'holed s':>8} "
          f"{'holed/rect':>10}")
    for name in PLANNER_MODULES:
        plan = get_planner(name)
        for n in (1, 3, 6, 9):
            fleet = mixed_fleet(catalog, n)
            best, result = best_time_s(plan, fleet, world, args.repeat)
            holed, _ = best_time_s(plan, fleet, HOLED, args.repeat)
            n_wp = sum(len(w) for w in result.waypoints)
            print(f"{name:8} {n:6d} {best:8.3f} {n_wp:9d} {best / BUDGET_S[name]:8.2f} {holed:8.3f} "
                  f"{holed / best:10.2f}")

if __name__ == "__main__":
    main()
