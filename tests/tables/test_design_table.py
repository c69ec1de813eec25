"""Design tables on a store filled by the analytic ``fake_run`` (tests/support/store_fakes.py): mission times
and energies checked against closed forms, the multi-requirement max rule, infeasibility reasons,
failed runs, and threshold re-queries without new simulation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from simulation.geometry import default_starts_xy
from simulation.model import MapSpec
from simulation.store import COVERAGE_ONLY_ENERGY_RTOL, ResultStore
from simulation.tabulation import tabulate
from tests.support.store_fakes import COVERAGE_CAP, fake_run

from milpdesign.model.catalog import PAPER_ROBOT_TYPES, load_catalog
from milpdesign.model.errors import MissingResultsError
from milpdesign.model.problem import Constraints, design_table_columns
from milpdesign.model.study import Requirement, SimulationSettings, Study, Task, load_study
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.study_runs import study_runs

CATALOG = load_catalog()
AREA_M2 = 320000.0  # both maps: the fake's time scale is T = AREA / (1000 n)
M1 = MapSpec("M1", 400.0, 800.0)  # fake power factor f = 800 / 400 = 2
M2 = MapSpec("M2", 100.0, 3200.0, tuple((50.0, 100.0 + 600.0 * j) for j in range(5)))  # f = 8


def make_study(planners=("AGD", "DARP"), tasks=()) -> Study:
    constraints = Constraints(max_per_type={"aerial_m": 1, "ground": 2}, max_total=2,
                              allowed_types=("aerial_m", "ground"), planners=planners)
    return Study("t", "test", "", {"M1": M1, "M2": M2}, tuple(planners), constraints,
                 tasks or (Task("cov", (Requirement("M1", coverage=0.95),)),), (), SimulationSettings())


@pytest.fixture(scope="module")
def filled(tmp_path_factory):
    study = make_study(planners=("AGD", "DARP", "FAIL"),
                       tasks=(Task("both", (Requirement("M1", coverage=0.95),
                                            Requirement("M2", detect_k=1, detect_delta=0.5))),))
    store = ResultStore(tmp_path_factory.mktemp("dt") / "r.sqlite")
    tabulate([s for *_, s in study_runs(study, CATALOG)], store, workers=1, progress=False, run_fn=fake_run)
    yield study, store
    store.close()


def robots_of(fleet):
    """(type, fake power W) per robot in fleet order."""
    return [(t, CATALOG.robot_spec(t, v).p_idle_w + CATALOG.robot_spec(t, v).p_req_w)
            for t, v in fleet.robots()]


def expected_energy(fleet, per_requirement):
    """per_requirement: list of (map factor f, tau_s, T_s); energy = max over reqs of f P min(tau, D_i)."""
    out = {t: 0.0 for t in PAPER_ROBOT_TYPES}
    for i, (t, power_w) in enumerate(robots_of(fleet)):
        for f, tau_s, scale_s in per_requirement:
            d_s = (1 + 0.1 * i) * scale_s
            out[t] = max(out[t], f * power_w * min(tau_s, d_s) / 3600)
    return out


def rows_by_fleet(table, study, planner):
    fleets = study.fleets(CATALOG)
    sub = table[table.planner == planner].reset_index(drop=True)
    assert len(sub) == len(fleets)
    return list(zip(fleets, sub.to_dict("records")))


def test_study_runs_cover_fleets_planners_maps():
    study = make_study(tasks=(Task("a", (Requirement("M1", coverage=0.9), Requirement("M2", detect_k=1,
                                                                                        detect_delta=0.5))),))
    runs = study_runs(study, CATALOG)
    fleets = study.fleets(CATALOG)
    assert len(fleets) == 10  # aerial_m 0..1 x2 variants, ground 0..2 x2 variants, total <= 2, non-empty
    assert len(runs) == 10 * 2 * 2 and len({s.key for *_, s in runs}) == len(runs)
    fleet, planner, _map_name, spec = next(r for r in runs if r[0].size == 2 and r[2] == "M2")
    assert [(r.robot_type, r.variant) for r in spec.robots] == fleet.robots()
    assert list(spec.starts_xy) == default_starts_xy(M2, 2) and spec.world == M2 and spec.planner == planner
    assert len(study_runs(load_study("cs1"), CATALOG)) == 1026


def test_coverage_table_matches_closed_form(filled):
    study, store = filled
    table = build_design_table(study, Task("cov", (Requirement("M1", coverage=0.95),)), CATALOG, store)
    assert list(table.columns) == design_table_columns()
    assert len(table) == 3 * 10
    for fleet, row in rows_by_fleet(table, study, "DARP"):
        n = fleet.size
        scale = AREA_M2 / (1000 * n)
        assert row["feasible"] and row["reason"] == ""
        assert row["time_s"] == pytest.approx(0.95 * scale, rel=1e-12)
        for t, e in expected_energy(fleet, [(2.0, 0.95 * scale, scale)]).items():
            assert row[f"energy_wh_{t}"] == pytest.approx(e, rel=2 ** -23, abs=0 if e else 1e-15)  # float32 store
        counts = {t: n for t, v, n in fleet.groups}
        for t in PAPER_ROBOT_TYPES:
            assert row[f"n_{t}"] == counts.get(t, 0)
            assert row[f"actuation_{t}"] == next((v for tt, v, _ in fleet.groups if tt == t), "")


def test_multi_requirement_max_rule(filled):
    """time = max tau_r (coverage on M1 is later); energy = max over deployments (the M2 one:
    its power factor 8 outweighs its shorter tau)."""
    study, store = filled
    delta = 0.6
    task = Task("both", (Requirement("M1", coverage=0.95), Requirement("M2", detect_k=1, detect_delta=delta)))
    table = build_design_table(study, task, CATALOG, store)
    for fleet, row in rows_by_fleet(table, study, "AGD"):
        n = fleet.size
        scale = AREA_M2 / (1000 * n)
        tau1 = 0.95 * scale
        tau2 = -math.log(1 - delta) / (0.002 * 5 * n)  # target 4 has the largest exposure rate
        assert tau2 < tau1
        assert row["feasible"] and row["time_s"] == pytest.approx(tau1)
        expected = expected_energy(fleet, [(2.0, tau1, scale), (8.0, tau2, scale)])
        m2_only = expected_energy(fleet, [(8.0, tau2, scale)])
        for t in PAPER_ROBOT_TYPES:
            assert row[f"energy_wh_{t}"] == pytest.approx(expected[t], rel=1e-6)
            assert expected[t] == pytest.approx(m2_only[t])  # the shorter deployment sets the battery


def test_coverage_and_detection_in_one_requirement(filled):
    study, store = filled
    for coverage in (0.2, 0.5):  # tau = max(t_cov, t_det): detection binds at 0.2, coverage at 0.5
        task = Task("one", (Requirement("M2", coverage=coverage, detect_k=1, detect_delta=0.6),))
        for fleet, row in rows_by_fleet(build_design_table(study, task, CATALOG, store), study, "DARP"):
            n = fleet.size
            expected = max(coverage * AREA_M2 / (1000 * n), -math.log(0.4) / (0.01 * n))
            assert row["time_s"] == pytest.approx(expected, rel=1e-6)


def test_infeasible_reasons_and_full_trajectory_energy(filled):
    study, store = filled
    task = Task("hard", (Requirement("M1", coverage=0.98), Requirement("M2", detect_k=3, detect_delta=0.95)))
    table = build_design_table(study, task, CATALOG, store)
    threshold = -math.log(0.05)
    for fleet, row in rows_by_fleet(table, study, "AGD"):
        n = fleet.size
        scale = AREA_M2 / (1000 * n)
        horizon = math.ceil((1 + 0.1 * (n - 1)) * scale)
        found = sum(threshold / (0.002 * (j + 1) * n) <= horizon for j in range(5))
        assert found < 3
        assert not row["feasible"] and math.isinf(row["time_s"])
        assert row["reason"] == (f"coverage 0.98 not reached on M1 (final {COVERAGE_CAP:.3f}); "
                                 f"only {found} of 3 required targets detected on M2 (delta 0.95)")
        # never met: each deployment is charged its whole trajectory (the type's last robot is longest)
        expected = expected_energy(fleet, [(2.0, math.inf, scale), (8.0, math.inf, scale)])
        for t in PAPER_ROBOT_TYPES:
            assert row[f"energy_wh_{t}"] == pytest.approx(expected[t])


def test_failed_runs_make_infeasible_rows(filled):
    study, store = filled
    table = build_design_table(study, Task("cov", (Requirement("M1", coverage=0.95),)), CATALOG, store)
    failed = table[table.planner == "FAIL"]
    assert len(failed) == 10 and not failed.feasible.any() and np.isinf(failed.time_s).all()
    assert set(failed.reason) == {"run failed on M1: RuntimeError: planner exploded"}
    for _, row in failed.iterrows():
        for t in PAPER_ROBOT_TYPES:
            e = row[f"energy_wh_{t}"]
            assert (math.isnan(e) if row[f"n_{t}"] else e == 0.0)
    assert table[table.planner != "FAIL"].feasible.all()


def test_threshold_requery_needs_no_simulation(filled):
    study, store = filled
    n_records = len(store)
    loose = build_design_table(study, Task("c90", (Requirement("M1", coverage=0.90),)), CATALOG, store)
    tight = build_design_table(study, Task("c95", (Requirement("M1", coverage=0.95),)), CATALOG, store)
    assert len(store) == n_records  # re-queried from the store: no new simulation
    ok = tight.feasible.to_numpy()
    np.testing.assert_allclose(loose.time_s[ok] / tight.time_s[ok], 0.90 / 0.95, rtol=1e-12)


def test_missing_runs_and_unknown_maps_raise(tmp_path, filled):
    study, _ = filled
    with ResultStore(tmp_path / "empty.sqlite") as empty:
        with pytest.raises(MissingResultsError, match=r"30 of 30 runs .* not in the store"):
            build_design_table(study, Task("c", (Requirement("M1", coverage=0.9),)), CATALOG, empty)
        with pytest.raises(ValueError, match="not defined"):
            build_design_table(study, Task("c", (Requirement("M9", coverage=0.9),)), CATALOG, empty)


def test_fleet_subset(filled):
    study, store = filled
    some = study.fleets(CATALOG)[:3]
    table = build_design_table(study, Task("c", (Requirement("M1", coverage=0.9),)), CATALOG, store, fleets=some)
    assert len(table) == 3 * 3


class FullDecode:
    """The store seen without lean summaries: build_design_table decodes every run in full."""

    def __init__(self, store):
        self.path, self.get_many = store.path, store.get_many


class InMemory:
    """Runs as simulate() returned them, never stored (float64 times, full-precision curves)."""

    def __init__(self, results: dict):
        self.path, self.results = "memory", results

    def get_many(self, keys):
        return {k: self.results[k] for k in keys if k in self.results}


def assert_same_table(lean, full, energy_rtol=2 ** -23, time_rtol=0.0):
    """Equal tables: reasons and feasibility exact, times and energies to the given tolerances."""
    numbers = [c for c in lean.columns if c.startswith("energy_wh_")] + ["time_s"]
    assert lean.drop(columns=numbers).equals(full.drop(columns=numbers))
    np.testing.assert_allclose(lean.time_s, full.time_s, rtol=time_rtol, atol=0)
    np.testing.assert_allclose(lean[numbers[:-1]], full[numbers[:-1]], rtol=energy_rtol, atol=0)


LEAN_TASKS = [Task(f"c{c}", (Requirement("M1", coverage=c),)) for c in (0.5, 0.9, 0.95, 0.98, 0.99, 1.0)] + [
    Task("det", (Requirement("M2", detect_k=2, detect_delta=0.9),)),
    Task("both", (Requirement("M1", coverage=0.9), Requirement("M2", detect_k=1, detect_delta=0.5)))]


def test_lean_summaries_give_the_full_decode_table(filled):
    study, store = filled
    for task in LEAN_TASKS:
        assert_same_table(build_design_table(study, task, CATALOG, store),
                          build_design_table(study, task, CATALOG, FullDecode(store)))


def test_lean_summaries_on_real_runs(tmp_path):
    """Real simulations (curved energy, plateaus in coverage): the lean table equals decoding
    every curve for many coverage thresholds, infeasible ones included, and detection tasks."""
    import dataclasses

    from simulation.run import simulate
    small = {"M1": MapSpec("M1", 200.0, 160.0),  # small maps keep the 20 real runs ~2 s
             "M2": MapSpec("M2", 120.0, 240.0, ((30.0, 40.0), (90.0, 120.0), (60.0, 200.0)))}
    study = dataclasses.replace(make_study(planners=("DARP",), tasks=tuple(LEAN_TASKS)), maps=small)
    fresh = {}

    def run_and_keep(spec):
        fresh[spec.key] = simulate(spec)
        return fresh[spec.key]

    with ResultStore(tmp_path / "r.sqlite") as store:
        tabulate([s for *_, s in study_runs(study, CATALOG)], store, workers=1, progress=False, run_fn=run_and_keep)
        for task in LEAN_TASKS:
            lean = build_design_table(study, task, CATALOG, store)
            # against the unstored runs: float32 times, energies at those times from float32 knots
            assert_same_table(lean, build_design_table(study, task, CATALOG, InMemory(fresh)),
                              energy_rtol=1e-6, time_rtol=2 ** -24)
            # against the stored curves: M1 has no targets, so its curves are kept coarser
            coarse = any(r.map == "M1" for r in task.requirements)
            assert_same_table(lean, build_design_table(study, task, CATALOG, FullDecode(store)),
                              energy_rtol=COVERAGE_ONLY_ENERGY_RTOL + 1e-6 if coarse else 2 ** -23)
        assert not lean.time_s.isna().any()
