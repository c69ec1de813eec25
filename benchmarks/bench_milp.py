"""MILP Pareto sweep vs. enumeration on Case Study I-sized synthetic tables and 10x / 100x larger.

Prints, per table size: rows, front size, MILP build time, MILP 3-objective sweep wall time, MILP
solves (total and per front point), mean time per HiGHS solve, the enumeration time and the
ratio MILP / enumeration; and whether both fronts agree (front.fronts_equal).

    PYTHONPATH=. /work/venv/bin/python benchmarks/bench_milp.py                 # 1026, 10x, 100x
    PYTHONPATH=. /work/venv/bin/python benchmarks/bench_milp.py --scales 1 10   # skip 100x

Tables with more than --sweep-max-rows rows (default: the 100x table) get a probe instead of the
full sweep: the model is built and a few stage-1-like queries are timed; the sweep time is then
estimated as (s/solve) x (solves per point of the largest full sweep) x (enumerated front size)
and marked "est". Single-threaded HiGHS (threads=1): the machine is shared.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from milpdesign.catalog import load_catalog
from milpdesign.solvers.enumeration import solve_enumerate
from milpdesign.front import fronts_equal
from milpdesign.solvers.milp_model import DesignMILP
from milpdesign.solvers.epsilon_sweep import solve_milp
from milpdesign.problem import Constraints, DesignProblem
from tests.synthetic import synthetic_design_table

CASE_STUDY_I_ROWS = 1026  # 3 planners x 342 fleets of up to 3 robots per type


def make_problem(scale: int, seed: int) -> DesignProblem:
    catalog = load_catalog()
    n_rows = None if scale == 1 else scale * CASE_STUDY_I_ROWS
    return DesignProblem(synthetic_design_table(catalog, seed=seed, n_rows=n_rows), catalog, Constraints(max_total=9))


def run(problem: DesignProblem) -> dict:
    """Full sweep and enumeration, side by side."""
    tick = time.perf_counter()
    reference = solve_enumerate(problem)
    enumerate_s = time.perf_counter() - tick
    tick = time.perf_counter()
    milp = DesignMILP(problem)
    front = solve_milp(problem, milp=milp)
    milp_s = time.perf_counter() - tick
    stats = front.stats
    return {"rows": len(problem.table), "front": len(front.points), "build_s": milp.build_time_s, "milp_s": milp_s,
            "solves": stats["milp_solves"], "per_point": stats["solves_per_point"],
            "per_solve_s": milp.solve_time_s / max(1, milp.n_solves), "enumerate_s": enumerate_s,
            "equal": str(not fronts_equal(front, reference))}


def probe(problem: DesignProblem, per_point: float, queries: int = 6) -> dict:
    """Build + a few timed queries; the sweep time is extrapolated (see module docstring)."""
    tick = time.perf_counter()
    reference = solve_enumerate(problem)
    enumerate_s = time.perf_counter() - tick
    milp = DesignMILP(problem)
    times = np.quantile([p.time_s for p in reference.points], np.linspace(0.1, 0.9, queries // 2))
    for t in times:  # one min-cost query per time bound, each with its lexicographic second stage
        milp.minimize("cost_usd", {"time_s": float(t)})
    per_solve_s = milp.solve_time_s / milp.n_solves
    solves = round(per_point * len(reference.points))
    milp_s = milp.build_time_s + solves * per_solve_s
    return {"rows": len(problem.table), "front": len(reference.points), "build_s": milp.build_time_s,
            "milp_s": milp_s, "solves": solves, "per_point": per_point, "per_solve_s": per_solve_s,
            "enumerate_s": enumerate_s, "equal": "est"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scales", type=int, nargs="+", default=[1, 10, 100])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sweep-max-rows", type=int, default=20 * CASE_STUDY_I_ROWS)
    args = parser.parse_args()
    print(f"{'rows':>7} {'front':>5} {'build s':>8} {'MILP s':>9} {'solves':>6} {'/point':>6} "
          f"{'s/solve':>8} {'enum s':>7} {'MILP/enum':>9} {'equal':>5}")
    per_point = 4.0  # until a full sweep has run
    for scale in args.scales:
        problem = make_problem(scale, args.seed)
        if len(problem.table) <= args.sweep_max_rows:
            r = run(problem)
            per_point = r["per_point"]
        else:
            r = probe(problem, per_point)
        print(f"{r['rows']:>7} {r['front']:>5} {r['build_s']:>8.2f} {r['milp_s']:>9.1f} {r['solves']:>6} "
              f"{r['per_point']:>6.2f} {r['per_solve_s']:>8.3f} {r['enumerate_s']:>7.2f} "
              f"{r['milp_s'] / r['enumerate_s']:>8.0f}x {r['equal']:>5}", flush=True)


if __name__ == "__main__":
    main()
