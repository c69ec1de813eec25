"""MILP epsilon-constraint sweep vs enumeration: this code beside a baseline checkout, same tables.

Tables: Case Study I's design table read from a results store (``--cs1-cache``; skipped without
one), the synthetic Case Study I-sized table (1026 rows, tests.support.synthetic, seed 0) and resampled
10x / 100x tables. Every (table, code) pair runs in a fresh process with that code on its path
(imports done before timing), so the two codes are measured the same way in one session. Per
table and code it prints: the MILP sweep's wall and CPU time, HiGHS runs in total and per front
point, sweep wall time per run, the enumeration's wall and CPU time, MILP / enumeration (wall
and CPU), and whether the MILP front equals this code's enumeration front (values to 1e-9
relative, and every design field); then per table the speed-ups baseline/this of the sweep and
of the enumeration. On a shared machine the CPU columns are the ones to compare: wall time
there includes waiting for a core.

    PYTHONPATH=. python benchmarks/bench_milp.py --baseline /path/to/old/checkout \\
        --cs1-cache .cache/milpdesign                       # CS I, 1x, 10x, 100x
    PYTHONPATH=. python benchmarks/bench_milp.py --scales 1 10  # this code only

The baseline's MILP sweep is skipped above ``--baseline-milp-max-rows`` (default 20000: its 100x
sweep takes hours); its enumeration always runs. HiGHS runs single-threaded (threads=1).
"""
from __future__ import annotations

import argparse
import json
import os
import pickle
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

CASE_STUDY_I_ROWS = 1026  # 3 planners x 342 fleets of up to 3 robots per type
HERE = Path(__file__).resolve().parent.parent


def worker(table_path: str, solvers: list[str]) -> None:
    """Run in the code under test: time each solver on the pickled table; one JSON line out."""
    try:  # this layout, then the layout before milpdesign.solvers
        from milpdesign.solvers.enumeration import solve_enumerate
        from milpdesign.solvers.epsilon_sweep import solve_milp
    except ImportError:
        from milpdesign.enumerate import solve_enumerate
        from milpdesign.pareto import solve_milp
    from milpdesign.model.catalog import load_catalog
    from milpdesign.model.problem import Constraints, DesignProblem

    with open(table_path, "rb") as f:
        table, constraints = pickle.load(f)
    problem = DesignProblem(table, load_catalog(), Constraints(**constraints))
    out = {}
    for name in solvers:
        tick, cpu = time.perf_counter(), time.process_time()
        front = (solve_milp if name == "milp" else solve_enumerate)(problem)
        seconds, cpu_s = time.perf_counter() - tick, time.process_time() - cpu
        s = front.stats
        out[name] = {"s": seconds, "cpu_s": cpu_s, "front": front.to_frame().to_dict("records"),
                     "runs": s.get("milp_solves"), "per_point": s.get("solves_per_point")}
    print(json.dumps(out))


def run_code(root: Path, table_path: str, solvers: list[str]) -> dict:
    env = {**os.environ, "PYTHONPATH": str(root)}
    done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", table_path, *solvers],
                          cwd=root, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def same_front(a: list[dict], b: list[dict]) -> bool:
    if len(a) != len(b):
        return False
    for p, q in zip(a, b):
        for key, value in p.items():
            if isinstance(value, float):
                if not np.isclose(value, q[key], rtol=1e-9, atol=0.0):
                    return False
            elif value != q[key]:
                return False
    return True


def tables(args) -> list[tuple[str, object, dict]]:
    sys.path.insert(0, str(HERE))
    from tests.support.synthetic import synthetic_design_table

    from milpdesign.model.catalog import load_catalog

    out = []
    if args.cs1_cache:
        from milpdesign.model.study import load_study
        from milpdesign.tables.store_access import study_tables

        study = load_study("cs1")
        table = next(iter(study_tables(study, load_catalog(), cache_dir=args.cs1_cache).values()))
        out.append(("Case Study I", table, asdict(study.constraints)))
    for scale in args.scales:
        n_rows = None if scale == 1 else scale * CASE_STUDY_I_ROWS
        table = synthetic_design_table(load_catalog(), seed=args.seed, n_rows=n_rows)
        out.append((f"synthetic {scale}x", table, {"max_total": 9}))
    return out


def fmt(x, spec):
    return "-" if x is None else format(x, spec)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scales", type=int, nargs="+", default=[1, 10, 100])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cs1-cache", help="results store holding Case Study I (adds its real table)")
    parser.add_argument("--baseline", type=Path, help="checkout of the code to compare against")
    parser.add_argument("--baseline-milp-max-rows", type=int, default=20000)
    parser.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker[0], args.worker[1:])
        return
    codes = [("this", HERE)] + ([("baseline", args.baseline.resolve())] if args.baseline else [])
    print(f"{'table':>14} {'rows':>7} {'code':>8} {'front':>5} {'MILP s':>8} {'CPU s':>8} {'runs':>5} {'/point':>6} "
          f"{'ms/run':>7} {'enum s':>7} {'CPU s':>7} {'MILP/enum':>9} {'CPU':>6} {'MILP = enum':>11}", flush=True)
    with tempfile.TemporaryDirectory() as scratch:
        for label, table, constraints in tables(args):
            path = os.path.join(scratch, "table.pkl")
            with open(path, "wb") as f:
                pickle.dump((table, constraints), f)
            results = {}
            for code, root in codes:
                solvers = ["enumerate"]
                if code == "this" or len(table) <= args.baseline_milp_max_rows:
                    solvers.append("milp")
                results[code] = run_code(root, path, solvers)
            reference = results["this"]["enumerate"]["front"]
            for code, r in results.items():
                milp, enum = r.get("milp"), r["enumerate"]
                ms_run = None if milp is None or not milp["runs"] else 1e3 * milp["s"] / milp["runs"]
                agree = "skipped" if milp is None else str(same_front(milp["front"], reference))
                if code != "this":
                    agree += f", enum {same_front(enum['front'], reference)}"
                print(f"{label:>14} {len(table):>7} {code:>8} {len(enum['front']):>5} "
                      f"{fmt(milp and milp['s'], '8.3f'):>8} {fmt(milp and milp['cpu_s'], '8.3f'):>8} "
                      f"{fmt(milp and milp['runs'], 'd'):>5} {fmt(milp and milp['per_point'], '6.2f'):>6} "
                      f"{fmt(ms_run, '7.2f'):>7} {enum['s']:>7.3f} {enum['cpu_s']:>7.3f} "
                      f"{fmt(milp and milp['s'] / enum['s'], '8.1f'):>8}x "
                      f"{fmt(milp and milp['cpu_s'] / enum['cpu_s'], '5.1f'):>5}x {agree:>11}", flush=True)
            if "baseline" in results:
                old, new = results["baseline"], results["this"]
                sweep = old["milp"]["cpu_s"] / new["milp"]["cpu_s"] if "milp" in old else None
                print(f"{'':>14} speed-up baseline/this (CPU): MILP sweep {fmt(sweep, '.0f')}x, enumeration "
                      f"{old['enumerate']['cpu_s'] / new['enumerate']['cpu_s']:.0f}x; this MILP / baseline "
                      f"enumeration {new['milp']['cpu_s'] / old['enumerate']['cpu_s']:.2f}x", flush=True)


if __name__ == "__main__":
    main()
