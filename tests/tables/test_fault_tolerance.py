"""A task's tolerate_failures (milpdesign.tables.fault_table, issue 37): a design meets it only if it
still meets the task when any k of its robots fail at 0, T/4, T/2 or 3T/4, with replanning."""
from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from simulation.store import ResultStore

import milpdesign as md
from milpdesign.decisions.robust import tables_at_risk
from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.study import load_study
from milpdesign.tables.design_table import build_design_table, requirement_time_s
from milpdesign.tables.fault_table import (
    FAILURE_FRACTIONS,
    FaultTable,
    case_runs,
    failure_cases,
    fault_tolerant_table,
    with_tolerance,
)
from milpdesign.tables.study_runs import StudyRuns

MINI_FAULTS = Path(__file__).resolve().parents[1] / "data" / "mini-faults.toml"
TOLERANT, PLAIN = "coverage 95%, one failure", "coverage 95%"


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    cache = tmp_path_factory.mktemp("faults")
    study = load_study(MINI_FAULTS)
    md.simulate(study, cache=cache, workers=1, progress=False)
    return study, cache


def _fleet_size(row) -> int:
    return int(row["n_aerial_m"] + row["n_ground"])


def test_failure_cases_are_every_k_subset_at_every_fraction():
    cases = failure_cases(4, 2, 200.0)
    assert len(cases) == 6 * len(FAILURE_FRACTIONS)
    assert {c.failed for c in cases} == {(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)}
    assert sorted({c.time_s for c in cases}) == [0.0, 50.0, 100.0, 150.0]
    assert failure_cases(2, 2, 200.0) == [] and failure_cases(3, 1, math.inf) == [] and failure_cases(3, 0, 1.0) == []


def test_a_single_robot_never_tolerates_its_own_failure(simulated):
    study, cache = simulated
    tables, _ = tables_at_risk(study, load_catalog(), cache_dir=cache)
    table = tables[TOLERANT]
    singles = table[table.apply(_fleet_size, axis=1) == 1]
    assert len(singles) and not singles["feasible"].any()
    assert singles["reason"].str.contains("a fleet of 1 cannot tolerate 1 failures").all()
    plain = tables[PLAIN]
    assert plain[plain.apply(_fleet_size, axis=1) == 1]["feasible"].any()  # they meet the task without


def test_the_tolerant_front_holds_only_fleets_of_two_or_more(simulated):
    study, cache = simulated
    fronts = md.solve(study, cache=cache).fronts
    sizes = [sum(d.count for d in p.types.values()) for p in fronts[TOLERANT].points]
    assert sizes and min(sizes) >= 2
    assert min(sum(d.count for d in p.types.values()) for p in fronts[PLAIN].points) == 1
    cheapest = min(p.cost_usd for p in fronts[PLAIN].points)
    assert min(p.cost_usd for p in fronts[TOLERANT].points) > cheapest


def test_the_tolerant_row_is_the_worst_case_over_the_nominal_run_and_every_failure(simulated):
    """Recomputed here from the stored runs: time = max over the nominal run and the case runs of
    the time to 95 %; feasible only if every case reaches it; energies never below nominal."""
    study, cache = simulated
    catalog = load_catalog()
    task = next(t for t in study.tasks if t.name == TOLERANT)
    runs = StudyRuns.build(study, catalog)
    listed = runs.on_maps({"S"})
    with ResultStore.open(cache) as store:
        nominal = build_design_table(study, task, catalog, store, runs=listed)
        fault = fault_tolerant_table(study, task, catalog, store, nominal, runs)
        cases = case_runs(task, nominal, listed)
        rows = list(dict.fromkeys((p, f) for f, p, _, _ in listed))
        checked = 0
        for r, row in enumerate(rows):
            if not cases[row]:
                continue
            results = store.get_many([case_list[0][3].key for _, case_list in cases[row]])
            times = [requirement_time_s(results[case_list[0][3].key], task.requirements[0])[0]
                     for _, case_list in cases[row]]
            expected = max([nominal.at[r, "time_s"], *times])
            got = fault.table.iloc[r]
            assert got["feasible"] == math.isfinite(expected)
            if got["feasible"]:
                assert got["time_s"] == expected
                energy = [c for c in got.index if c.startswith("energy_wh_")]
                assert (got[energy].to_numpy(float) >= nominal.iloc[r][energy].to_numpy(float)).all()
                assert fault.critical[r].startswith("robot ") and " at " in fault.critical[r]
            assert fault.cases[r] == len(cases[row]) == 4 * _fleet_size(nominal.iloc[r])
            checked += 1
    assert checked >= 10


def test_with_tolerance_keeps_the_larger_budget_and_either_infeasibility():
    types = ["aerial_m", "ground"]

    def frame(rows):
        return pd.DataFrame([{"planner": "AGD", "n_aerial_m": n, "actuation_aerial_m": "V1" if n else "",
                              "n_ground": 1, "actuation_ground": "V1", "feasible": ok, "time_s": t,
                              "energy_wh_aerial_m": e, "energy_wh_ground": e, "reason": why}
                             for n, ok, t, e, why in rows])
    risk = frame([(1, True, 100.0, 5.0, ""), (1, True, 80.0, 9.0, ""), (2, True, 50.0, 3.0, ""),
                  (0, False, math.inf, 1.0, "slow")])
    tolerant = frame([(1, True, 90.0, 6.0, ""), (2, False, math.inf, 4.0, "fails when robot 0"),
                      (0, True, 70.0, 2.0, "")])
    fault = FaultTable(1, tolerant, tolerant, ("", "", ""), (8, 12, 4))
    out = with_tolerance(risk, fault, types)
    assert out["time_s"].tolist() == [100.0, 90.0, math.inf, math.inf]
    assert out["energy_wh_aerial_m"].tolist()[:2] == [6.0, 9.0]
    assert out["feasible"].tolist() == [True, True, False, False]
    assert out.at[2, "reason"] == "fails when robot 0" and out.at[3, "reason"] == "slow"


def test_a_task_without_tolerate_failures_keeps_its_table(simulated):
    study, cache = simulated
    catalog = load_catalog()
    tables, _ = tables_at_risk(study, catalog, cache_dir=cache, task=PLAIN)
    with ResultStore.open(cache) as store:
        nominal = build_design_table(study, study.tasks[1], catalog, store)
    pd.testing.assert_frame_equal(tables[PLAIN], nominal)


@pytest.mark.parametrize("value, why", [(-1, r"in \[0, 8\]"), (1.5, "integer"), (9, r"in \[0, 8\]")])
def test_tolerate_failures_out_of_range_is_one_line(tmp_path, value, why):
    path = tmp_path / "bad.toml"
    path.write_text(MINI_FAULTS.read_text().replace("tolerate_failures = 1", f"tolerate_failures = {value}"))
    with pytest.raises(InputError, match=f"tolerate_failures.*{why}"):
        load_study(path)


# --- cs1-faults (slow: about 7,000 runs, replanned missions and failure cases, unless the store holds them) ---
@pytest.mark.slow
def test_cs1_faults_tolerant_front_and_what_replanning_buys():
    from milpdesign.decisions.robust import FAIL_LEVEL, robust_analysis
    from milpdesign.tables.store_access import cache_path

    study = load_study(MINI_FAULTS.parents[2] / "data" / "studies" / "cs1-faults.toml")
    cache = cache_path()
    md.simulate(study, cache=cache, progress=False)
    result = md.solve(study, cache=cache)
    plain, tolerant = (result.fronts[t.name] for t in study.tasks)
    assert min(sum(d.count for d in p.types.values()) for p in tolerant.points) >= 2
    assert min(p.cost_usd for p in tolerant.points) > min(p.cost_usd for p in plain.points)
    analysis = robust_analysis(study, load_catalog(), plain, cache_dir=cache)
    designs = analysis.replanning.designs
    assert all(v.met >= math.ceil(FAIL_LEVEL * v.n - 1e-9) for v in designs)
    assert sum(v.met - v.met_without for v in designs) > 0  # replanning saves missions overall
