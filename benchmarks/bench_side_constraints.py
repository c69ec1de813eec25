"""Fronts under side constraints: the report's side-cost fronts (decisions.side_costs) cold, beside
the enumeration over (row, technology) one row at a time and the structured (Pyomo) model, and a
warm ``milpdesign run`` side by side with a baseline checkout.

Run from a warm store (``milpdesign run cs1-logistics`` once first):

    python benchmarks/bench_side_constraints.py [--cache DIR] [--baseline ../main --runs 3]

Part 1 (this checkout, one process): on the first design table of cs1-logistics, per constraint
set of the report's side-cost table (none, each alone, all), CPU seconds of a cold solve by
side_costs' path (``side_costs.SOLVERS``), by the enumeration pricing each row's battery
assignments one row at a time (least_cost_batteries per row: the brute force the task's figure
refers to) and by the structured model (``solve_structured``), each front checked equal to the
fast one; ratio = brute force / side_costs' path. Part 2 (``--baseline``): wall and CPU seconds
of ``milpdesign run cs1-logistics -q`` on both checkouts, taking turns after one run each
(bench_warm_run.timed_run); ratio = baseline / this.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
STUDY = "cs1-logistics"


def cpu_s(fn, *args):
    tick = time.process_time()
    out = fn(*args)
    return out, time.process_time() - tick


def per_row_prices(problem, rows: np.ndarray) -> np.ndarray:
    """least_cost_usd's values one row at a time (side_constraints.least_cost_batteries)."""
    from milpdesign.model.side_constraints import least_cost_batteries, row_robots

    records = problem.table.to_dict("records")
    best = [least_cost_batteries(problem.catalog, problem.constraints.side, row_robots(records[r], problem.robot_types))
            for r in rows]
    return np.array([np.nan if b is None else b.cost_usd for b in best])


def cold_fronts(cache) -> None:
    from milpdesign.api import load_catalog, load_study, tables
    from milpdesign.decisions.side_costs import SOLVERS
    from milpdesign.model.front import fronts_equal
    from milpdesign.model.problem import DesignProblem
    from milpdesign.model.side_constraints import SideConstraints
    from milpdesign.solvers import row_design, solve
    from milpdesign.solvers.epsilon_sweep import solve_structured

    study, catalog = load_study(STUDY), load_catalog()
    table = next(iter(tables(study, catalog, cache=cache).values()))
    import pyomo.environ  # noqa: F401  (the import is not the model's cost)

    side = study.constraints.side
    sets = [("none", SideConstraints())] + [(line, side.only(name)) for name, line in zip(side.names(),
                                                                                         side.describe())]
    sets.append(("all", side))
    print(f"{STUDY}: {len(table)} rows; CPU seconds of one cold front")
    print("| constraints | side_costs path | CPU s | enumeration, one row at a time | structured model | ratio "
          "| same |")
    print("|---|---|---:|---:|---:|---:|---|")
    totals = np.zeros(3)
    for label, s in sets:
        problem = DesignProblem(table, catalog, replace(study.constraints, side=s))
        solver = SOLVERS[bool(s.coupled)][0]
        fast, fast_s = cpu_s(solve, problem, solver)
        vectorised = row_design.least_cost_usd
        row_design.least_cost_usd = per_row_prices
        try:
            brute, brute_s = cpu_s(solve, problem, "enumerate")
        finally:
            row_design.least_cost_usd = vectorised
        structured, structured_s = cpu_s(solve_structured, problem)
        same = not fronts_equal(fast, brute, rel_tol=0.0) and not fronts_equal(fast, structured, rel_tol=0.0)
        totals += (fast_s, brute_s, structured_s)
        print(f"| {label} | {solver} | {fast_s:.3f} | {brute_s:.3f} | {structured_s:.2f} | "
              f"{brute_s / fast_s:.1f}x | {'yes' if same else 'NO'} |")
    print(f"| every set | | {totals[0]:.3f} | {totals[1]:.3f} | {totals[2]:.2f} | {totals[1] / totals[0]:.1f}x | |")


def warm_runs(baseline: Path, cache: Path, runs: int) -> None:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_warm_run import timed_run

    sides = {"baseline": baseline.resolve(), "this": ROOT}
    times = {name: [] for name in sides}
    with tempfile.TemporaryDirectory() as tmp:
        for name, checkout in sides.items():
            timed_run(checkout, STUDY, cache, Path(tmp) / name)
        for _ in range(runs):
            for name, checkout in sides.items():
                times[name].append(timed_run(checkout, STUDY, cache, Path(tmp) / name))
    print(f"warm `milpdesign run {STUDY} -q`, {runs} runs per side, taking turns")
    print("| side | wall s median (min-max) | CPU s median |")
    print("|---|---:|---:|")
    for name, values in times.items():
        wall = [w for w, _ in values]
        print(f"| {name} | {statistics.median(wall):.2f} ({min(wall):.2f}-{max(wall):.2f}) | "
              f"{statistics.median(c for _, c in values):.2f} |")
    ratio = [statistics.median(v[i] for v in times["baseline"]) / statistics.median(v[i] for v in times["this"])
             for i in (0, 1)]
    print(f"baseline / this: {ratio[0]:.1f}x wall, {ratio[1]:.1f}x CPU")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", type=Path, default=None, help="results store folder (default: the command line's)")
    parser.add_argument("--baseline", type=Path, help="checkout whose code is the baseline of the warm runs")
    parser.add_argument("--runs", type=int, default=3, help="timed warm runs per side")
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    from milpdesign.tables.store_access import cache_path

    cache = cache_path(args.cache).resolve()
    cold_fronts(cache)
    if args.baseline is not None:
        warm_runs(args.baseline, cache, args.runs)


if __name__ == "__main__":
    main()
