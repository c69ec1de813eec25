"""Phase diagram cost split: simulating the scaled maps vs building design tables vs MILP queries.

    python benchmarks/bench_phase.py                    # 8 areas x 10 coverages on the Case Study I fleets
    python benchmarks/bench_phase.py --areas 6 --coverages 8 --cache .cache/milpdesign

One simulation of a map serves every query parameter, so the grid costs (areas x runs per map) simulations
plus (areas x coverages) design tables and queries. A cold store shows the simulation share; a second call
on the same store shows the query-side cost alone (0 runs simulated).
"""
from __future__ import annotations

import argparse
import time

from milpdesign.decisions.phase import Axis, phase
from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default="cs1")
    parser.add_argument("--areas", type=int, default=8)
    parser.add_argument("--coverages", type=int, default=10)
    parser.add_argument("--max-area-km2", type=float, default=1.0)
    parser.add_argument("--max-time-s", type=float, default=900.0)
    parser.add_argument("--cache", default=None)
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()

    axes = [Axis.parse(f"area_km2=0.05:{args.max_area_km2:g}:{args.areas}"),
            Axis.parse(f"coverage=0.85:0.99:{args.coverages}")]
    tick = time.perf_counter()
    diagram = phase(load_study(args.study), load_catalog(), axes=axes, budgets={"max_time_s": args.max_time_s},
                    cache_dir=args.cache, workers=args.workers)
    wall_s = time.perf_counter() - tick
    t = diagram.timings_s
    n_tables = len(axes[0].values) * len(axes[1].values)
    print(f"{args.study}: {args.areas} areas x {args.coverages} coverages = {len(diagram.cells)} cells, "
          f"{diagram.runs} runs ({diagram.simulated_now} simulated now), {wall_s:.1f} s wall")
    print(f"{'stage':<34}{'seconds':>10}{'share':>8}")
    for label, key in (("simulate missing runs", "simulate"), (f"build {n_tables} design tables", "tables"),
                       (f"build MILPs + {len(diagram.cells)} queries", "queries")):
        print(f"{label:<34}{t[key]:>10.1f}{100 * t[key] / wall_s:>7.0f}%")
    per_query_ms = 1e3 * t["queries"] / len(diagram.cells)
    print(f"per cell: {1e3 * t['tables'] / n_tables:.0f} ms table + {per_query_ms:.0f} ms query")


if __name__ == "__main__":
    main()
