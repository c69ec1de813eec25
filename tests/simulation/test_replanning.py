"""Replanning after a failure (simulation.planners.replan, issue 37): off by default and then
byte for byte today's runs; on, the survivors take over the uncovered remainder."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from simulation.evaluator import first_visit_times_s, raster_shape
from simulation.geometry import free_area
from simulation.model import MapSpec
from simulation.planners import PLANNER_MODULES, coverage_target
from simulation.planners.replan import remainder_world
from simulation.run import RunSpec, fly_plan, plan_run, simulate
from simulation.scenarios import REPLAN_VERSION, Scenario, commanded_failure

from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import StudyRuns

robot = load_catalog().robot_spec
WORLD = MapSpec("S", 120.0, 160.0)
FLEET = (robot("aerial_m", "V1"), robot("aerial_m", "V1"), robot("ground", "V1"))
MINI_ROBUST = Path(__file__).resolve().parents[2] / "tests" / "data" / "mini-robust.toml"


def _record_digest(result) -> str:
    """SHA-256 of a run record without its timings (what the store keeps of the run's content)."""
    meta, arrays = result.to_record()
    for name in ("runtimes_s", "total_s", "cpu_s"):
        meta.pop(name)
    h = hashlib.sha256(json.dumps(meta, sort_keys=True).encode())
    for name in sorted(arrays):
        h.update(name.encode())
        h.update(np.ascontiguousarray(arrays[name], float).tobytes())
    return h.hexdigest()


def _spec(planner, robots=FLEET, scenario=None):
    target = coverage_target(planner, 0.95)
    return RunSpec.build(WORLD, planner, list(robots), cell_m=4.0, coverage_target=target, scenario=scenario)


# --- replan = false: today's runs ----------------------------------------------------------------

def test_without_replan_the_study_keys_and_records_are_todays():
    """Pinned from the code before replanning existed: every key of mini-robust (180 runs) and the
    records of three missions whose aerial robot drops out mid-mission."""
    specs = StudyRuns.build(load_study(MINI_ROBUST), load_catalog()).specs()
    assert hashlib.sha256("".join(s.key for s in specs).encode()).hexdigest() == \
        "649ce1e96db24514e43f6668ed60677bb9991671a2d362ec2772b9887dcb366b"
    pinned = {"06b40e6228a3": "5239d9b9520dc30416336f36d55fab011e1e9404b9893e875f84a3125fc0888f",
              "47d02cc9f281": "045e14bc99c8ee4029beff5a73a3a10efc93c3cdef7f47192bce8b8aff1e5744",
              "9a59c6231d51": "0a292f7e08242470c6cb9b0833307ff74e3b8cdb241fa42d4430ac3372895a5e"}
    by_key = {s.key[:12]: s for s in specs}
    for short, digest in pinned.items():
        assert not by_key[short].scenario.replan
        assert _record_digest(simulate(by_key[short])) == digest


def test_replan_enters_the_key_only_when_set_and_never_the_plan_key():
    off = _spec("DARP", scenario=commanded_failure(3, [0], 10.0, replan=False))
    on = _spec("DARP", scenario=commanded_failure(3, [0], 10.0))
    assert "replan" not in off.canonical()["scenario"]
    assert on.canonical()["scenario"]["replan"] == REPLAN_VERSION
    assert on.key != off.key and on.plan_key == off.plan_key == _spec("DARP").plan_key


def test_the_study_key_replan_reaches_every_mission(tmp_path):
    text = MINI_ROBUST.read_text().replace("resample_targets = true", "resample_targets = true\nreplan = true")
    path = tmp_path / "mini-replan.toml"
    path.write_text(text)
    study = load_study(path)
    assert study.uncertainty.replan
    runs = StudyRuns.build(study, load_catalog())
    assert all(run[3].scenario.replan for mission in runs.missions for run in mission)
    assert not load_study(MINI_ROBUST).uncertainty.replan


# --- replan = true ---------------------------------------------------------------------------------

def test_a_single_robot_cannot_replan_its_own_failure():
    alone = (robot("aerial_m", "V1"),)
    off = simulate(_spec("AGD-W", alone, commanded_failure(1, [0], 30.0, replan=False)))
    on = simulate(_spec("AGD-W", alone, commanded_failure(1, [0], 30.0)))
    assert on.ok and off.ok and on.notes == off.notes
    assert on.robots[0].duration_s == off.robots[0].duration_s == 30.0
    assert on.evaluation.final_coverage == off.evaluation.final_coverage < 0.95


@pytest.mark.parametrize("planner", sorted(PLANNER_MODULES))
def test_replanned_coverage_is_never_below_the_survivors_coverage_without_replanning(planner):
    """One failure, the survivors fly their re-plan to its end (docs/robust.md: a later dropout of
    a survivor, or MRTA's stop at its rescaled target, can end below)."""
    nominal = simulate(_spec(planner))
    horizon_s = nominal.evaluation.time_to_coverage_s(0.95)
    for fraction in (0.0, 0.5):
        off = simulate(_spec(planner, scenario=commanded_failure(3, [0], fraction * horizon_s, replan=False)))
        on = simulate(_spec(planner, scenario=commanded_failure(3, [0], fraction * horizon_s)))
        assert on.ok, on.error
        assert on.evaluation.final_coverage >= off.evaluation.final_coverage
        assert on.evaluation.final_coverage >= 0.95 > off.evaluation.final_coverage  # the survivors take over
        assert "survivors re-planned" in on.notes
        assert on.robots[0].duration_s == off.robots[0].duration_s  # the failed robot stops either way


def test_the_flight_continues_from_where_each_survivor_is():
    """Before the failure the survivors fly the nominal plan; after it they fly on from the same
    pose in time, position and energy (no jump), and the failed robot stops at its dropout."""
    t_fail = 40.0
    nominal = fly_plan(_spec("DARP"), plan_run(_spec("DARP")))
    spec = _spec("DARP", scenario=commanded_failure(3, [1], t_fail))
    flight = fly_plan(spec, plan_run(spec))
    assert flight.trajectories[1].duration_s == t_fail
    for j in (0, 2):
        before, after = nominal.trajectories[j], flight.trajectories[j]
        assert np.all(np.diff(after.t_s) >= 0)
        k = int(np.searchsorted(after.t_s, t_fail, side="right"))
        assert np.array_equal(after.t_s[:k - 1], before.t_s[:k - 1])
        assert np.array_equal(after.x_m[:k - 1], before.x_m[:k - 1])
        gaps = np.hypot(np.diff(after.x_m), np.diff(after.y_m))
        assert gaps.max() <= 1.0 + 1e-6  # never a jump: samples at most ds_m apart
        assert np.all(np.diff(after.energy_wh) >= 0)
        assert flight.waypoints[j] > nominal.waypoints[j]


def test_failures_at_two_times_replan_twice():
    dropouts = (20.0, 45.0, math.inf)
    scenario = Scenario(0, (1.0,) * 3, (1.0,) * 3, dropouts, replan=True)
    off = simulate(_spec("DARP-W", scenario=dataclasses.replace(scenario, replan=False)))
    on = simulate(_spec("DARP-W", scenario=scenario))
    assert on.notes.count("survivors re-planned") == 2
    assert [r.duration_s for r in on.robots[:2]] == [20.0, 45.0]
    assert on.evaluation.final_coverage >= max(0.95, off.evaluation.final_coverage)


def test_the_remainder_holds_every_uncovered_cell_and_no_fully_covered_block():
    spec = _spec("DARP")
    flight = fly_plan(spec, plan_run(spec))
    t_s = 30.0
    covered = first_visit_times_s(WORLD, flight.trajectories, [r.sensing_radius_m for r in FLEET], 4.0) <= t_s
    rest = remainder_world(WORLD, covered, 4.0, 8.0)
    n_rows, n_cols, ch, cw = raster_shape(WORLD, 4.0)
    centres = np.array([((i + 0.5) * cw, (j + 0.5) * ch) for j in range(n_rows) for i in range(n_cols)])
    inside = shapely.intersects_xy(free_area(rest.world), centres[:, 0], centres[:, 1]).reshape(n_rows, n_cols)
    assert not np.any(~covered & ~inside)  # nothing uncovered is dropped
    assert rest.cells == int(inside.sum()) < n_rows * n_cols  # and something covered is
    assert rest.covered_cells == int(covered.sum()) and rest.free_cells == n_rows * n_cols
    blocks = covered.reshape(n_rows // 2, 2, n_cols // 2, 2).all(axis=(1, 3))
    assert int((~inside).sum()) == 4 * int(blocks.sum())  # exactly the fully covered 2 x 2 blocks
    assert rest.coverage_target(None) is None and rest.coverage_target(covered.mean() / 2) == 0.0


def test_a_planner_refusing_the_remainder_leaves_the_survivors_on_their_plans(monkeypatch):
    import simulation.planners as registry

    scenario = commanded_failure(3, [0], 30.0)
    spec = _spec("DARP", scenario=scenario)
    plan = plan_run(spec)  # the nominal plan, before the planner is made to refuse

    def refuse(*args, **kwargs):
        raise ValueError("a target share below one cell")
    monkeypatch.setattr(registry, "get_planner", lambda name: refuse)
    flight = fly_plan(spec, plan)
    plain = fly_plan(_spec("DARP", scenario=dataclasses.replace(scenario, replan=False)), plan)
    assert flight.notes == ["robot 0 failed at 30.0 s: the re-plan failed (ValueError: a target share below one "
                            "cell); the survivors fly on as planned"]
    for a, b in zip(flight.trajectories, plain.trajectories, strict=True):
        assert np.array_equal(a.t_s, b.t_s) and np.array_equal(a.energy_wh, b.energy_wh)


@pytest.mark.parametrize("planner", ["DARP", "AGD-W"])
def test_replanning_on_a_polygon_map_with_a_hole_a_fenced_zone_and_a_depot(planner):
    """The harbour (half size): ground survivors keep their kind round the basin and the yard; the
    re-plan flies, and the survivors end above the coverage they reach without it."""
    world = load_study(Path(__file__).resolve().parents[2] / "data" / "studies" / "harbour.toml").maps["harbour"]
    world = world.scaled(0.5, "harbour-half")
    robots = (robot("aerial_m", "V1"), robot("ground", "V1"), robot("ground", "V1"))
    target = coverage_target(planner, 0.95)
    nominal = simulate(RunSpec.build(world, planner, list(robots), cell_m=4.0, coverage_target=target))
    t_fail = 0.5 * nominal.evaluation.time_to_coverage_s(0.95)
    for failed in ([0], [1]):
        runs = [simulate(RunSpec.build(world, planner, list(robots), cell_m=4.0, coverage_target=target,
                                       scenario=commanded_failure(3, failed, t_fail, replan=replan)))
                for replan in (False, True)]
        assert all(r.ok for r in runs), [r.error for r in runs]
        assert runs[1].evaluation.final_coverage >= runs[0].evaluation.final_coverage
        assert runs[1].evaluation.final_coverage >= 0.95 and "survivors re-planned" in runs[1].notes
