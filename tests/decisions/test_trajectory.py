"""Trajectory export: the study's own run, every sample, and the CSV the CLI writes."""
from __future__ import annotations

import csv

import numpy as np
import pytest
import shapely

from simulation.geometry import blocked_area
from simulation.run import simulate

from milpdesign.cli import main
from milpdesign.decisions.trajectory import COLUMNS, run_trajectories
from milpdesign.model.catalog import load_catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import study_runs

CATALOG = load_catalog()


def test_export_is_the_study_run_and_matches_its_stored_energy():
    study = load_study("harbour")
    fleet = Fleet.parse("1 aerial_m V1 + 2 ground V2")
    run = run_trajectories(study, CATALOG, "DARP", fleet)
    keys = {f: spec.key for f, planner, _, spec in study_runs(study, CATALOG) if planner == "DARP"}
    assert run.spec.key == keys[fleet]
    result = simulate(run.spec)
    assert [r.final_energy_wh for r in result.robots] == pytest.approx([t.energy_wh[-1] for t in run.trajectories])
    assert [r.duration_s for r in result.robots] == pytest.approx([t.duration_s for t in run.trajectories])


def test_cli_writes_every_sample_and_ground_rows_stay_out_of_the_yard(tmp_path, capsys):
    out = tmp_path / "traj.csv"
    assert main(["trajectory", "harbour", "--planner", "DARP", "--fleet", "1 aerial_m V1 + 2 ground V2",
                 "--csv", str(out)]) == 0
    with out.open() as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == COLUMNS
    data = rows[1:]
    assert {r[1] for r in data} == {"aerial_m", "ground"} and {r[0] for r in data} == {"0", "1", "2"}
    world = load_study("harbour").maps["harbour"]
    ground = np.array([[float(r[3]), float(r[4])] for r in data if r[1] == "ground"])
    assert not shapely.contains_xy(blocked_area(world, "ground"), ground[:, 0], ground[:, 1]).any()
    for robot in "012":
        t = np.array([float(r[2]) for r in data if r[0] == robot])
        e = np.array([float(r[7]) for r in data if r[0] == robot])
        assert t[0] == 0.0 and np.all(np.diff(t) >= 0) and np.all(np.diff(e) >= 0)
    with pytest.raises(SystemExit) as exit_info:  # argparse refuses an unregistered planner
        main(["trajectory", "harbour", "--planner", "STC", "--fleet", "1 ground V1", "--csv", str(out)])
    assert exit_info.value.code == 2 and "unknown planner 'STC'" in capsys.readouterr().err


@pytest.mark.parametrize("planner", ["AGD", "DARP", "MRTA", "AGD-W", "DARP-W"])
def test_exported_samples_reproduce_the_stored_runs_coverage_time(planner):
    """The export is the design table's run (same key, coverage target included: the weighted
    planners and MRTA plan for it) and its samples give that run's coverage time."""
    from simulation.evaluator import evaluate

    study = load_study("cs1-hetero")
    fleet = Fleet.parse("1 aerial_m V1 + 1 ground V2")
    run = run_trajectories(study, CATALOG, planner, fleet)
    keys = {f: spec.key for f, p, _, spec in study_runs(study, CATALOG) if p == planner}
    assert run.spec.key == keys[fleet]
    stored = simulate(run.spec)
    again = evaluate(run.spec.world, list(run.spec.robots), run.trajectories, cell_m=run.spec.cell_m,
                     dt_s=run.spec.dt_s)
    assert again.time_to_coverage_s(0.95) == stored.evaluation.time_to_coverage_s(0.95)
