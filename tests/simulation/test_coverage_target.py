"""MRTA's subregion coverage target follows the task's required coverage (and only MRTA's keys move)."""
from __future__ import annotations

import json

from simulation.model import MapSpec
from simulation.planners import COVERAGE_MARGIN, coverage_target
from simulation.run import RunSpec, simulate
from tests.support.fleets import robot

from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import study_runs

WORLD = MapSpec("small", 120.0, 240.0)


def test_only_mrta_runs_carry_the_study_target():
    runs = study_runs(load_study("cs1"), load_catalog())
    targets = {(planner, spec.coverage_target) for _, planner, _, spec in runs}
    assert targets == {("AGD", None), ("DARP", None), ("MRTA", 0.97)}  # 0.95 + 0.02
    agd = next(spec for _, planner, _, spec in runs if planner == "AGD")
    assert "coverage_target" not in json.loads(agd.canonical_json())  # AGD / DARP keys unchanged


def test_maps_without_a_coverage_requirement_keep_the_default():
    runs = study_runs(load_study("cs4"), load_catalog())
    by_map = {m: {s.coverage_target for _, p, m2, s in runs if p == "MRTA" and m2 == m} for m in ("M1", "M2")}
    assert by_map == {"M1": {0.97}, "M2": {None}}  # M2 only has a detection requirement


def test_target_is_part_of_the_key_and_capped():
    fleet = [robot("aerial_l")]
    keys = {RunSpec.build(WORLD, "MRTA", fleet, coverage_target=t).key for t in (None, 0.97, 0.99)}
    assert len(keys) == 3
    assert coverage_target("MRTA", 0.99) == 1.0 and coverage_target("MRTA", 0.9) == 0.9 + COVERAGE_MARGIN


def test_mrta_reaches_a_higher_required_coverage():
    fleet = [robot("aerial_l"), robot("ground")]
    low, high = (simulate(RunSpec.build(WORLD, "MRTA", fleet, coverage_target=t)) for t in (0.9, 0.99))
    assert low.ok and high.ok
    assert high.evaluation.final_coverage >= 0.99 > low.evaluation.final_coverage
    # the same ergodic trajectories, stopped later: the lower target's coverage level is met at
    # about the same time (Douglas-Peucker of a longer path may move waypoints by < 0.2 r_s)
    t_low, t_high = (r.evaluation.time_to_coverage_s(0.9) for r in (low, high))
    assert abs(t_high - t_low) <= 0.05 * t_low


def test_new_planners_plan_for_the_required_coverage_and_carry_a_version_in_their_keys():
    # DARP-W / AGD-W are scored by the executed time to the task's coverage (no margin); their run
    # keys carry the target and the algorithm's version, so a changed algorithm is re-simulated,
    # while the paper's AGD / DARP keys hold neither.
    from simulation.planners import PLANNER_VERSIONS
    assert coverage_target("DARP-W", 0.95) == 0.95 and coverage_target("AGD-W", 0.9) == 0.9
    world = MapSpec("m", 100.0, 200.0)
    fleet = [robot("aerial_l", "V1")]
    for planner in ("DARP-W", "AGD-W"):
        content = RunSpec.build(world, planner, fleet, coverage_target=0.95).canonical()
        assert content["planner_version"] == PLANNER_VERSIONS[planner] and content["coverage_target"] == 0.95
    for planner in ("AGD", "DARP"):
        assert "planner_version" not in RunSpec.build(world, planner, fleet).canonical()
