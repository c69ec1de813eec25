"""Scaling benchmark: Case Study I with 3, 4, 5 (up to ``--max-per-type``) robots per type.

For each size k the study is Case Study I with ``max_per_type = k`` for every type and
``max_total = 3 k`` (k = 3 is Case Study I itself). Its runs are simulated into the store
(``--cache``; resumable: runs already stored, e.g. the k - 1 fleets, are not simulated again),
then one table row shows: runs, stored CPU-s per run split by stage (planner / executor /
evaluator, each run's CPU in its stages' elapsed shares), the store's bytes per run and what the
size's runs take (bytes per run x runs), the design
table build time (lean store read), and the time and front size of the three solvers called
through the public entry ``milpdesign.solvers.solve`` (MILP epsilon-constraint sweep, antichain,
exact enumeration), which must give equal fronts.

Simulating k = 4 (2184 runs) and k = 5 (3990 runs) costs minutes of CPU; interrupted, the script
resumes where it stopped. ``--no-simulate`` only reports sizes whose runs are all stored.

    PYTHONPATH=. python benchmarks/bench_scale.py --cache DIR                  # k = 3, 4, 5
    PYTHONPATH=. python benchmarks/bench_scale.py --cache DIR --max-per-type 4 --workers 2
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from simulation.run import STAGES
from simulation.store import ResultStore
from simulation.tabulation import tabulate

from milpdesign.model.catalog import PAPER_ROBOT_TYPES, load_catalog
from milpdesign.model.front import fronts_equal
from milpdesign.model.problem import DesignProblem
from milpdesign.model.study import load_study
from milpdesign.solvers import solve
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.study_runs import study_runs

SOLVERS = ("milp", "antichain", "enumerate")


def scaled_study(k: int):
    base = load_study("cs1")
    constraints = dataclasses.replace(base.constraints, max_per_type={t: k for t in PAPER_ROBOT_TYPES}, max_total=3 * k)
    return dataclasses.replace(base, name=f"cs1-{k}per-type", constraints=constraints)


def store_bytes(cache: Path) -> int:
    return sum(f.stat().st_size for f in cache.glob("results.sqlite*"))


def simulate_up_to(k: int, catalog, cache: Path, args) -> None:
    """Every size's runs at once: the k fleets include those of every smaller size."""
    specs = [s for *_, s in study_runs(scaled_study(k), catalog)]
    with ResultStore.open(cache) as store:
        done = tabulate(specs, store, workers=args.workers, progress=not args.quiet)
    print(done.report(), file=sys.stderr)


def measure(k: int, catalog, cache: Path) -> dict | None:
    study = scaled_study(k)
    specs = [s for *_, s in study_runs(study, catalog)]
    with ResultStore.open(cache, readonly=True) as store:
        if len(store.statuses(s.key for s in specs)) < len(set(s.key for s in specs)):
            return None  # not (yet) simulated
        keys = [s.key for s in specs]
        stats = store.run_stats(keys)
        n_stored = len(store)
        cpu_s = sum(c for c, _ in stats.values())
        # runs record elapsed seconds per stage and process CPU for the whole run: each run's CPU is
        # split by its stages' elapsed shares (elapsed alone inflates under load)
        stage_s = {st: sum(c * r.get(st, 0.0) / max(sum(r.values()), 1e-12) for c, r in stats.values())
                   for st in STAGES}
        task = study.tasks[0]
        tic = time.perf_counter()
        table = build_design_table(study, task, catalog, store)
        table_s = time.perf_counter() - tic
    problem = DesignProblem(table, catalog, study.constraints)
    fronts, solve_s = {}, {}
    for solver in SOLVERS:
        tic = time.perf_counter()
        fronts[solver] = solve(problem, solver)
        solve_s[solver] = time.perf_counter() - tic
    agree = all(not fronts_equal(fronts["milp"], fronts[s]) for s in SOLVERS[1:])
    n = len(set(keys))
    return {"k": k, "runs": n, "rows": len(table), "cpu_per_run": cpu_s / n,
            **{f"{st}_per_run": stage_s[st] / n for st in STAGES},
            "store_kb_per_run": store_bytes(cache) / 1e3 / n_stored, "table_s": table_s,
            **{f"{s}_s": solve_s[s] for s in SOLVERS},
            "front": len(fronts["milp"].points), "agree": agree}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cache", required=True, type=Path, help="results store folder (resumable)")
    p.add_argument("--max-per-type", type=int, default=5)
    p.add_argument("--workers", type=int, default=None, help="simulation processes (default: all cores)")
    p.add_argument("--no-simulate", action="store_true", help="report only sizes already fully stored")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    args = p.parse_args()
    catalog = load_catalog()
    if not args.no_simulate:
        simulate_up_to(args.max_per_type, catalog, args.cache, args)
    rows = [r for k in range(3, args.max_per_type + 1) if (r := measure(k, catalog, args.cache))]
    size = store_bytes(args.cache)
    print(f"store {args.cache}: {size / 1e6:.1f} MB on disk ({os.cpu_count()} cores); CPU-s per run by stage "
          f"(planner / executor / evaluator); store KB per run = file size / stored runs")
    head = (f"{'k':>2s} {'runs':>5s} {'rows':>5s} {'CPU-s/run':>9s} {'planner':>7s} {'exec':>6s} {'eval':>6s} "
            f"{'KB/run':>6s} {'store MB':>8s} {'table s':>7s} {'MILP s':>7s} {'antich s':>8s} {'enum s':>7s} "
            f"{'front':>5s} agree")
    print(head)
    for r in rows:
        print(f"{r['k']:2d} {r['runs']:5d} {r['rows']:5d} {r['cpu_per_run']:9.3f} {r['planner_per_run']:7.3f} "
              f"{r['executor_per_run']:6.3f} {r['evaluator_per_run']:6.3f} {r['store_kb_per_run']:6.1f} "
              f"{r['store_kb_per_run'] * r['runs'] / 1e3:8.1f} {r['table_s']:7.3f} "
              f"{r['milp_s']:7.2f} {r['antichain_s']:8.2f} {r['enumerate_s']:7.3f} {r['front']:5d} {r['agree']}")


if __name__ == "__main__":
    main()
