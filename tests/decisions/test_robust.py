"""Robust co-design (issue 24): sampled missions, plan reuse, the exact chance-constrained tables,
risk-aware fronts and their confidence, resuming a 32-mission study after SIGKILL."""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from simulation import run as run_module
from simulation.model import MapSpec
from simulation.run import RunSpec, simulate
from simulation.scenarios import UncertaintyModel, sample_scenario
from simulation.store import ResultStore

from milpdesign.decisions.robust import sample_warning, tables_at_risk
from milpdesign.decisions.study_fronts import solve_study
from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.front import fronts_equal
from milpdesign.model.problem import DesignProblem
from milpdesign.model.study import load_study
from milpdesign.model.uncertainty import min_scenarios
from milpdesign.solvers import solve
from milpdesign.solvers.risk import (
    _pareto_minimal,
    chance_candidates,
    design_row,
    needed_successes,
    risk_design_table,
    wilson_interval,
)
from milpdesign.tables.design_table import requirement_time_s
from milpdesign.tables.store_access import simulate_study
from milpdesign.tables.study_runs import scenario_runs, scenario_spec, study_runs, study_specs

ROOT = Path(__file__).resolve().parents[2]
MINI_ROBUST = ROOT / "tests" / "data" / "mini-robust.toml"
CATALOG = load_catalog()
MODEL = UncertaintyModel(scenarios=8, seed=4, start_jitter_m=0.0, speed_factor={"aerial": (0.75, 1.0)},
                         power_factor={"aerial": (1.0, 1.3)}, dropout_per_hour={"aerial": 0.5, "ground": 0.1},
                         resample_targets=True)
WORLD = MapSpec("M", 120.0, 160.0, targets_xy=((10.0, 20.0), (60.0, 90.0)))


# --- scenario sampling ----------------------------------------------------------------------------
def test_scenarios_are_seeded_bounded_and_common_across_fleets():
    kinds, starts = ("aerial", "ground", "aerial"), [(20.0, 0.0), (60.0, 0.0), (100.0, 0.0)]
    draws = [sample_scenario(MODEL, i, WORLD, kinds, starts) for i in range(MODEL.scenarios)]
    assert draws == [sample_scenario(MODEL, i, WORLD, kinds, starts) for i in range(MODEL.scenarios)]
    for d in draws:
        s = d.scenario
        assert all(0.75 <= f <= 1.0 for f in (s.speed_factors[0], s.speed_factors[2]))
        assert s.speed_factors[1] == 1.0 and s.power_factors[1] == 1.0  # ground: no ranges given
        assert all(1.0 <= f <= 1.3 for f in (s.power_factors[0], s.power_factors[2]))
        assert all(t > 0 for t in s.dropout_s)
        assert d.starts_xy == tuple(starts)  # no jitter
        assert len(d.world.targets_xy) == 2 and d.world.targets_xy != WORLD.targets_xy
    # common random numbers: slot 0 of a one-robot fleet meets the same wind and failure time
    single = sample_scenario(MODEL, 3, WORLD, ("aerial",), starts[:1]).scenario
    assert single.speed_factors[0] == draws[3].scenario.speed_factors[0]
    assert single.dropout_s[0] == draws[3].scenario.dropout_s[0]
    assert len({d.scenario.speed_factors[0] for d in draws}) == MODEL.scenarios


def test_dropout_times_follow_the_rate():
    model = dataclasses.replace(MODEL, scenarios=1000)
    times = np.array([sample_scenario(model, i, WORLD, ("aerial",), [(0.0, 0.0)]).scenario.dropout_s[0]
                      for i in range(1000)])
    mean_h = times.mean() / 3600.0
    assert abs(mean_h - 2.0) < 0.25  # exponential with 0.5 per hour: mean 2 h (standard error 0.063 h)


def test_start_jitter_stays_within_radius_and_map():
    model = dataclasses.replace(MODEL, start_jitter_m=25.0)
    for i in range(8):
        d = sample_scenario(model, i, WORLD, ("aerial", "ground"), [(20.0, 0.0), (60.0, 80.0)])
        for (x, y), (x0, y0) in zip(d.starts_xy, [(20.0, 0.0), (60.0, 80.0)]):
            assert math.hypot(x - x0, y - y0) <= 25.0 + 1e-9
            assert 0.0 <= x <= WORLD.width_m and 0.0 <= y <= WORLD.height_m


# --- run keys and plan reuse -------------------------------------------------------------------------
# sha256 of the concatenated run keys of each study's study_runs, as computed by the code before
# scenarios existed (main at 7e17fc1), re-pinned when MRTA moved to planner version 2 (its keys
# changed on purpose; every other planner's keys are those of 0cfb3cd): deterministic runs keep
# their keys, so stored runs are re-found.
KEYS_BEFORE = {"cs1-hetero": "cf480a12d12301d3081d8f92dd2d7312b05032157bef74a3da9f177c92f953ba",
               "harbour": "2ba1ec4b6716007c8fa59ef8dd5f51d27bbfeef46f66f0874395a03e5258a528",
               str(ROOT / "tests" / "data" / "mini.toml"):
                   "de0fe7ffd38270f5502aef1672b2ce7d9314102b92aeb6229e87d9b69489e89c"}


@pytest.mark.parametrize("name", list(KEYS_BEFORE))
def test_deterministic_run_keys_unchanged(name):
    study = load_study(name)
    keys = [spec.key for spec in study_specs(study, CATALOG)]
    assert keys == [s.key for *_, s in study_runs(study, CATALOG)]  # scenarios = 0: exactly today's runs
    assert hashlib.sha256("".join(keys).encode()).hexdigest() == KEYS_BEFORE[name]


def _mini_spec(planner="DARP", robots=(("aerial_m", "V1"), ("ground", "V1"))):
    return RunSpec.build(WORLD, planner, [CATALOG.robot_spec(t, v) for t, v in robots], cell_m=4.0)


def test_scenario_keys_differ_and_plans_are_shared_only_without_jitter():
    class S:  # the parts of a study scenario_spec reads
        uncertainty = MODEL
    spec = _mini_spec()
    missions = [scenario_spec(S, spec, i) for i in range(4)]
    assert len({m.key for m in missions} | {spec.key}) == 5
    assert {m.plan_key for m in missions} == {spec.plan_key}  # targets resampled: the planner never reads them
    S.uncertainty = dataclasses.replace(MODEL, start_jitter_m=10.0)
    jittered = [scenario_spec(S, spec, i) for i in range(4)]
    assert len({m.plan_key for m in jittered} | {spec.plan_key}) == 5  # new starts: a new plan each


@pytest.mark.parametrize("planner", ["AGD", "DARP", "MRTA"])
def test_perturbed_execution(planner):
    spec = _mini_spec(planner)
    nominal = simulate(spec)
    from simulation.scenarios import Scenario
    slow = dataclasses.replace(spec, scenario=Scenario(0, (0.8, 1.0), (1.25, 1.0), (math.inf, math.inf)))
    run_module._plans.clear()
    simulate(spec)  # plans once
    result = simulate(slow)
    assert result.ok and result.runtimes_s["planner"] < 0.05 * max(nominal.runtimes_s["planner"], 1e-3) + 1e-3
    aerial, ground = result.robots
    assert aerial.duration_s > nominal.robots[0].duration_s  # slower top speed: longer flight
    assert ground.duration_s == pytest.approx(nominal.robots[1].duration_s)
    assert ground.final_energy_wh == pytest.approx(nominal.robots[1].final_energy_wh, rel=1e-6)
    # a dropout cuts the robot at that time: it covers nothing after, the other flies on
    cut_s = 0.5 * nominal.robots[0].duration_s
    dropped = simulate(dataclasses.replace(spec, scenario=Scenario(1, (1.0, 1.0), (1.0, 1.0), (cut_s, math.inf))))
    assert dropped.robots[0].duration_s == pytest.approx(cut_s)
    assert dropped.robots[0].final_energy_wh == pytest.approx(nominal.robots[0].energy_at_wh(cut_s), rel=1e-4)
    assert dropped.robots[1].duration_s == pytest.approx(nominal.robots[1].duration_s)
    assert dropped.evaluation.final_coverage < nominal.evaluation.final_coverage


# --- the exact per-row method against brute force ----------------------------------------------------
def _brute_force(times, energies, k):
    points = [[times[list(s)].max(), *energies[list(s)].max(axis=0)]
              for s in itertools.combinations(range(len(times)), k) if np.isfinite(times[list(s)]).all()]
    return _pareto_minimal(np.array(points, float).reshape(-1, 1 + energies.shape[1]))


@pytest.mark.parametrize("types", [1, 2, 3])
@pytest.mark.parametrize("seed", range(4))
def test_chance_candidates_equal_brute_force(types, seed):
    rng = np.random.default_rng(100 * types + seed)
    for _ in range(40):
        n = int(rng.integers(1, 9))
        k = int(rng.integers(1, n + 1))
        times = rng.integers(1, 7, n).astype(float)  # ties on purpose
        times[rng.random(n) < 0.2] = math.inf
        energies = rng.integers(1, 6, (n, types)).astype(float)
        got, want = chance_candidates(times, energies, k), _brute_force(times, energies, k)
        assert np.array_equal(got, want), (times, energies, k)


def test_worst_case_and_sample_counts():
    times, energies = np.array([3.0, 1.0, 2.0]), np.array([[1.0, 5.0], [4.0, 1.0], [2.0, 2.0]])
    assert chance_candidates(times, energies, 3).tolist() == [[3.0, 4.0, 5.0]]  # q = 1: the worst case
    assert needed_successes(0.9, 32) == 29 and needed_successes(0.99, 32) == 32
    assert min_scenarios(0.99) == 299 and sample_warning(0.99, 32) and not sample_warning(0.9, 32)
    lo, hi = wilson_interval(32, 32)
    assert hi == 1.0 and 0.89 < lo < 0.9  # 32 of 32: the rate is at least 0.89 with 95 % confidence


# --- risk-aware fronts on a small study ------------------------------------------------------------------
@pytest.fixture(scope="module")
def mini_robust(tmp_path_factory):
    cache = tmp_path_factory.mktemp("robust-cache")
    study = load_study(MINI_ROBUST)
    summary = simulate_study(study, CATALOG, cache_dir=cache, workers=1, progress=False)
    assert summary.failed == 0
    return study, cache


def test_mission_tables_match_the_stored_runs(mini_robust):
    study, cache = mini_robust
    task = study.tasks[0]
    _, at_risk = tables_at_risk(study, CATALOG, cache_dir=cache, task=task.name, risk=0.5)
    missions = at_risk[task.name].scenarios
    per_scenario = scenario_runs(study, CATALOG)
    with ResultStore.open(cache) as store:
        stored = store.get_many(s.key for runs in per_scenario for *_, s in runs)
    times = missions.times_s()
    for i, runs in enumerate(per_scenario):
        for fleet, planner, _, spec in runs:
            tau, _ = requirement_time_s(stored[spec.key], task.requirements[0])
            r = design_row(missions, type("P", (), {"planner": planner, "types": _types(fleet)})())
            assert times[r, i] == tau


def _types(fleet):
    from milpdesign.model.front import TypeDesign
    counts = {t: (n, v) for t, v, n in fleet.groups}
    return {t: TypeDesign(*counts.get(t, (0, ""))) for t in CATALOG.robot_types}


@pytest.mark.parametrize("task_index", [0, 1])
def test_front_designs_meet_their_share_recomputed_from_stored_runs(mini_robust, task_index):
    """Every front design's success rate, recomputed run by run from the store (time to the
    requirement and each robot's energy up to it against the design's battery), is >= q."""
    study, cache = mini_robust
    task = study.tasks[task_index]
    per_scenario = scenario_runs(study, CATALOG)
    with ResultStore.open(cache) as store:
        stored = store.get_many(s.key for runs in per_scenario for *_, s in runs)
    for q in (0.5, 0.75, 1.0):
        result = solve_study(study, CATALOG, cache_dir=cache, task=task.name, risk=q)
        front = result.fronts[task.name]
        assert front.points
        k = needed_successes(q, study.uncertainty.scenarios)
        assert all(s >= k for s in result.risk[task.name].successes)
        for point in front.points:
            met = 0
            for runs in per_scenario:
                run = next(stored[s.key] for f, p, _, s in runs if p == point.planner and f == point.fleet)
                tau, _ = requirement_time_s(run, task.requirements[0])
                ok = tau <= point.time_s * (1 + 1e-9)
                for robot in run.robots if ok else ():
                    ok &= robot.energy_at_wh(tau) <= point.types[robot.robot_type].capacity_wh * (1 + 1e-6)
                met += bool(ok)
            assert met >= k, (q, point)


def test_fronts_tighten_with_risk_point_by_point(mini_robust):
    study, cache = mini_robust
    fronts = {q: solve_study(study, CATALOG, cache_dir=cache, task="1", risk=q).fronts[study.tasks[0].name]
              for q in (0.5, 0.75, 1.0)}
    for low, high in ((0.5, 0.75), (0.75, 1.0)):
        looser = fronts[low].values()
        for point in fronts[high].values():  # each stricter point is dominated by or equal to a looser one
            assert np.all(looser <= point * (1 + 1e-9) + 1e-9, axis=1).any()


def test_risk_front_is_exact_against_brute_force_rows(mini_robust):
    """The front from the per-row candidates equals the front of a table with one row per set of k
    missions (every choice of successful missions, enumerated)."""
    study, cache = mini_robust
    task, q = study.tasks[0], 0.75
    _, at_risk = tables_at_risk(study, CATALOG, cache_dir=cache, task=task.name, risk=q)
    missions, types = at_risk[task.name].scenarios, CATALOG.robot_types
    k = needed_successes(q, missions.n_scenarios)
    times, energies = missions.times_s(), missions.energies_wh(types)
    rows = []
    for r, row in enumerate(missions.nominal.to_dict("records")):
        for subset in itertools.combinations(range(missions.n_scenarios), k):
            s = list(subset)
            if np.isfinite(times[r, s]).all():
                rows.append({**row, "feasible": True, "time_s": times[r, s].max(), "reason": "",
                             **{f"energy_wh_{t}": energies[r, s, j].max() for j, t in enumerate(types)}})
    import pandas as pd
    brute = pd.DataFrame(rows, columns=missions.nominal.columns)
    want = solve(DesignProblem(brute, CATALOG, study.constraints), "enumerate")
    got = solve(DesignProblem(at_risk[task.name].table, CATALOG, study.constraints), "milp")
    assert np.allclose(got.values(), want.values())


def test_without_risk_the_fronts_are_nominal_and_a_risk_without_scenarios_is_refused(mini_robust, tmp_path):
    study, cache = mini_robust
    nominal = solve_study(study, CATALOG, cache_dir=cache, task="1")
    assert not nominal.risk
    plain = dataclasses.replace(study, uncertainty=UncertaintyModel())
    again = solve_study(plain, CATALOG, cache_dir=cache, task="1")
    name = study.tasks[0].name
    assert not fronts_equal(nominal.fronts[name], again.fronts[name]) and not again.risk
    assert nominal.tables[name].equals(again.tables[name])
    with pytest.raises(InputError, match=r"^--risk: risk 0\.9 is a fraction of the sampled missions, but the "
                                         r"study samples none"):
        solve_study(plain, CATALOG, cache_dir=cache, task="1", risk=0.9)


def test_task_risk_from_the_study_file(mini_robust):
    study, cache = mini_robust
    result = solve_study(study, CATALOG, cache_dir=cache, task="2")  # risk = 0.75 in the file
    assert result.risk[study.tasks[1].name].risk == 0.75


def test_risk_table_keeps_infeasible_rows_with_reasons(mini_robust):
    study, cache = mini_robust
    _, at_risk = tables_at_risk(study, CATALOG, cache_dir=cache, task="1", risk=1.0)
    entry = at_risk[study.tasks[0].name]
    table = risk_design_table(entry.scenarios, 1.0, CATALOG.robot_types)
    assert len(table) == len(entry.scenarios.nominal)  # q = 1: one row per design
    bad = table[~table["feasible"]]
    assert all("missions" in reason for reason in bad["reason"])


def test_bad_uncertainty_input_is_one_line(tmp_path):
    text = MINI_ROBUST.read_text()
    for bad, field in [("speed_factor = { aerial = [0.75, 1.0], ground = [0.9, 1.0] }",
                        "speed_factor = { water = [0.75, 1.0] }"),
                       ("scenarios = 8", "scenarios = -1"), ("risk = 0.75", "risk = 1.5")]:
        path = tmp_path / "bad.toml"
        path.write_text(text.replace(bad, field))
        with pytest.raises(InputError) as info:
            load_study(path)
        assert "\n" not in str(info.value)


def test_cli_solve_with_risk(mini_robust, tmp_path):
    study, cache = mini_robust
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-m", "milpdesign", "-q", "solve", str(MINI_ROBUST), "--cache", str(cache),
                          "--risk", "0.75", "--task", "1", "--json"], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    import json
    data = json.loads(out.stdout)
    assert data["fronts"][study.tasks[0].name]["risk"]["needed"] == 6
    bad = subprocess.run([sys.executable, "-m", "milpdesign", "solve", str(MINI_ROBUST), "--cache", str(cache),
                          "--risk", "1.5"], capture_output=True, text=True, env=env)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


# --- resuming a 32-mission study after SIGKILL ----------------------------------------------------------
RESUME_STUDY = """
name = "resume"
planners = ["DARP"]
[[maps]]
name = "S"
width_m = 300
height_m = 400
[fleet]
types = ["aerial_m"]
max_per_type = { aerial_m = 2 }
fixed_actuation = { aerial_m = "V1" }
[[tasks]]
name = "coverage"
requirements = [{ map = "S", coverage = 0.9 }]
[simulation]
cell_m = 2.0
[uncertainty]
scenarios = 32
speed_factor = { aerial = [0.75, 1.0] }
dropout_per_hour = { aerial = 2.0 }
"""


def test_resume_after_sigkill_loses_and_repeats_nothing(tmp_path):
    path = tmp_path / "resume.toml"
    path.write_text(RESUME_STUDY)
    study, cache = load_study(path), tmp_path / "cache"
    specs = study_specs(study, CATALOG)
    assert len(specs) == 2 * 33
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen([sys.executable, "-m", "milpdesign", "-q", "simulate", str(path), "--cache", str(cache),
                              "--workers", "1"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    stored, deadline = 0, time.monotonic() + 120
    while time.monotonic() < deadline and stored < 5 and child.poll() is None:
        time.sleep(0.05)
        try:  # a plain read-only count, while the child writes
            with sqlite3.connect(f"file:{cache / 'results.sqlite'}?mode=ro", uri=True) as db:
                stored = db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        except sqlite3.Error:  # the store is being created
            pass
    child.send_signal(signal.SIGKILL)
    child.wait()
    with ResultStore.open(cache) as store:
        stored_before = store.statuses(s.key for s in specs)
    assert 0 < len(stored_before) < len(specs), "the run was not interrupted mid-way"
    summary = simulate_study(study, CATALOG, cache_dir=cache, workers=1, progress=False)
    assert summary.skipped == len(stored_before)  # nothing lost
    assert summary.done == len(specs) - len(stored_before)  # nothing simulated twice
    with ResultStore.open(cache) as store:
        assert set(store.statuses(s.key for s in specs)) == {s.key for s in specs}


# --- cs1-robust (slow: simulates 3,135 runs, about 5 CPU-min, unless the store holds them) --------------
@pytest.fixture(scope="module")
def cs1_robust():
    from milpdesign.tables.store_access import cache_path
    study = load_study(ROOT / "data" / "studies" / "cs1-robust.toml")
    cache = cache_path()
    simulate_study(study, CATALOG, cache_dir=cache, progress=False)
    return study, cache


@pytest.mark.slow
def test_cs1_robust_fronts_and_the_single_robot_design(cs1_robust):
    study, cache = cs1_robust
    name = study.tasks[0].name
    results = {q: solve_study(study, CATALOG, cache_dir=cache, risk=q) for q in (0.5, 0.9, 1.0)}
    fronts = {q: r.fronts[name] for q, r in results.items()}
    for low, high in ((0.5, 0.9), (0.9, 1.0)):
        looser = fronts[low].values()
        for point in fronts[high].values():
            assert np.all(looser <= point * (1 + 1e-9) + 1e-9, axis=1).any()
    for q, r in results.items():
        assert all(s >= needed_successes(q, 32) for s in r.risk[name].successes)
    nominal = solve_study(study, CATALOG, cache_dir=cache).fronts[name]
    cheapest = min(nominal.points, key=lambda p: p.cost_usd)
    assert sum(d.count for d in cheapest.types.values()) == 1
    table = results[0.9].tables[name]
    same = table[(table["planner"] == cheapest.planner)
                 & np.logical_and.reduce([table[f"n_{t}"] == d.count for t, d in cheapest.types.items()])
                 & np.logical_and.reduce([(table[f"actuation_{t}"] == d.actuation) | (d.count == 0)
                                          for t, d in cheapest.types.items()])]
    assert len(same) == 1 and not same["feasible"].iloc[0]  # the cheapest design: infeasible at q = 0.9
