"""The structured (Pyomo) model beside the fast row model on Case Study I, with and without side constraints.

Run from a warm store (``milpdesign simulate cs1`` first): prints CPU and wall seconds per front, the
Pyomo solves and the front sizes. CPU seconds are the figure to compare on a shared machine.

    python benchmarks/bench_side_constraints.py [--cache DIR]
"""
from __future__ import annotations

import argparse
import time
from dataclasses import replace

import milpdesign as md
from milpdesign.model.front import fronts_equal
from milpdesign.model.problem import DesignProblem
from milpdesign.model.side_constraints import SideConstraints
from milpdesign.solvers import solve
from milpdesign.solvers.epsilon_sweep import solve_structured

CASES = [
    ("none", SideConstraints()),
    ("same_battery_technology", SideConstraints(same_battery_technology=True)),
    ("max_fleet_mass_kg = 40", SideConstraints(max_fleet_mass_kg=40.0)),
    ("cs1-logistics (all three)", SideConstraints(same_battery_technology=True, max_fleet_mass_kg=40.0,
                                                  max_battery_wh={"LiPo": 100, "LCO": 100, "LMO": 100, "LFP": 100})),
]


def timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.process_time() - cpu, time.perf_counter() - wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", default=None)
    args = parser.parse_args()
    study, catalog = md.load_study("cs1"), md.load_catalog()
    table = next(iter(md.design_tables(study, catalog, cache=args.cache).values()))
    import pyomo.environ  # noqa: F401  (the import, ~1 s, is not the model's cost)
    print(f"Case Study I: {len(table)} rows")
    print("| constraints | solver | designs | CPU s | wall s | Pyomo solves | same as reference |")
    print("|---|---|---:|---:|---:|---:|---|")
    for label, side in CASES:
        p = DesignProblem(table, catalog, replace(study.constraints, side=side))
        reference, cpu, wall = timed(lambda: solve(p, "enumerate"))
        print(f"| {label} | enumerate (brute force per row) | {len(reference.points)} | {cpu:.2f} | {wall:.2f} | | |")
        runs = [("milp (default path)", lambda: solve(p, "milp")),
                ("structured model, presolve", lambda: solve_structured(p)),
                ("structured model, every query solved", lambda: solve_structured(p, presolve=False))]
        for name, fn in runs:
            front, cpu, wall = timed(fn)
            same = "yes" if not fronts_equal(front, reference) else "NO"
            print(f"| {label} | {name} | {len(front.points)} | {cpu:.2f} | {wall:.2f} | "
                  f"{front.stats.get('pyomo_solves', '')} | {same} |")


if __name__ == "__main__":
    main()
