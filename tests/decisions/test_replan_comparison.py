"""What replanning buys a study (decisions.robust.replan_comparison) and the fault-tolerance
section of a report (decisions.robust.fault_analysis, report.robust), on small studies."""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

from simulation.store import ResultStore

import milpdesign as md
from milpdesign.decisions.robust import FAIL_LEVEL, RISK_LEVELS, fault_analysis, robust_analysis
from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from milpdesign.report.robust import render_fault_section, render_robust_section
from milpdesign.solvers.risk import design_row
from milpdesign.tables.fault_table import mission_specs, without_replanning
from milpdesign.tables.risk_table import scenario_tables
from milpdesign.tables.study_runs import StudyRuns

DATA = Path(__file__).resolve().parents[1] / "data"
MINI_ROBUST = DATA / "mini-robust.toml"


@pytest.fixture(scope="module")
def replanned(tmp_path_factory):
    """mini-robust with replan = true, simulated (its missions with and without replanning)."""
    folder = tmp_path_factory.mktemp("replan")
    path = folder / "mini-replan.toml"
    path.write_text(MINI_ROBUST.read_text().replace('name = "mini-robust"', 'name = "mini-replan"')
                    .replace("resample_targets = true", "resample_targets = true\nreplan = true"))
    study = load_study(path)
    md.simulate(study, cache=folder / "cache", workers=1, progress=False)
    return study, folder / "cache"


def test_a_replanning_study_flies_its_missions_both_ways_and_a_plain_one_once():
    catalog = load_catalog()
    plain = StudyRuns.build(load_study(MINI_ROBUST), catalog)
    assert without_replanning(plain) is None and mission_specs(plain) == plain.specs()
    study = load_study(MINI_ROBUST)
    replanning = StudyRuns.build(replace(study, uncertainty=replace(study.uncertainty, replan=True)), catalog)
    specs = mission_specs(replanning)
    assert len(specs) == len(plain.specs()) + len(plain.nominal) * study.uncertainty.scenarios
    assert {s.key for s in plain.specs()} < {s.key for s in specs}  # the plain study's runs are among them


def test_fronts_without_replanning_are_the_fronts_of_the_study_that_does_not_replan(replanned):
    study, cache = replanned
    catalog = load_catalog()
    nominal = md.solve(study, cache=cache).fronts[study.tasks[0].name]
    analysis = robust_analysis(study, catalog, nominal, cache_dir=cache)
    assert analysis.replanning is not None
    plain = load_study(MINI_ROBUST)
    for level in RISK_LEVELS:
        expected = md.solve(plain, cache=cache, risk=level, task=plain.tasks[0].name).fronts[plain.tasks[0].name]
        got = analysis.replanning.fronts_without[level]
        pd.testing.assert_frame_equal(got.to_frame(), expected.to_frame())
    assert robust_analysis(plain, catalog, md.solve(plain, cache=cache).fronts[plain.tasks[0].name],
                           cache_dir=cache).replanning is None


def test_replanning_changes_only_missions_in_which_a_robot_dropped_out(replanned):
    """A mission without a dropout flies the same with and without replanning, so the missions met
    by a design differ by at most its missions with a dropout; and replanning saves some."""
    study, cache = replanned
    catalog = load_catalog()
    task = study.tasks[0]
    nominal = md.solve(study, cache=cache).fronts[task.name]
    analysis = robust_analysis(study, catalog, nominal, cache_dir=cache)
    runs = StudyRuns.build(study, catalog)
    with ResultStore.open(cache) as store:
        missions = scenario_tables(study, task, catalog, store, runs=runs)
    designs = analysis.replanning.designs
    assert designs and len(designs) == len(analysis.risk_fronts[FAIL_LEVEL].points)
    for v, point in zip(designs, analysis.risk_fronts[FAIL_LEVEL].points, strict=True):
        dropped = int((missions.dropped[design_row(missions, point)] > 0).sum())
        assert abs(v.met - v.met_without) <= dropped
        assert v.met >= math.ceil(FAIL_LEVEL * v.n - 1e-9)  # chosen over the replanned missions
    assert any(v.met > v.met_without for v in designs)
    text = "\n".join(render_robust_section(study, analysis, cache))
    assert "### What replanning buys" in text and "survivors re-plan" in text


def test_the_fault_section_names_the_critical_failure_of_every_tolerant_design(tmp_path):
    study = load_study(DATA / "mini-faults.toml")
    md.simulate(study, cache=tmp_path, workers=1, progress=False)
    catalog = load_catalog()
    fronts = md.solve(study, cache=tmp_path).fronts
    with ResultStore.open(tmp_path) as store:
        analysis = fault_analysis(study, catalog, fronts, runs=StudyRuns.build(study, catalog), store=store)
    assert analysis.k == 1 and analysis.tolerant is fronts["coverage 95%, one failure"]
    assert len(analysis.designs) == len(analysis.tolerant.points)
    for v in analysis.designs:
        assert v.tolerant_time_s >= v.nominal_time_s and v.time_s >= v.nominal_time_s
        assert v.critical.startswith("robot ") and v.critical.endswith(("at 0", "at T/4", "at T/2", "at 3T/4"))
    singles = [p for p in analysis.nominal.points if sum(d.count for d in p.types.values()) == 1]
    assert singles and {f"{p.planner}: {p.fleet_label}" for p in singles} <= {v.label for v in analysis.fragile}
    text = "\n".join(render_fault_section(analysis))
    assert "A single robot cannot tolerate its own loss." in text
    assert all(v.label in text for v in analysis.designs)
    plain = load_study(MINI_ROBUST)
    with ResultStore.open(tmp_path) as store:
        assert fault_analysis(plain, catalog, {}, runs=StudyRuns.build(plain, catalog), store=store) is None
