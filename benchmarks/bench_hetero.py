"""Sub-fleet test per planner on a study's fleets (issues 14, 23), from the results store.

    python benchmarks/bench_hetero.py [--study cs1-hetero|harbour-hetero] [--cache DIR] [--coverage 0.95]

For every (planner, fleet) row of each task of the study (harbour-hetero: the harbour map and the
quay map), is some sub-fleet (fewer robots of some type, same variants, same planner) more than
1 % faster? Prints per task and planner the share of such rows and the worst ratio, side by side
for the paper's planners (the baseline) and the new ones, and the rows whose run does not meet the
task (coverage short: the reason is in the run's notes when the planner found the fleet cannot).
The study's runs must be in the store (``milpdesign simulate STUDY``).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from simulation.store import ResultStore

from milpdesign.decisions.heterogeneity import slower_summary, subfleet_ratios
from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.store_access import with_coverage


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default="cs1-hetero")
    parser.add_argument("--cache", default=None, help="results store folder (default .cache/milpdesign)")
    parser.add_argument("--coverage", type=float, default=None, help="re-query the task at this coverage")
    args = parser.parse_args()
    study, catalog = load_study(args.study), load_catalog()
    with ResultStore.open(args.cache) as store:
        for task in study.tasks:
            task = with_coverage(task, args.coverage)
            table = build_design_table(study, task, catalog, store)
            print(f"{study.name}, task {task.name!r}: rows slower than a sub-fleet by more than 1 %")
            print(f"{'planner':8} {'slower':>8} {'rows':>5} {'share':>7} {'worst':>7}  worst case")
            for s in slower_summary(subfleet_ratios(table)):
                case = (f"{s['worst_fleet']} {s['worst_time_s']:.0f} s vs {s['worst_subfleet']} "
                        f"{s['worst_subfleet_time_s']:.0f} s" if math.isfinite(s["worst_ratio"]) else "-")
                print(f"{s['planner']:8} {s['slower']:8d} {s['rows']:5d} {s['share']:7.1%} "
                      f"{s['worst_ratio']:7.3f}  {case}")
            print()

if __name__ == "__main__":
    main()
