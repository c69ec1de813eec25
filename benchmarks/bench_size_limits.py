"""The measurements behind the study size limits (milpdesign.model.study: MAX_ROBOTS_PER_FLEET,
RASTER_BYTES_PER_CELL / MAX_RASTER_CELLS; MAX_RUNS follows from the Case Study I population in
benchmarks/bench_tabulation.py).

1. CPU seconds of one run (planner + executor + evaluator) against the number of robots, for
   n aerial_m V1 robots on Case Study I's map (400 m x 800 m), each planner; the ratio column
   is against the 9-robot run of the same planner (the case studies' largest fleet).
2. Peak traced memory of one run against the coverage-raster cell count: one aerial_l V1 robot
   (DARP) on 400 m x 800 m with a smaller and smaller ``cell_m``, so the trajectory stays the same
   and only the raster grows; bytes per cell is the ratio of the two.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_size_limits.py            # ~1 min
    PYTHONPATH=. .venv/bin/python benchmarks/bench_size_limits.py --big      # adds 20 M cells (~3 GiB)
"""
from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from simulation.model import MapSpec
from simulation.run import RunSpec, simulate

from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import MAX_RASTER_CELLS, MAX_ROBOTS_PER_FLEET, RASTER_BYTES_PER_CELL

M1 = MapSpec("M1", 400.0, 800.0)


def cpu_s(spec: RunSpec) -> float:
    t0 = time.process_time()
    result = simulate(spec)
    elapsed = time.process_time() - t0
    if result.status != "ok":
        raise RuntimeError(f"run failed: {result.error}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--big", action="store_true", help="also measure a 20 M cell raster (~3 GiB)")
    args = parser.parse_args()
    catalog = load_catalog()
    cpu_s(RunSpec.build(M1, "DARP", [catalog.robot_spec("aerial_m", "V1")]))  # warm-up: imports

    print("1. one run vs robots per fleet (aerial_m V1 on 400 m x 800 m), CPU s (x vs 9 robots)")
    print(f"{'robots':>7} {'AGD':>13} {'DARP':>13} {'MRTA':>13}")
    base = {}
    for n in (9, 30, MAX_ROBOTS_PER_FLEET):
        row = []
        for planner in ("AGD", "DARP", "MRTA"):
            s = cpu_s(RunSpec.build(M1, planner, [catalog.robot_spec("aerial_m", "V1")] * n))
            base.setdefault(planner, s)
            row.append(f"{s:6.2f} (x{s / base[planner]:4.1f})")
        print(f"{n:>7} " + " ".join(row), flush=True)

    print(f"\n2. one run vs raster cells (1 aerial_l V1, DARP, 400 m x 800 m); limit {MAX_RASTER_CELLS:,} cells, "
          f"{RASTER_BYTES_PER_CELL} B/cell assumed")
    print(f"{'cell_m':>7} {'cells':>12} {'CPU s':>7} {'peak MiB':>9} {'B/cell':>7}")
    for cell_m in (2.0, 0.5, 0.25) + ((0.125,) if args.big else ()):
        spec = RunSpec.build(M1, "DARP", [catalog.robot_spec("aerial_l", "V1")], cell_m=cell_m)
        cells = round(M1.width_m / cell_m) * round(M1.height_m / cell_m)
        tracemalloc.start()
        s = cpu_s(spec)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(f"{cell_m:>7g} {cells:>12,} {s:>7.1f} {peak / 2**20:>9.0f} {peak / cells:>7.0f}", flush=True)


if __name__ == "__main__":
    main()
