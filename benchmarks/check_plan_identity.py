"""Bit-identity check of the paper's planners against a baseline checkout (e.g. main).

    python benchmarks/check_plan_identity.py --baseline ../main [--per-study 300] [--polygon 30] [--simulate 40]
        [--planners AGD,DARP,MRTA]

Run specs: every run of Case Study I and a seeded sample of ``--per-study`` runs from each of
Case Studies II-IV (``milpdesign.tables.design_table.study_runs``), plus ``--scaled`` runs of a Case
Study I variant with up to 5 robots per type (10-15 robots), plus ``--polygon`` of those fleets
on the holed L-shaped map of ``bench_planners.py`` for each planner (the case studies' maps are
rectangles, so the polygon code paths need their own runs). Each side (this checkout and the
baseline's) plans them in its own process (``simulation.run.plan_run``) and pickles the
waypoints; for a sample of ``--simulate`` specs it also runs the whole ``simulate`` and keeps the
robots' durations and energy curves and the evaluation's coverage and exposure arrays. The script
prints the number of specs compared and of mismatches (waypoint arrays compared with
``numpy.array_equal``: bit for bit, shape included) and exits 1 on any mismatch.
"""
from __future__ import annotations

import argparse
import dataclasses
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def sample_specs(per_study: int, scaled: int, polygon: int, seed: int):
    import numpy as np
    from bench_planners import HOLED

    from simulation.run import RunSpec

    from milpdesign.model.catalog import PAPER_ROBOT_TYPES, load_catalog
    from milpdesign.model.study import load_study
    from milpdesign.tables.study_runs import study_runs
    catalog = load_catalog()
    rng = np.random.default_rng(seed)
    specs = [s for *_, s in study_runs(load_study("cs1"), catalog)]
    for name in ("cs2", "cs3", "cs4"):
        runs = [s for *_, s in study_runs(load_study(name), catalog)]
        specs += [runs[i] for i in sorted(rng.choice(len(runs), size=min(per_study, len(runs)), replace=False))]
    base = load_study("cs1")
    constraints = dataclasses.replace(base.constraints, max_per_type={t: 5 for t in PAPER_ROBOT_TYPES}, max_total=15)
    big = [s for *_, s in study_runs(dataclasses.replace(base, constraints=constraints), catalog)
           if len(s.robots) >= 10]
    specs += [big[i] for i in sorted(rng.choice(len(big), size=min(scaled, len(big)), replace=False))]
    # The case studies' maps are rectangles: the polygon code paths run on the holed L-shaped map.
    fleets = [s for s in specs if s.planner == "AGD"]
    for i in sorted(rng.choice(len(fleets), size=min(polygon, len(fleets)), replace=False)):
        specs += [RunSpec.build(HOLED, planner, fleets[i].robots, seed=fleets[i].seed)
                  for planner in ("AGD", "DARP", "MRTA")]
    return specs


def outputs(specs_file: str, n_simulate: int, out_file: str) -> None:
    """Child process: plan every spec (and simulate the first ``n_simulate``) with the code on
    sys.path, pickle plain arrays."""
    import numpy as np

    import simulation
    from simulation.run import plan_run, simulate
    print(f"planning with {Path(simulation.__file__).parent}", file=sys.stderr)
    with open(specs_file, "rb") as f:
        specs = pickle.load(f)
    out = []
    for k, spec in enumerate(specs):
        plan = plan_run(spec)
        record = {"waypoints": [np.asarray(w) for w in plan.waypoints], "notes": plan.notes}
        if k < n_simulate:
            res = simulate(spec)
            ev = res.evaluation
            robots = [(r.n_waypoints, r.duration_s, r.energy_t_s, r.energy_wh) for r in res.robots]
            record["simulate"] = (res.status, robots, ev.coverage_fractions, ev.coverage_times_s, ev.final_coverage,
                                  ev.exposure_t_s, ev.exposure)
        out.append(record)
    with open(out_file, "wb") as f:
        pickle.dump(out, f)


def same(a, b) -> bool:
    import numpy as np
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return isinstance(b, float) and (a == b or (a != a and b != b))
    return a == b


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, type=Path, help="checkout whose code is the reference")
    parser.add_argument("--per-study", type=int, default=300)
    parser.add_argument("--scaled", type=int, default=60)
    parser.add_argument("--polygon", type=int, default=30, help="fleets also planned on a holed polygon map")
    parser.add_argument("--simulate", type=int, default=40, help="specs (a seeded sample) also simulated whole")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--planners", default="AGD,DARP,MRTA", help="compare only these planners' specs")
    parser.add_argument("--outputs", nargs=3, help=argparse.SUPPRESS)  # child mode
    args = parser.parse_args()
    if args.outputs:
        outputs(args.outputs[0], int(args.outputs[1]), args.outputs[2])
        return
    import numpy as np
    sys.path.insert(0, str(ROOT))
    planners = set(args.planners.split(","))
    sampled = sample_specs(args.per_study, args.scaled, args.polygon, args.seed)
    unknown = sorted(planners - {s.planner for s in sampled})
    if unknown:  # e.g. lower-case names: nothing of theirs would be compared, and the check would pass
        sys.exit(f"--planners: no sampled spec has planner {', '.join(unknown)}; "
                 f"sampled: {', '.join(sorted({s.planner for s in sampled}))}")
    specs = [s for s in sampled if s.planner in planners]
    # Simulate a sample spread over the list: put it first so both children agree on which.
    rng = np.random.default_rng(args.seed + 1)
    pick = set(rng.choice(len(specs), size=min(args.simulate, len(specs)), replace=False).tolist())
    specs = [specs[i] for i in sorted(pick)] + [s for i, s in enumerate(specs) if i not in pick]
    with tempfile.TemporaryDirectory() as tmp:
        specs_file = str(Path(tmp) / "specs.pkl")
        with open(specs_file, "wb") as f:
            pickle.dump(specs, f)
        results = []
        for side, root in (("this", ROOT), ("baseline", args.baseline.resolve())):
            out_file = str(Path(tmp) / f"{side}.pkl")
            subprocess.run([sys.executable, str(Path(__file__).resolve()), "--baseline", str(root),
                            "--outputs", specs_file, str(len(pick)), out_file],
                           cwd=root, env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}, check=True)
            with open(out_file, "rb") as f:
                results.append(pickle.load(f))
    mine, ref = results
    bad_plans = [k for k in range(len(specs)) if not same(mine[k]["waypoints"], ref[k]["waypoints"])
                 or mine[k]["notes"] != ref[k]["notes"]]
    bad_runs = [k for k in range(len(pick)) if not same(mine[k]["simulate"], ref[k]["simulate"])]
    by_planner = {}
    for spec in specs:
        by_planner[spec.planner] = by_planner.get(spec.planner, 0) + 1
    print(f"plans compared: {len(specs)} {by_planner}; waypoint mismatches: {len(bad_plans)}")
    print(f"whole runs compared (times, energy curves, coverage, exposure): {len(pick)}; mismatches: {len(bad_runs)}")
    for k in (bad_plans + bad_runs)[:10]:
        print(f"  mismatch: {specs[k].planner} {specs[k].world.name} {len(specs[k].robots)} robots "
              f"key {specs[k].key[:12]}")
    sys.exit(1 if bad_plans or bad_runs else 0)


if __name__ == "__main__":
    main()
