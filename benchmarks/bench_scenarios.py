"""A sampled mission against a full run where the plan is shared (issue 24).

For runs of cs1-robust (two fleets per planner), measures side by side the process CPU seconds of
the full nominal run (planner, executor, evaluator; the plan memo emptied first) and of one of
its missions flown on the shared plan (executor with the perturbations, evaluator), and prints
the per-run ratio and the total ratio. CPU time, so the numbers hold on a loaded machine.

    PYTHONPATH=. python benchmarks/bench_scenarios.py [--fleets 2] [--repeat 3]
"""
from __future__ import annotations

import argparse
import time
from functools import partial
from pathlib import Path

from simulation import run as run_module
from simulation.run import simulate

from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import scenario_spec, study_runs

STUDY = Path(__file__).resolve().parents[1] / "data" / "studies" / "cs1-robust.toml"


def cpu_s(fn) -> float:
    start = time.process_time()
    fn()
    return time.process_time() - start



def _unplanned(spec):
    """A run from scratch: this process's plan memo cleared first."""
    run_module._plans.clear()
    return simulate(spec)

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fleets", type=int, default=2, help="fleets per planner")
    parser.add_argument("--repeat", type=int, default=3, help="timings per run (the least is kept)")
    args = parser.parse_args()
    study, catalog = load_study(STUDY), load_catalog()
    runs = study_runs(study, catalog)
    picked = []
    for planner in study.planners:
        own = [r for r in runs if r[1] == planner]
        picked += [own[len(own) // 3], own[2 * len(own) // 3]][:args.fleets]
    simulate(picked[0][3])  # imports and caches warmed once, outside the timings
    total_full = total_mission = 0.0
    print(f"{'planner':8s} {'fleet':34s} {'full CPU-s':>10s} {'mission CPU-s':>13s} {'ratio':>6s}")
    for fleet, planner, _, spec in picked:
        mission = scenario_spec(study, spec, 0)
        full = min(cpu_s(partial(_unplanned, spec)) for _ in range(args.repeat))
        simulate(spec)  # the plan is now in this process's memo, as when a worker flies the missions
        flown = min(cpu_s(partial(simulate, mission)) for _ in range(args.repeat))
        total_full, total_mission = total_full + full, total_mission + flown
        print(f"{planner:8s} {fleet.label:34s} {full:10.3f} {flown:13.3f} {flown / full:6.2f}")
    print(f"total: full runs {total_full:.2f} CPU-s, missions on the shared plan {total_mission:.2f} CPU-s, "
          f"ratio {total_mission / total_full:.2f}")


if __name__ == "__main__":
    main()
