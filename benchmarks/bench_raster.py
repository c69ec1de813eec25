"""CPU of the coverage raster's first-visit stage (``simulation.evaluator.first_visit_times_s``:
resampling and the swept-disk sweep, per run) side by side with a baseline checkout.

    python benchmarks/bench_raster.py --baseline ../main [--sizes 2,9,14] [--runs 6] [--rounds 5]

The trajectories are made once, by this checkout (the sample of ``bench_run_cpu.py``: Case Study I
fleets of each size on M1 and harbour runs, for AGD, DARP and MRTA), so both sides rasterise the
same paths; each side runs in its own process, the two take turns, and each figure is the best
round's mean CPU-ms per run. Ratio = baseline / this.
"""
from __future__ import annotations

import argparse
import json
import pickle
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def serve(trajectories_file: str) -> None:
    """Child process: per request line, mean CPU-s per run of every cell, one JSON line."""
    from simulation.evaluator import first_visit_times_s
    with open(trajectories_file, "rb") as f:
        cells = pickle.load(f)
    for runs in cells.values():  # kernel compilation or cache load out of the figures
        first_visit_times_s(*runs[0])
        break
    for _ in sys.stdin:
        out = {}
        for name, runs in cells.items():
            start = time.process_time()
            for run in runs:
                first_visit_times_s(*run)
            out[name] = (time.process_time() - start) / len(runs)
        print(json.dumps(out), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, type=Path, help="checkout whose code is the baseline")
    parser.add_argument("--sizes", default="2,9,14")
    parser.add_argument("--runs", type=int, default=6, help="fleets per planner and size")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--serve", help=argparse.SUPPRESS)  # child mode
    args = parser.parse_args()
    if args.serve:
        serve(args.serve)
        return
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_run_cpu import ask, sample, side_by_side

    from simulation.run import execute_plan, plan_run
    cells = {}
    for (planner, size), specs in sample([int(s) for s in args.sizes.split(",")], args.runs, 0, True).items():
        cells[f"{planner} {size}"] = [(s.world, execute_plan(s, plan_run(s)), [r.sensing_radius_m for r in s.robots],
                                       s.cell_m) for s in specs]
    best = {"baseline": {}, "this": {}}
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "trajectories.pkl")
        with open(path, "wb") as f:
            pickle.dump(cells, f)
        with side_by_side(Path(__file__), args.baseline, path) as workers:
            for round_ in range(args.rounds):
                for side in (("baseline", "this") if round_ % 2 == 0 else ("this", "baseline")):
                    for name, cpu_s in ask(workers[side], "go").items():
                        best[side][name] = min(best[side].get(name, cpu_s), cpu_s)
    print(f"first-visit raster, CPU-ms per run, best of {args.rounds} rounds; ratio = baseline / this")
    print(f"{'cell':14} {'baseline':>9} {'this':>9} {'ratio':>6}")
    for name in cells:
        a, b = best["baseline"][name], best["this"][name]
        print(f"{name:14} {1e3 * a:9.2f} {1e3 * b:9.2f} {a / b:6.2f}")


if __name__ == "__main__":
    main()
