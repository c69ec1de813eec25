"""Tightness and oracle-prunable fraction of the lower bounds (milpdesign.tables.bounds) on a
study's committed design table, per planner: simulated / bound for time, fleet energy and cost,
and the share of rows whose lower-bound point a committed front point strictly dominates (what
a lazy solve that knew the front could skip). No simulation for the physics bound; ``--runs``
also plans and executes every row (the run bound), timing it against the rows' full runs.

    PYTHONPATH=. python benchmarks/bench_bounds.py cs1 [--runs]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from milpdesign.decisions.lazy_front import lower_bound_points, strictly_dominated
from milpdesign.model.catalog import load_catalog
from milpdesign.model.objectives import OBJECTIVES, nondominated_mask
from milpdesign.model.problem import DesignProblem
from milpdesign.model.study import load_study
from milpdesign.solvers.row_design import candidate_mask, row_objectives
from milpdesign.tables.bounds import physics_bounds, run_bounds
from milpdesign.tables.study_runs import StudyRuns


def committed_table(name: str, catalog) -> pd.DataFrame:
    types = catalog.robot_types
    table = pd.read_csv(f"reports/{name}/design_table.csv", keep_default_na=False,
                        dtype={f"actuation_{t}": str for t in types})
    table["time_s"] = table["time_s"].astype(float)
    table["feasible"] = table["feasible"].astype(str) == "True"
    return table


def summarise(label, study, table, truth, front, bounds, catalog):
    lb, _ = lower_bound_points(bounds, catalog, study.constraints)
    feasible = table["feasible"].to_numpy()
    pruned = strictly_dominated(lb, front)
    print(f"{label}: rows above the simulated value (must be 0): "
          f"{int((lb[feasible] > truth[feasible] * (1 + 1e-12)).any(axis=1).sum())}")
    for planner in study.planners:
        mine = (table["planner"] == planner).to_numpy()
        ratio = {o: truth[mine & feasible, j] / np.maximum(lb[mine & feasible, j], 1e-12)
                 for j, o in enumerate(OBJECTIVES)}
        print(f"  {planner:5s} time {np.median(ratio['time_s']):5.2f} [{ratio['time_s'].min():.2f}-"
              f"{ratio['time_s'].max():.2f}]  energy {np.median(ratio['energy_wh']):5.2f} "
              f"[{ratio['energy_wh'].min():.2f}-{ratio['energy_wh'].max():.2f}]  cost "
              f"{np.median(ratio['cost_usd']):.3f}  prunable {pruned[mine].mean():6.1%}")
    print(f"  all   prunable {int(pruned.sum())} of {len(pruned)} ({pruned.mean():.1%})")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("study")
    parser.add_argument("--runs", action="store_true", help="also the run bound (plans and executes every row)")
    args = parser.parse_args()
    study, catalog = load_study(args.study), load_catalog()
    table = committed_table(study.name, catalog)
    problem = DesignProblem(table, catalog, study.constraints)
    values = row_objectives(problem)
    truth = values.matrix()
    admitted = truth[candidate_mask(problem, values)]
    front = admitted[nondominated_mask(admitted)]
    print(f"{study.name}: {len(table)} rows, {len(front)} on the front ({len(front) / len(table):.1%})")
    rows = [(p, f) for p in study.planners for f in study.fleets(catalog)]
    task = study.tasks[0]
    summarise("physics bound", study, table, truth, front, physics_bounds(study, task, catalog, rows), catalog)
    if args.runs:
        runs = StudyRuns.build(study, catalog)
        specs = {(p, f, m): s for f, p, m, s in runs.nominal}
        start = time.process_time()
        bounds = run_bounds(study, task, catalog, rows,
                            lambda p, f: {r.map: specs[(p, f, r.map)] for r in task.requirements})
        cpu_s = time.process_time() - start
        summarise("run bound (plan + execute + coarse raster)", study, table, truth, front, bounds, catalog)
        print(f"  run bound CPU: {cpu_s:.1f} s for {len(rows)} rows")


if __name__ == "__main__":
    main()
