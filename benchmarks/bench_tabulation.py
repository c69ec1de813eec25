"""Tabulation benchmark: where the simulation time of Case Study I goes, and what the whole costs.

Subset (default): ``--fleets 10`` fleets of Case Study I picked at evenly spaced positions of
``Study.fleets`` sorted by (robot count, fleet), so the subset follows the full set's fleet-size
distribution (sizes 1..9), times the 3 planners = 30 runs on M1 (400 m x 800 m). They run
in-process (``--workers 1``: clean per-run CPU times) into a temporary store, after one untimed
warm-up run that pays the imports. Printed: per-run stage seconds, per-planner and per-stage
shares, store bytes per run, design-table query times, and the extrapolation to the 1026 runs
(CPU-minutes, and wall time on 2 cores) against the budget of 1.5 CPU-s per run (30 CPU-min
goal for the whole study).

``--full`` tabulates the whole Case Study I into the default cache (or ``--cache DIR``) with
all cores (``--workers``), resumable, and prints the tabulation summary.

    python benchmarks/bench_tabulation.py            # ~30 s
    python benchmarks/bench_tabulation.py --full     # ~0.5 h on 2 cores
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np

from simulation.model import MapSpec
from simulation.run import STAGES, RunSpec, simulate
from simulation.store import ResultStore
from simulation.tabulation import tabulate

from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import Requirement, Task, load_study
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.study_runs import study_runs

BUDGET_CPU_S_PER_RUN = 1.5
GOAL_CPU_MIN = 30.0


def subset_fleets(fleets: list, n: int) -> list:
    ordered = sorted(fleets, key=lambda f: (f.size, f))
    picks = np.unique(np.round(np.linspace(0, len(ordered) - 1, n)).astype(int))
    return [ordered[i] for i in picks]


def warm_up(catalog) -> None:
    """One small run per planner so that imports are not charged to the first timed run."""
    world = MapSpec("warm", 200.0, 160.0)
    for planner in ("AGD", "DARP", "MRTA"):
        simulate(RunSpec.build(world, planner, [catalog.robot_spec("ground", "V1")]))


def run_subset(args) -> None:
    study, catalog = load_study("cs1"), load_catalog()
    all_runs = study_runs(study, catalog)
    fleets = subset_fleets(study.fleets(catalog), args.fleets)
    chosen = set(fleets)
    runs = [r for r in all_runs if r[0] in chosen]
    print(f"subset: {len(fleets)} of {len(study.fleets(catalog))} fleets x {len(study.planners)} planners = "
          f"{len(runs)} of {len(all_runs)} runs; fleet sizes {sorted(f.size for f in fleets)}")
    tic = time.perf_counter()
    warm_up(catalog)
    print(f"warm-up (imports, 3 small runs): {time.perf_counter() - tic:.1f} s, not counted")

    with tempfile.TemporaryDirectory() as tmp, ResultStore(Path(tmp) / "results.sqlite") as store:
        summary = tabulate([s for *_, s in runs], store, workers=args.workers, progress=not args.quiet)
        results = store.get_many([s.key for *_, s in runs])
        db_bytes = sum(f.stat().st_size for f in Path(tmp).glob("results.sqlite*"))

        print(f"\n{'planner':7} {'n':>2} {'fleet':44} {'plan s':>7} {'exec s':>7} {'eval s':>7} {'total s':>8} "
              f"{'CPU s':>6}  status")
        by_planner = defaultdict(lambda: defaultdict(float))
        by_size = defaultdict(list)
        for fleet, planner, _, spec in runs:
            r = results[spec.key]
            n = len(spec.robots)
            print(f"{planner:7} {n:>2} {fleet.label[:44]:44} " + " ".join(f"{r.runtimes_s[s]:7.2f}" for s in STAGES)
                  + f" {r.total_s:8.2f} {r.cpu_s:6.2f}  {r.status}{(': ' + r.error[:60]) if r.error else ''}")
            for s in STAGES:
                by_planner[planner][s] += r.runtimes_s[s]
            by_planner[planner]["total"] += r.total_s
            by_planner[planner]["cpu"] += r.cpu_s
            by_planner[planner]["runs"] += 1
            by_size[n].append(r.total_s)

        print("\n" + summary.report())
        print("\nper planner (mean elapsed s/run, and CPU s/run):")
        for planner, d in by_planner.items():
            k = d["runs"]
            print(f"  {planner:5} " + "  ".join(f"{s} {d[s] / k:.3f}" for s in STAGES)
                  + f"  other {(d['total'] - sum(d[s] for s in STAGES)) / k:.3f}  total {d['total'] / k:.3f}"
                  f"  CPU {d['cpu'] / k:.3f} ({d['cpu'] / k / BUDGET_CPU_S_PER_RUN:.2f} x budget)")
        print("per fleet size (mean total s/run): "
              + ", ".join(f"{n}: {np.mean(v):.2f}" for n, v in sorted(by_size.items())))

        cpu_per_run = summary.cpu_s / max(summary.done, 1)
        other_s = summary.run_s - sum(summary.stage_s.values())
        print(f"other (energy-curve knots, key, setup): {other_s:.1f} s "
              f"({100 * other_s / summary.run_s:.0f}% of run time)")
        full_cpu_min = cpu_per_run * len(all_runs) / 60
        print(f"\nextrapolation to Case Study I ({len(all_runs)} runs): {full_cpu_min:.1f} CPU-min "
              f"(goal {GOAL_CPU_MIN:.0f}; baseline budget {BUDGET_CPU_S_PER_RUN} s/run = "
              f"{BUDGET_CPU_S_PER_RUN * len(all_runs) / 60:.1f} CPU-min; "
              f"ratio {cpu_per_run / BUDGET_CPU_S_PER_RUN:.2f}), "
              f"~{full_cpu_min / 2:.1f} min wall on 2 idle cores")
        print(f"store: {db_bytes / len(runs) / 1024:.0f} KiB per run (a few runs: SQLite's fixed pages weigh in) "
              f"-> at most ~{db_bytes / len(runs) * len(all_runs) / 2**20:.0f} MiB for Case Study I")

        timings = []
        for coverage in (0.95, 0.90, 0.99):
            tic = time.perf_counter()
            table = build_design_table(study, Task(f"c{coverage}", (Requirement("M1", coverage=coverage),)),
                                       catalog, store, fleets=fleets)
            timings.append(time.perf_counter() - tic)
            print(f"design table, coverage {coverage}: {len(table)} rows, {int(table.feasible.sum())} feasible, "
                  f"{timings[-1] * 1000:.0f} ms")
        print("threshold re-queries need no new simulation; the subset's time is mostly the study's run keys "
              "(a fixed cost): benchmarks/bench_store.py times whole tables on a full store")


def run_full(args) -> None:
    study, catalog = load_study("cs1"), load_catalog()
    store = ResultStore.open(args.cache)
    print(f"Case Study I into {store.path}")
    with store:
        summary = tabulate([s for *_, s in study_runs(study, catalog)], store, workers=args.workers)
        print(summary.report())
        tic = time.perf_counter()
        table = build_design_table(study, study.tasks[0], catalog, store)
        print(f"design table: {len(table)} rows, {int(table.feasible.sum())} feasible, "
              f"{time.perf_counter() - tic:.2f} s to query")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fleets", type=int, default=10, help="fleets in the subset (x 3 planners)")
    p.add_argument("--workers", type=int, default=None, help="processes (subset default 1, --full default all cores)")
    p.add_argument("--full", action="store_true", help="tabulate the whole Case Study I into the cache")
    p.add_argument("--cache", default=None, help="cache folder for --full (default .cache/milpdesign)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    args = p.parse_args()
    if args.full:
        run_full(args)
    else:
        args.workers = args.workers or 1
        run_subset(args)


if __name__ == "__main__":
    main()
