"""CPU seconds per run by stage (planner / executor / evaluator) against fleet size, side by side
with a baseline checkout (e.g. main), for the paper's planners AGD, DARP and MRTA.

    python benchmarks/bench_run_cpu.py --baseline ../main [--sizes 2,6,9,14] [--runs 8] [--rounds 2] [--polygon]
        [--population 24]

Runs: for each fleet size, a seeded sample of ``--runs`` fleets of that size from a Case Study I
variant with up to 5 robots per type (15 in all; k <= 9 robots are Case Study I fleets), on M1;
with ``--polygon`` (default on) also a seeded sample of ``--runs`` runs of the harbour study (the
holed, zoned L-shaped polygon map of ``data/studies/harbour.toml``), the row "harbour"; and a
seeded sample of ``--population`` runs of Case Study I itself (its own fleets of 1-9 robots, in the
proportions of its 1026 runs: the issue's "CPU per run on Case Study I's population"), the row "cs1".
Each side (this checkout, the baseline) runs in its own process: plan
(``simulation.run.plan_run``), execute (``execute_plan``), evaluate, as ``simulate`` does, timing
each stage with ``time.process_time``. The two processes take turns cell by cell (which goes
first alternates) for ``--rounds`` rounds, and each figure is the cell's best round, so that the
load of a shared machine falls on both sides alike. Prints mean CPU-s per run by stage, the total (stages +
energy-curve simplification, i.e. a whole simulate) and the ratio baseline / this.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PLANNERS = ("AGD", "DARP", "MRTA")
STAGES = ("planner", "executor", "evaluator", "total")


def sample(sizes: list[int], runs: int, seed: int, polygon: bool, population: int = 0) -> dict:
    """(planner, size or "harbour" or "cs1") -> run specs, the same on both sides (built from this
    checkout's studies)."""
    import numpy as np

    from milpdesign.model.catalog import PAPER_ROBOT_TYPES, load_catalog
    from milpdesign.model.study import load_study
    from milpdesign.tables.study_runs import study_runs
    base = load_study("cs1")
    constraints = dataclasses.replace(base.constraints, max_per_type={t: 5 for t in PAPER_ROBOT_TYPES}, max_total=15)
    specs = [s for *_, s in study_runs(dataclasses.replace(base, constraints=constraints), load_catalog())]
    rng = np.random.default_rng(seed)

    def draw(pool: list, k: int) -> list:
        return [pool[i] for i in sorted(rng.choice(len(pool), size=min(k, len(pool)), replace=False))]

    out = {}
    for planner in PLANNERS:
        for size in sizes:
            pool = [s for s in specs if s.planner == planner and len(s.robots) == size]
            out[(planner, size)] = draw(pool, runs)
    if polygon:
        harbour = [s for *_, s in study_runs(load_study("harbour"), load_catalog())]
        for planner in PLANNERS:
            pool = [s for s in harbour if s.planner == planner]
            out[(planner, "harbour")] = draw(pool, runs)
    if population:  # drawn last: the other rows' samples stay those of earlier versions of this script
        cs1 = [s for *_, s in study_runs(base, load_catalog())]
        for planner in PLANNERS:
            pool = [s for s in cs1 if s.planner == planner]
            out[(planner, "cs1")] = draw(pool, population)
    return out


def serve(specs_file: str) -> None:
    """Child process: for each cell name read on stdin, the mean CPU per stage of its runs (with
    the code on sys.path), one JSON line on stdout."""
    import pickle
    import time

    from simulation.evaluator import evaluate
    from simulation.run import execute_plan, plan_run, simplify_energy_curve
    with open(specs_file, "rb") as f:
        cells = pickle.load(f)

    def run(spec) -> tuple[float, ...]:
        t0 = time.process_time()
        plan = plan_run(spec)
        t1 = time.process_time()
        trajectories = execute_plan(spec, plan)
        t2 = time.process_time()
        evaluate(spec.world, list(spec.robots), trajectories, cell_m=spec.cell_m, dt_s=spec.dt_s)
        t3 = time.process_time()
        for traj in trajectories:
            simplify_energy_curve(traj.t_s, traj.energy_wh)
        return t1 - t0, t2 - t1, t3 - t2, time.process_time() - t0

    warmed = set()
    for (planner, size), specs in cells.items():  # imports, kernel compilation or cache loads out of the figures
        if (planner, size == "harbour") not in warmed:
            warmed.add((planner, size == "harbour"))  # the cs1 row shares the rectangle's warm-up
            run(specs[0])
    for line in sys.stdin:
        specs = cells[tuple(json.loads(line))]
        sums = [sum(stage) / len(specs) for stage in zip(*(run(spec) for spec in specs))]
        print(json.dumps(dict(zip(STAGES, sums))), flush=True)


@contextlib.contextmanager
def side_by_side(script: Path, baseline: Path, data_file: str):
    """{"baseline": process, "this": process}: ``script --serve data_file`` run with each checkout's
    code (its folder first on PYTHONPATH, nothing else inherited), ended when the block ends."""
    def start(root: Path) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, str(script.resolve()), "--baseline", str(root), "--serve", data_file],
                                cwd=root, text=True, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"})

    workers = {"baseline": start(baseline.resolve()), "this": start(ROOT)}
    try:
        yield workers
    finally:
        for worker in workers.values():
            worker.stdin.close()
            worker.wait()


def ask(worker: subprocess.Popen, request: str) -> dict:
    """One request line to a serving child, its one JSON line back."""
    worker.stdin.write(request + "\n")
    worker.stdin.flush()
    return json.loads(worker.stdout.readline())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, type=Path, help="checkout whose code is the baseline")
    parser.add_argument("--sizes", default="2,6,9,14")
    parser.add_argument("--runs", type=int, default=8, help="fleets per planner and size")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--polygon", action=argparse.BooleanOptionalAction, default=True,
                        help="also the harbour study's polygon map (row 'harbour')")
    parser.add_argument("--population", type=int, default=24,
                        help="runs per planner sampled from Case Study I itself (row 'cs1'; 0: none)")
    parser.add_argument("--serve", help=argparse.SUPPRESS)  # child mode
    args = parser.parse_args()
    if args.serve:
        serve(args.serve)
        return
    import pickle
    import tempfile
    sys.path.insert(0, str(ROOT))
    sizes = [int(s) for s in args.sizes.split(",")]
    cells = sample(sizes, args.runs, args.seed, args.polygon, args.population)
    best = {"this": {}, "baseline": {}}
    with tempfile.TemporaryDirectory() as tmp:
        specs_file = str(Path(tmp) / "specs.pkl")
        with open(specs_file, "wb") as f:
            pickle.dump(cells, f)
        with side_by_side(Path(__file__), args.baseline, specs_file) as workers:
            for round_ in range(args.rounds):
                for n, cell in enumerate(cells):
                    # alternate which side goes first, so neither always meets the same load
                    for side in (("baseline", "this") if (n + round_) % 2 == 0 else ("this", "baseline")):
                        figures = ask(workers[side], json.dumps(list(cell)))
                        old = best[side].get(cell)
                        best[side][cell] = figures if old is None or figures["total"] < old["total"] else old
    print(f"CPU-s per run, mean of {args.runs} fleets per cell ({args.population} in the cs1 row), "
          f"best of {args.rounds} rounds; ratio = baseline / this")
    stage_heads = " ".join(f"{s + ' base':>14} {s + ' this':>14}" for s in STAGES)
    print(f"{'planner':8} {'robots':>6} " + stage_heads + f" {'ratio':>6}")
    for planner in PLANNERS:
        for size in sizes + (["harbour"] if args.polygon else []) + (["cs1"] if args.population else []):
            a, b = best["baseline"][(planner, size)], best["this"][(planner, size)]
            row = " ".join(f"{a[s]:14.4f} {b[s]:14.4f}" for s in STAGES)
            print(f"{planner:8} {size:>6} {row} {a['total'] / b['total']:6.2f}")


if __name__ == "__main__":
    main()
