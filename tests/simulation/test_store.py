"""Run keys, the energy-curve store format, and the SQLite results store (durability included), on
the analytic runs of tests/support/store_fakes.py."""
from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from simulation.model import MapSpec, RobotSpec
from simulation.run import RobotRun, RunResult, RunSpec, simplify_energy_curve
from simulation.store import COVERAGE_ONLY_ENERGY_RTOL, SCHEMA_VERSION, ResultStore, pack_arrays, unpack_arrays
from tests.support.fleets import robot
from tests.support.store_fakes import (
    REPO,
    comparable,
    fake_run,
    fake_time_scale_s,
    tiny_specs,
    wait_for_committed,
)

PINNED_KEY = "045b611e9539152b3026baefcf4a8235cbc1554a62b3a5c9b6e03898df7f57ae"


# --- keys -------------------------------------------------------------------------------------
def base_spec() -> RunSpec:
    world = MapSpec("M1", 400.0, 800.0, ((1.0, 2.0),))
    return RunSpec.build(world, "DARP", [robot("aerial_m"), robot("ground", "V2")], cell_m=2.0, dt_s=1.0,
                         ds_m=1.0, seed=0)


def test_key_is_stable_and_canonical(monkeypatch):
    a = base_spec()
    # ints and floats canonicalise alike
    assert a.key == RunSpec.build(MapSpec("M1", 400, 800, ((1, 2),)), "DARP",
                                  [robot("aerial_m"), robot("ground", "V2")], cell_m=2, dt_s=1, ds_m=1, seed=0).key
    assert a.key == base_spec().key
    assert len(a.key) == 64 and int(a.key, 16) >= 0
    assert hash(a) == hash(base_spec())  # usable as a dict key
    # Pinned: a key must not drift between sessions, machines or refactors (bump
    # SIMULATION_VERSION instead when results change).
    import simulation.run
    monkeypatch.setattr(simulation.run, "SIMULATION_VERSION", "1")  # the version the key was pinned at
    fixed = RobotSpec("ground", "V1", 5.0, 1.5, 1.0, 1.0, 1.0, 1.0, 3.0, 150.0, 35.0, 30.0, 0.99, 26.0, 0.02)
    pinned = RunSpec.build(MapSpec("M1", 400.0, 800.0), "AGD", [fixed], seed=0)
    assert pinned.canonical()["simulation_version"] == "1"
    assert pinned.key == PINNED_KEY


def test_canonical_json_is_the_sorted_dump_of_canonical():
    import json
    for spec in (base_spec(), *tiny_specs(3)):
        assert spec.canonical_json() == json.dumps(spec.canonical(), sort_keys=True, separators=(",", ":"))


def test_key_changes_with_every_field():
    a = base_spec()
    variants = [
        dataclasses.replace(a, world=dataclasses.replace(a.world, name="M2")),
        dataclasses.replace(a, world=dataclasses.replace(a.world, width_m=401.0)),
        dataclasses.replace(a, world=dataclasses.replace(a.world, height_m=801.0)),
        dataclasses.replace(a, world=dataclasses.replace(a.world, targets_xy=((1.0, 2.5),))),
        dataclasses.replace(a, planner="AGD"),
        dataclasses.replace(a, robots=(a.robots[1], a.robots[0]), starts_xy=a.starts_xy),  # order matters
        dataclasses.replace(a, starts_xy=((0.0, 0.0), a.starts_xy[1])),
        dataclasses.replace(a, cell_m=1.0), dataclasses.replace(a, dt_s=0.5),
        dataclasses.replace(a, ds_m=0.5), dataclasses.replace(a, seed=1),
    ]
    for f in dataclasses.fields(a.robots[0]):  # every robot field, one at a time
        value = getattr(a.robots[0], f.name)
        changed = value + "x" if isinstance(value, str) else value * 1.01 + 0.001
        if f.name == "kind":  # the other kind: one the name rule does not give
            changed = "aerial" if value == "ground" else "ground"
        variants.append(dataclasses.replace(a, robots=(dataclasses.replace(a.robots[0], **{f.name: changed}),
                                                       a.robots[1])))
    keys = {v.key for v in variants}
    assert a.key not in keys and len(keys) == len(variants)


def test_key_includes_code_version(monkeypatch):
    import simulation.run
    key_now = base_spec().key
    monkeypatch.setattr(simulation.run, "SIMULATION_VERSION", "next")
    assert base_spec().canonical()["simulation_version"] == "next" and base_spec().key != key_now


def test_spec_validation():
    world = MapSpec("W", 10.0, 10.0)
    with pytest.raises(ValueError, match="start"):
        RunSpec(world, "AGD", (robot("ground"),), ())
    with pytest.raises(ValueError, match="at least one robot"):
        RunSpec.build(world, "AGD", [])
    with pytest.raises(ValueError, match="dt_s"):
        RunSpec.build(world, "AGD", [robot("ground")], dt_s=0.0)


# --- energy curves ------------------------------------------------------------------------------
def test_simplified_energy_curve_within_tolerance_everywhere():
    rng = np.random.default_rng(1)
    dt = rng.uniform(0.05, 1.0, 5000)
    power_w = np.where(rng.random(5000) < 0.8, 400.0, rng.uniform(70, 900, 5000))  # mostly constant power
    t = np.concatenate([[0.0], np.cumsum(dt)])
    e = np.concatenate([[0.0], np.cumsum(power_w * dt / 3600)])
    kt, ke = simplify_energy_curve(t, e, rtol=1e-5)
    assert kt[0] == 0.0 and kt[-1] == t[-1] and ke[-1] == e[-1]
    assert len(kt) < len(t)
    # between samples both curves are linear, so checking samples and midpoints bounds all tau
    probe = np.sort(np.concatenate([t, (t[1:] + t[:-1]) / 2]))
    exact = np.interp(probe, t, e)
    assert np.all(np.abs(np.interp(probe, kt, ke) - exact) <= 1e-5 * exact + 2e-6)


def test_constant_power_curve_needs_two_knots_and_energy_at_clamps():
    t = np.linspace(0, 100, 1001)
    kt, ke = simplify_energy_curve(t, 0.5 * t)
    assert len(kt) == 2
    rr = RobotRun("ground", "V1", 3, 100.0, kt, ke)
    assert rr.energy_at_wh(40.0) == pytest.approx(20.0)
    assert rr.energy_at_wh(1e9) == rr.energy_at_wh(math.inf) == 50.0  # robot stops at its end
    assert rr.energy_at_wh(-1.0) == 0.0


# --- store --------------------------------------------------------------------------------------
def test_pack_roundtrip_bit_identical():
    arrays = {"a": np.array([0.0, math.inf, -1.5, 1e-300]), "b": np.arange(12.0).reshape(3, 4),
              "empty": np.zeros((0, 7))}
    back = unpack_arrays(pack_arrays(arrays))
    assert list(back) == list(arrays)
    for k in arrays:
        assert back[k].shape == arrays[k].shape and back[k].tobytes() == arrays[k].astype(float).tobytes()


def test_store_roundtrip(tmp_path):
    spec = tiny_specs(1)[0]
    result = fake_run(spec)
    with ResultStore(tmp_path / "r.sqlite") as store:
        store.put(result, spec)
        assert len(store) == 1 and spec.key in store and "nope" not in store
    with ResultStore(tmp_path / "r.sqlite") as store:  # reopened from disk
        back = store.get(spec.key)
        assert comparable(back) == comparable(result)
        assert back.runtimes_s == result.runtimes_s and (back.total_s, back.cpu_s) == (0.06, 0.05)
        assert back.evaluation.time_to_coverage_s(0.95) == pytest.approx(0.95 * fake_time_scale_s(spec))
        assert back.robots[0].energy_at_wh(10.0) == pytest.approx(result.robots[0].energy_at_wh(10.0), rel=2 ** -23)
        assert store.spec_json(spec.key) == spec.canonical_json()
        assert store.statuses() == {spec.key: "ok"}
        assert store.get("missing") is None
        assert store.integrity_ok()
        mode = sqlite3.connect(tmp_path / "r.sqlite").execute("PRAGMA journal_mode").fetchone()[0]
        assert mode == "wal"


def test_lean_summary_from_a_full_one_is_the_decoded_lean_summary(tmp_path):
    """summaries(exposure=False) after summaries(exposure=True) (a batch's integrity check, then a
    coverage-only design table) derives the lean summaries instead of decoding them again: they
    must equal freshly decoded ones, array for array."""
    from simulation.store import results

    specs = tiny_specs(4)
    with ResultStore(tmp_path / "r.sqlite") as store:
        for spec in specs:
            store.put(fake_run(spec), spec)
        keys = [s.key for s in specs]
        results._DECODED.clear()
        fresh = store.summaries(keys, exposure=False)
        results._DECODED.clear()
        full = store.summaries(keys)
        derived = store.summaries(keys, exposure=False)
    for key in keys:
        a, b = fresh[key].evaluation, derived[key].evaluation
        assert full[key].evaluation.exposure.size > 0 and b.exposure.size == 0
        for name in ("coverage_fractions", "coverage_times_s", "exposure_t_s", "exposure"):
            fresh_array, derived_array = getattr(a, name), getattr(b, name)
            assert np.array_equal(fresh_array, derived_array) and fresh_array.shape == derived_array.shape
        assert a.final_coverage == b.final_coverage
        assert fresh[key].final_energy_wh == derived[key].final_energy_wh
        assert all(np.array_equal(fresh[key].level_energy_wh[t], derived[key].level_energy_wh[t])
                   for t in fresh[key].level_energy_wh)


def test_failed_record_is_replaced_by_retry(tmp_path):
    spec = tiny_specs(1)[0]
    with ResultStore(tmp_path / "r.sqlite") as store:
        store.put(RunResult(spec.key, "failed", "AGD", "W", error="RuntimeError: planner exploded"), spec)
        assert store.failures() == {spec.key: "RuntimeError: planner exploded"}
        store.put(fake_run(spec), spec)
        assert len(store) == 1 and store.statuses() == {spec.key: "ok"} and store.failures() == {}


_KILL_SCRIPT = textwrap.dedent("""
    import sys
    from simulation.store import ResultStore
    from simulation.tabulation import tabulate
    from tests.support.store_fakes import slow_fake_run, tiny_specs
    tabulate(tiny_specs(int(sys.argv[2])), ResultStore(sys.argv[1]), workers=int(sys.argv[3]),
             progress=False, run_fn=slow_fake_run)
""")


@pytest.mark.parametrize("workers", [1, 2])
def test_sigkill_mid_batch_loses_nothing_committed(tmp_path, workers):
    from simulation.tabulation import tabulate
    path, n = tmp_path / "r.sqlite", 200
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-c", _KILL_SCRIPT, str(path), str(n), str(workers)], cwd=REPO,
                            env=env, start_new_session=True)
    try:
        committed = wait_for_committed(path, 8)
        assert committed >= 8, "the batch did not start in time"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)  # orphaned pool workers of that session, if any
    with ResultStore(path) as store:
        assert store.integrity_ok()
        survivors = len(store)
        assert committed <= survivors < n  # nothing committed was lost; the batch was cut short
        decoded = store.get_many(store.statuses())
        assert len(decoded) == survivors and all(r.ok for r in decoded.values())
        summary = tabulate(tiny_specs(n), store, workers=1, progress=False, run_fn=fake_run)
        assert summary.skipped == survivors and summary.done == n - survivors and summary.failed == 0
        rows = store._db.execute("SELECT COUNT(*), COUNT(DISTINCT key) FROM runs").fetchone()
        assert rows == (n, n)
        assert comparable(store.get(tiny_specs(n)[0].key)) == comparable(fake_run(tiny_specs(n)[0]))


def test_cpu_seconds_sums_stored_metadata(tmp_path):
    with ResultStore(tmp_path / "r.sqlite") as store:
        for i, cpu in enumerate((0.5, 1.25, 2.0)):
            store.put(RunResult(key=f"k{i}", status="ok", planner="AGD", map_name="M1", cpu_s=cpu))
        assert store.cpu_seconds(["k0", "k2", "missing"]) == pytest.approx(2.5)


# --- schema 1 stores migrate ----------------------------------------------------------------------
_V1_SCHEMA = """
CREATE TABLE runs (key TEXT PRIMARY KEY, status TEXT NOT NULL, error TEXT NOT NULL DEFAULT '',
    planner TEXT NOT NULL, map_name TEXT NOT NULL, n_robots INTEGER NOT NULL, spec TEXT NOT NULL,
    meta TEXT NOT NULL, arrays BLOB NOT NULL, total_s REAL NOT NULL, written_at REAL NOT NULL);
CREATE TABLE store_info (name TEXT PRIMARY KEY, value TEXT NOT NULL);
INSERT INTO store_info VALUES ('schema_version', '1');
"""


def write_v1_store(path: Path, results_specs) -> None:
    """A store as schema 1 wrote it: every array float64, one shuffled zlib blob per run."""
    import json
    import struct
    import zlib
    db = sqlite3.connect(path)
    db.executescript(_V1_SCHEMA)
    for result, spec in results_specs:
        meta, arrays = result.to_record()
        header = json.dumps([[k, list(np.shape(v))] for k, v in arrays.items()]).encode()
        flat = np.concatenate([np.asarray(v, "<f8").reshape(-1) for v in arrays.values()] or [np.zeros(0)])
        blob = struct.pack("<I", len(header)) + header + zlib.compress(flat.view(np.uint8).reshape(-1, 8).T.tobytes())
        db.execute("INSERT INTO runs VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                   (result.key, result.status, result.error, result.planner, result.map_name, len(result.robots),
                    spec.canonical_json(), json.dumps(meta), blob, result.total_s, 1.0))
    db.commit()
    db.close()


def test_schema_1_store_migrates_in_place(tmp_path, capsys):
    specs = tiny_specs(6)
    results = [fake_run(s) for s in specs[:5]] + [RunResult(specs[5].key, "failed", "AGD", "W", error="boom")]
    write_v1_store(tmp_path / "r.sqlite", zip(results, specs))
    with ResultStore(tmp_path / "r.sqlite") as store:
        assert f"migrated 6 runs from store schema 1 to {SCHEMA_VERSION}" in capsys.readouterr().err
        back = store.get_many([s.key for s in specs])
        assert [comparable(back[r.key]) for r in results] == [comparable(r) for r in results]
        assert store.spec_json(specs[0].key) == specs[0].canonical_json()
        assert store.failures() == {specs[5].key: "boom"}
        summary = store.summaries([specs[0].key])[specs[0].key]
        assert summary.evaluation.time_to_coverage_s(0.95) == np.float32(results[0].evaluation.time_to_coverage_s(0.95))
    with ResultStore(tmp_path / "r.sqlite") as store:  # migrated once
        assert len(store) == 6 and capsys.readouterr().err == ""


# --- schema 2 stores migrate ----------------------------------------------------------------------
def schema_2_records(result: RunResult) -> tuple:
    """(summary, exposure, energy) blobs of ``result`` as schema 2 wrote them: a CRC-32, the JSON
    header, raw float64 coverage times and float32 level energies; every curve at full precision."""
    import json
    import struct
    import zlib
    robots = [RobotRun(r.robot_type, r.variant, r.n_waypoints, r.duration_s, np.asarray(r.energy_t_s, np.float32),
                       np.asarray(r.energy_wh, np.float32)) for r in result.robots]
    energy = {}
    for i, r in enumerate(robots):
        energy[f"energy_t_s.{i}"], energy[f"energy_wh.{i}"] = r.energy_t_s, r.energy_wh
    ev = result.evaluation
    times = np.asarray(ev.coverage_times_s, float)
    level, final = {}, {}
    for r in robots:
        e = np.where(times >= r.duration_s, r.final_energy_wh,
                     np.interp(np.clip(times, 0.0, r.duration_s), r.energy_t_s, r.energy_wh))
        level[r.robot_type] = np.maximum(level[r.robot_type], e) if r.robot_type in level else e
        final[r.robot_type] = max(final.get(r.robot_type, 0.0), r.final_energy_wh)
    info = {"final_coverage": float(ev.final_coverage), "types": list(level),
            "final_energy_wh": [final[t] for t in level], "regular": True, "n_fractions": len(times)}
    head = json.dumps(info).encode()
    body = struct.pack("<I", len(head)) + head + times.astype("<f8").tobytes() + b"".join(
        level[t].astype("<f4").tobytes() for t in level)
    exposure = {"exposure_t_s": np.asarray(ev.exposure_t_s, float), "exposure": np.asarray(ev.exposure, float)}
    return struct.pack("<I", zlib.crc32(body)) + body, pack_arrays(exposure, 9), pack_arrays(energy, 9)


def curvy(result: RunResult) -> RunResult:
    """``result`` with each robot's energy curve made quadratic (E = a t^2): many knots at ENERGY_RTOL."""
    robots = []
    for r in result.robots:
        t = np.linspace(0.0, r.duration_s, 4000)
        robots.append(dataclasses.replace(r, energy_t_s=t, energy_wh=r.energy_wh[-1] * (t / r.duration_s) ** 2))
    knots = [simplify_energy_curve(r.energy_t_s, r.energy_wh) for r in robots]
    robots = [dataclasses.replace(r, energy_t_s=t, energy_wh=e) for r, (t, e) in zip(robots, knots)]
    return dataclasses.replace(result, robots=tuple(robots))


def test_schema_2_store_migrates_to_what_a_fresh_store_holds(tmp_path, capsys):
    """A migrated record is byte for byte what storing the run afresh gives (same summary, same
    coarsened curves), so a migrated store and a re-simulated one give the same fronts."""
    import json
    import zlib
    bare = MapSpec("B", 100.0, 60.0)  # no targets: its curves are coarsened
    specs = [*tiny_specs(3), RunSpec.build(bare, "AGD", [robot("ground")] * 2, seed=9)]
    results = [curvy(fake_run(s)) for s in specs]
    db = sqlite3.connect(tmp_path / "old.sqlite")
    from simulation.store.results import _SCHEMA
    db.executescript(_SCHEMA + "INSERT INTO store_info VALUES ('schema_version', '2');")
    for spec, result in zip(specs, results):
        summary, exposure, energy = schema_2_records(result)
        db.execute("INSERT INTO runs VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?)",
                   (result.key, "ok", "", result.planner, result.map_name, len(result.robots),
                    float(result.evaluation.final_coverage), 0.05, 0.06, 1.0, json.dumps(result.to_record()[0]),
                    summary, exposure))
        compressed_spec = zlib.compress(spec.canonical_json().encode())
        db.execute("INSERT INTO curves VALUES (?,?,?)", (result.key, compressed_spec, energy))
    db.commit()
    db.close()
    with ResultStore(tmp_path / "old.sqlite"):
        assert f"migrated 4 runs from store schema 2 to {SCHEMA_VERSION}" in capsys.readouterr().err
    with ResultStore(tmp_path / "fresh.sqlite") as fresh:
        for spec, result in zip(specs, results):
            fresh.put(dataclasses.replace(result, cpu_s=0.05, total_s=0.06), spec)
    read = "SELECT r.key, summary, exposure, energy FROM runs r JOIN curves c USING (key) ORDER BY r.key"
    migrated, stored = (sqlite3.connect(tmp_path / f).execute(read).fetchall() for f in ("old.sqlite", "fresh.sqlite"))
    assert migrated == stored
    with ResultStore(tmp_path / "old.sqlite") as store:
        back = store.get_many([s.key for s in specs])
        coarse, full = back[specs[-1].key].robots[0], back[specs[0].key].robots[0]
        assert len(coarse.energy_t_s) < len(curvy(fake_run(specs[-1])).robots[0].energy_t_s) / 2
        assert len(full.energy_t_s) == len(results[0].robots[0].energy_t_s)  # a map with targets: untouched


def test_coverage_only_curves_stay_within_their_tolerance_and_levels_stay_exact(tmp_path):
    bare = MapSpec("B", 100.0, 60.0)
    spec = RunSpec.build(bare, "AGD", [robot("ground")] * 2, seed=9)
    result = curvy(fake_run(spec))
    with ResultStore(tmp_path / "r.sqlite") as store:
        store.put(result, spec)
        back, summary = store.get(spec.key), store.summaries([spec.key])[spec.key]
    for before, after in zip(result.robots, back.robots):
        taus = np.linspace(0.0, before.duration_s, 997)
        exact = np.array([before.energy_at_wh(t) for t in taus])
        stored = np.array([after.energy_at_wh(t) for t in taus])
        assert np.all(np.abs(stored - exact) <= (COVERAGE_ONLY_ENERGY_RTOL + 1e-6) * exact + 1e-5)
        assert np.any(np.abs(stored - exact) > 1e-5 * exact + 1e-5)  # really coarser than ENERGY_RTOL
    tau = summary.evaluation.time_to_coverage_s(0.5)
    exact = max(r.energy_at_wh(tau) for r in result.robots)
    assert summary.energy_by_type_at(tau)["ground"] == pytest.approx(exact, rel=3e-7)  # levels from the full curves
