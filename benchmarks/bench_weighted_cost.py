"""CPU seconds per DARP-W / AGD-W run inside a study, polygon maps side by side with a rectangle
(issue 23), and the cold single run of 3 + 3 + 3 robots.

    python benchmarks/bench_weighted_cost.py [--study data/studies/harbour-hetero.toml] [--planners DARP-W,AGD-W]
    python benchmarks/bench_weighted_cost.py --cold [--planners DARP-W,AGD-W]

Study mode: for each map of the study and for Case Study I's 400 m x 800 m rectangle M1 of about
the same area, every fleet of the study's fleet space is simulated (``simulation.run.simulate``,
no store) in one process, in the study's order, with the per-process sub-fleet memo emptied at
the start of each (planner, map): as one worker simulates a study. Prints mean CPU-s per run
(``time.process_time``) per planner and map and the polygon / rectangle ratio.

Cold mode: one run of 3 aerial_m V1 + 3 aerial_l V1 + 3 ground V1 on M1 per planner, each in a
fresh process (nothing memoised, modules imported before the clock starts).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

COLD = """
import time
from milpdesign.model.catalog import load_catalog
from simulation.model import MapSpec
from simulation.run import RunSpec, simulate
import simulation.planners.{module}
catalog = load_catalog()
robots = [catalog.robot_spec(t, "V1") for t in ("aerial_m", "aerial_l", "ground") for _ in range(3)]
spec = RunSpec.build(MapSpec("M1", 400.0, 800.0), "{planner}", robots, coverage_target=0.95)
tic = time.process_time()
result = simulate(spec)
print(time.process_time() - tic, result.evaluation.time_to_coverage_s(0.95))
"""


def study_mode(study_path: str, planners: list[str]) -> None:
    from simulation.model import MapSpec
    from simulation.planners import coverage_target
    from simulation.planners.weighted import clear_subfleet_plans
    from simulation.run import RunSpec, simulate

    from milpdesign.model.catalog import load_catalog
    from milpdesign.model.study import load_study
    from milpdesign.tables.study_runs import required_coverage

    study, catalog = load_study(study_path), load_catalog()
    fleets, sim = study.fleets(catalog), study.simulation
    coverage = max(required_coverage(study).values())
    worlds = {"M1 (rectangle)": MapSpec("M1", 400.0, 800.0), **{name: study.maps[name] for name in study.task_maps()}}
    print(f"{study.name}: {len(fleets)} fleets per planner and map, CPU-s per run")
    print(f"{'planner':8} " + " ".join(f"{name:>16}" for name in worlds) + "  polygon / rectangle")
    for planner in planners:
        means = []
        for _name, world in worlds.items():
            clear_subfleet_plans()
            total = 0.0
            for fleet in fleets:
                robots = [catalog.robot_spec(t, v) for t, v in fleet.robots()]
                spec = RunSpec.build(world, planner, robots, cell_m=sim.cell_m, dt_s=sim.dt_s, ds_m=sim.ds_m,
                                     seed=sim.seed, coverage_target=coverage_target(planner, coverage))
                tic = time.process_time()
                simulate(spec)
                total += time.process_time() - tic
            means.append(total / len(fleets))
        ratios = ", ".join(f"{m / means[0]:.2f}" for m in means[1:])
        print(f"{planner:8} " + " ".join(f"{m:16.3f}" for m in means) + f"  {ratios}")


def cold_mode(planners: list[str]) -> None:
    modules = {"DARP-W": "darp_weighted", "AGD-W": "agd_weighted"}
    for planner in planners:
        code = COLD.format(module=modules[planner], planner=planner)
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                             cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": ""}).stdout.split()
        print(f"{planner}: cold 3 + 3 + 3 run {float(out[0]):.2f} CPU-s, time to 95 % {float(out[1]):.1f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default=str(ROOT / "data" / "studies" / "harbour-hetero.toml"))
    parser.add_argument("--planners", default="DARP-W,AGD-W")
    parser.add_argument("--cold", action="store_true")
    args = parser.parse_args()
    planners = args.planners.split(",")
    cold_mode(planners) if args.cold else study_mode(args.study, planners)


if __name__ == "__main__":
    main()
