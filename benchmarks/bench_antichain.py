"""Antichain solve time beside the MILP sweep and the enumeration, on the same synthetic tables.

Tables: the Case Study I design space (3 planners x every fleet of up to 3 robots per type =
1026 rows) and resampled 10x / 100x tables (tests.support.synthetic n_rows=). Per size it prints the
wall time of each solver, the antichain/MILP and antichain/enumeration ratios, the widths of the
antichain solver's intermediate antichains (PEE catalog after Pareto pruning, the downstream
per-row antichain, the front) and its Kleene iterations (loops run, total and max iterations).
The fronts are checked equal (front.fronts_equal) whenever two solvers ran.

Usage (from the repo root):

    python benchmarks/bench_antichain.py             # 1x, 10x, 100x
    python benchmarks/bench_antichain.py --scales 1 10 --objectives cost_usd time_s
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # tests/ helpers and the repo's packages

import argparse
import time

from tests.support.synthetic import synthetic_design_table

from milpdesign.model.catalog import load_catalog
from milpdesign.model.front import fronts_equal
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import Constraints, DesignProblem
from milpdesign.solvers.antichain import solve_antichain
from milpdesign.solvers.enumeration import solve_enumerate
from milpdesign.solvers.epsilon_sweep import solve_milp

BASE_ROWS = 1026


def _timed(solver, problem, objectives):
    if solver is None:
        return None, None
    start = time.perf_counter()
    front = solver(problem, objectives)
    return front, time.perf_counter() - start


def _fmt(seconds):
    return "n/a" if seconds is None else f"{seconds:8.3f}"


def _ratio(a, b):
    return "n/a" if a is None or b is None or b == 0 else f"{a / b:6.2f}"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scales", type=int, nargs="+", default=[1, 10, 100])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--ties", action="store_true", help="coarse times/energies (equal objective values)")
    parser.add_argument("--objectives", nargs="+", default=list(OBJECTIVES))
    parser.add_argument("--milp-max-rows", type=int, default=10**9, help="skip the MILP above this many rows")
    args = parser.parse_args(argv)
    objectives = tuple(args.objectives)
    catalog = load_catalog()
    print(f"objectives {objectives}, seed {args.seed}, ties {args.ties}; times in wall seconds")
    header = (f"{'rows':>7} {'antichain':>9} {'milp':>8} {'enum':>8} {'ac/milp':>7} {'ac/enum':>7} "
              f"{'front':>5} {'w_pee':>6} {'w_down':>6} {'loops':>6} {'kleene':>7} {'k_max':>5}  agree")
    print(header)
    for scale in args.scales:
        n_rows = None if scale == 1 else BASE_ROWS * scale
        table = synthetic_design_table(catalog, seed=args.seed, max_per_type=3, n_rows=n_rows, ties=args.ties)
        problem = DesignProblem(table, catalog, Constraints(max_total=9))
        front, t_ac = _timed(solve_antichain, problem, objectives)
        milp = solve_milp if len(table) <= args.milp_max_rows else None
        milp_front, t_milp = _timed(milp, problem, objectives)
        enum_front, t_enum = _timed(solve_enumerate, problem, objectives)
        agree = []
        for name, other in (("milp", milp_front), ("enum", enum_front)):
            if other is not None:
                agree.append(f"{name}:{'yes' if not fronts_equal(front, other) else 'NO'}")
        s = front.stats
        print(f"{len(table):>7} {_fmt(t_ac):>9} {_fmt(t_milp):>8} {_fmt(t_enum):>8} {_ratio(t_ac, t_milp):>7} "
              f"{_ratio(t_ac, t_enum):>7} {len(front.points):>5} {s['width_pee']:>6} {s['width_downstream_max']:>6} "
              f"{s['kleene_loops']:>6} {s['kleene_iterations_total']:>7} {s['kleene_iterations_max']:>5}  "
              f"{' '.join(agree) or 'n/a'}")
        print(f"{'':>7} antichain build {s['build_s']:.3f} s, query {s['solve_s']:.3f} s, "
              f"admissible rows {s['admissible_rows']}, robot cache hits {s['robot_cache_hits']}, "
              f"widest battery antichain {max(v for k, v in s['width_max_by_dp'].items() if k.startswith('battery'))}")


if __name__ == "__main__":
    main()
