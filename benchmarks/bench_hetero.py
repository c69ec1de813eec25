"""Sub-fleet test per planner on the Case Study I fleets (issue 14), from the results store.

    python benchmarks/bench_hetero.py [--study cs1-hetero] [--cache DIR] [--coverage 0.95]

For every (planner, fleet) row of the study's first task, is some sub-fleet (fewer robots of some
type, same variants, same planner) more than 1 % faster? Prints per planner the share of such
rows and the worst ratio, side by side for the paper's planners (the baseline) and the new ones.
The study's runs must be in the store (``milpdesign simulate cs1-hetero``).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from simulation.store import ResultStore  # noqa: E402

from milpdesign.decisions.heterogeneity import slower_summary, subfleet_ratios  # noqa: E402
from milpdesign.model.catalog import load_catalog  # noqa: E402
from milpdesign.model.study import load_study  # noqa: E402
from milpdesign.tables.design_table import build_design_table  # noqa: E402
from milpdesign.tables.store_access import with_coverage  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default="cs1-hetero")
    parser.add_argument("--cache", default=None, help="results store folder (default .cache/milpdesign)")
    parser.add_argument("--coverage", type=float, default=None, help="re-query the task at this coverage")
    args = parser.parse_args()
    study, catalog = load_study(args.study), load_catalog()
    task = with_coverage(study.tasks[0], args.coverage)
    with ResultStore.open(args.cache) as store:
        table = build_design_table(study, task, catalog, store)
    print(f"{study.name}, task {task.name!r}: rows slower than a sub-fleet by more than 1 %")
    print(f"{'planner':8} {'slower':>8} {'rows':>5} {'share':>7} {'worst':>7}  worst case")
    for s in slower_summary(subfleet_ratios(table)):
        case = (f"{s['worst_fleet']} {s['worst_time_s']:.0f} s vs {s['worst_subfleet']} {s['worst_subfleet_time_s']:.0f} s"
                if math.isfinite(s["worst_ratio"]) else "-")
        print(f"{s['planner']:8} {s['slower']:8d} {s['rows']:5d} {s['share']:7.1%} {s['worst_ratio']:7.3f}  {case}")


if __name__ == "__main__":
    main()
