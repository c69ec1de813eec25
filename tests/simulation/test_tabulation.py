"""Tabulation: skip/resume, failure recording and retry, and identical results on every backend
(in-process, local process pool, a real Dask LocalCluster). Uses the analytic ``fake_run``."""
from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from simulation.model import MapSpec
from simulation.run import RunSpec, simulate
from simulation.store import ResultStore
from simulation.tabulation import TabulationSummary, run_guarded, tabulate
from tests.support.fleets import robot
from tests.support.store_fakes import REPO, comparable, fake_run, interrupting_fake_run, tiny_specs, wait_for_committed


def real_tiny_specs() -> list[RunSpec]:
    world = MapSpec("tiny", 200.0, 160.0, ((50.0, 60.0),))
    fleet = [robot("ground"), robot("aerial_l", "V2")]
    return [RunSpec.build(world, p, fleet, seed=1) for p in ("AGD", "DARP", "MRTA")]


def test_real_run_energy_curve_matches_executor(tmp_path):
    """The knots reproduce executor.energy_at_wh on the real trajectory to 1e-5, and to 1e-5 +
    2.5e-7 once stored (float32 rounding of times and energies)."""
    from simulation.executor import energy_at_wh, execute
    from simulation.planners import get_planner
    spec = real_tiny_specs()[0]
    result = simulate(spec)
    assert result.ok, result.error
    assert set(result.runtimes_s) == {"planner", "executor", "evaluator"}
    assert result.total_s >= sum(result.runtimes_s.values()) and result.cpu_s > 0
    plan = get_planner(spec.planner)(list(spec.robots), spec.world, list(spec.starts_xy), spec.seed)
    with ResultStore(tmp_path / "r.sqlite") as store:  # and read back from the store (float32 knots)
        store.put(result, spec)
        back = store.get(spec.key)
    for robot_spec, start, wp, kept, stored in zip(spec.robots, spec.starts_xy, plan.waypoints, result.robots,
                                                   back.robots):
        traj = execute(robot_spec, start, wp, ds_m=spec.ds_m)
        assert kept.duration_s == stored.duration_s == traj.duration_s and stored.n_waypoints == len(wp)
        for tau in np.linspace(0.0, traj.duration_s * 1.1, 301)[1:]:
            exact = energy_at_wh(traj, tau)
            assert abs(kept.energy_at_wh(tau) - exact) <= 1e-5 * exact + 2e-6
            assert abs(stored.energy_at_wh(tau) - exact) <= (1e-5 + 2.5e-7) * exact + 2e-6


def store_contents(store: ResultStore) -> dict:
    return {k: comparable(r) for k, r in store.get_many(store.statuses()).items()}


def test_skip_and_resume(tmp_path):
    specs = tiny_specs(12)
    with ResultStore(tmp_path / "r.sqlite") as store:
        first = tabulate(specs[:5], store, workers=1, progress=False, run_fn=fake_run)
        assert (first.runs_total, first.done, first.skipped, first.failed) == (5, 5, 0, 0)
        assert first.cpu_s == pytest.approx(5 * 0.05) and first.run_s == pytest.approx(5 * 0.06)
        assert first.stage_s == pytest.approx({"planner": 0.05, "executor": 0.1, "evaluator": 0.15})
        again = tabulate(specs + specs[:3], store, workers=1, progress=False, run_fn=fake_run)  # duplicates
        assert (again.runs_total, again.done, again.skipped) == (12, 7, 5)
        assert len(store) == 12
        assert tabulate(specs, store, workers=1, progress=False, run_fn=fake_run).done == 0


def test_failures_recorded_grouped_and_retried(tmp_path, monkeypatch):
    specs = tiny_specs(6) + tiny_specs(2, planner="FAIL")
    monkeypatch.setenv("FAKE_FAIL_SEED", "3")
    with ResultStore(tmp_path / "r.sqlite") as store:
        summary = tabulate(specs, store, workers=1, progress=False, run_fn=fake_run)
        assert (summary.done, summary.failed) == (8, 3)
        assert {e: len(k) for e, k in summary.errors.items()} == {"RuntimeError: planner exploded": 3}
        assert "3 x RuntimeError: planner exploded" in summary.report()
        assert len(store.failures()) == 3 and store.get(specs[3].key).error == "RuntimeError: planner exploded"
        # stored failures are skipped by default ...
        skip = tabulate(specs, store, workers=1, progress=False, run_fn=fake_run)
        assert (skip.done, skip.skipped, skip.skipped_failed) == (0, 8, 3)
        # ... and re-run on request; the transient one now succeeds, the FAIL planner fails again
        monkeypatch.delenv("FAKE_FAIL_SEED")
        retry = tabulate(specs, store, workers=1, progress=False, run_fn=fake_run, retry_failed=True)
        assert (retry.done, retry.skipped, retry.failed) == (3, 5, 2)
        assert store.statuses([specs[3].key]) == {specs[3].key: "ok"} and len(store) == 8


def test_ctrl_c_leaves_store_consistent_and_resumable(tmp_path):
    specs = tiny_specs(8)
    with ResultStore(tmp_path / "r.sqlite") as store:
        with pytest.raises(KeyboardInterrupt):
            tabulate(specs, store, workers=1, progress=False, run_fn=interrupting_fake_run)
        assert store.integrity_ok() and set(store.statuses()) == {s.key for s in specs[:3]}
        resumed = tabulate(specs, store, workers=1, progress=False, run_fn=fake_run)
        assert (resumed.skipped, resumed.done) == (3, 5) and len(store) == 8


_INTERRUPT_SCRIPT = textwrap.dedent("""
    import sys
    from simulation.store import ResultStore
    from simulation.tabulation import tabulate
    from tests.support.store_fakes import slow_fake_run, tiny_specs
    try:
        tabulate(tiny_specs(400), ResultStore(sys.argv[1]), workers=2, progress=False, run_fn=slow_fake_run)
    except KeyboardInterrupt:
        sys.exit(130)
""")


def test_ctrl_c_stops_a_process_pool_promptly(tmp_path):
    """SIGINT to the whole process group (what a terminal's Ctrl-C does) stops pool and writer."""
    path = tmp_path / "r.sqlite"
    proc = subprocess.Popen([sys.executable, "-c", _INTERRUPT_SCRIPT, str(path)], cwd=REPO,
                            env={**os.environ, "PYTHONPATH": str(REPO)}, start_new_session=True)
    try:
        committed = wait_for_committed(path, 5)
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=20) == 130
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    with ResultStore(path) as store:
        assert store.integrity_ok() and committed <= len(store) < 400
        assert all(r.ok for r in store.get_many(store.statuses()).values())


def test_run_guarded_catches_and_checks_key():
    spec = tiny_specs(1)[0]
    other = tiny_specs(2)[1]
    assert run_guarded(fake_run, tiny_specs(1, planner="FAIL")[0]).error == "RuntimeError: planner exploded"
    bad = run_guarded(lambda s: fake_run(other), spec)
    assert bad.status == "failed" and "returned key" in bad.error
    assert run_guarded(fake_run, spec).ok


def test_simulate_never_raises_on_a_bad_run():
    world = MapSpec("W", 50.0, 50.0)
    spec = RunSpec.build(world, "NOPE", [robot("ground")])
    result = simulate(spec)
    assert result.status == "failed" and result.key == spec.key
    assert result.error.startswith(("ValueError: unknown planner", "ModuleNotFoundError"))


def test_process_pool_equals_in_process(tmp_path):
    specs = tiny_specs(6)
    with ResultStore(tmp_path / "a.sqlite") as a, ResultStore(tmp_path / "b.sqlite") as b:
        tabulate(specs, a, workers=1, progress=False, run_fn=fake_run)
        pooled = tabulate(specs, b, workers=2, progress=False, run_fn=fake_run)
        assert pooled.backend == "2 local processes" and pooled.done == 6
        assert store_contents(a) == store_contents(b)


def test_dask_cluster_equals_local(tmp_path):
    import distributed
    specs = tiny_specs(5) + tiny_specs(1, planner="FAIL")
    with ResultStore(tmp_path / "local.sqlite") as local, ResultStore(tmp_path / "dask.sqlite") as remote:
        tabulate(specs, local, workers=1, progress=False, run_fn=fake_run)
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                      dashboard_address=None) as cluster:
            summary = tabulate(specs, remote, scheduler=cluster.scheduler_address, progress=False, run_fn=fake_run)
            assert summary.backend.startswith("dask tcp://127.0.0.1") and (summary.done, summary.failed) == (6, 1)
            assert tabulate(specs, remote, scheduler=cluster.scheduler_address, progress=False,
                            run_fn=fake_run).done == 0
            # one real tiny run per planner too (planner -> executor -> evaluator on the worker)
            tabulate(real_tiny_specs(), local, workers=1, progress=False)
            tabulate(real_tiny_specs(), remote, scheduler=cluster.scheduler_address, progress=False)
        assert store_contents(local) == store_contents(remote)
        assert set(local.statuses()) == {s.key for s in specs + real_tiny_specs()}
        assert all(local.get(s.key).ok for s in real_tiny_specs())


def test_summary_report_fits_one_screen():
    summary = TabulationSummary(runs_total=10, done=4, skipped=6, failed=1, cpu_s=7.0, run_s=8.0, wall_s=4.0,
                                backend="x",
                                errors={f"E{i}": ["k" * 64] for i in range(20)})
    text = summary.report()
    assert len(text.splitlines()) <= 15 and "x2.00" in text and "12 more distinct errors" in text
    assert not math.isnan(summary.cpu_s)


def test_bad_workers():
    with pytest.raises(ValueError, match="workers"):
        tabulate([], None, workers=0)


# --- several writers, orphans, unreachable scheduler ------------------------------------------------
_SHARE_SCRIPT = textwrap.dedent("""
    import sys
    from simulation.store import ResultStore
    from simulation.tabulation import tabulate
    from tests.support.store_fakes import slow_fake_run, tiny_specs
    with ResultStore(sys.argv[1]) as store:
        s = tabulate(tiny_specs(int(sys.argv[2])), store, workers=int(sys.argv[3]), progress=False,
                     run_fn=slow_fake_run)
    print(s.done, s.skipped, s.by_others)
""")


@pytest.mark.parametrize("workers", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_two_writers_share_the_work(tmp_path, workers):
    """Two processes on one store: every run simulated exactly once, both did some of it."""
    path, n = tmp_path / "r.sqlite", 40
    ResultStore(path).claim([], "nobody", lease_s=1.0, limit=0)  # create the store before both start
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    procs = [subprocess.Popen([sys.executable, "-c", _SHARE_SCRIPT, str(path), str(n), str(workers)], cwd=REPO,
                              env=env, stdout=subprocess.PIPE, text=True) for _ in range(2)]
    counts = [tuple(map(int, p.communicate(timeout=120)[0].split())) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    done = [c[0] for c in counts]
    assert sum(done) == n and min(done) > 0, counts  # no run twice, and the work was shared
    assert all(d + skipped + others == n for d, skipped, others in counts)
    with ResultStore(path) as store:
        assert len(store) == n and store._db.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0


def test_claims_of_live_processes_are_left_to_them_and_expired_ones_taken_over(tmp_path):
    import threading
    specs = tiny_specs(6)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # its pid no longer exists
    with ResultStore(tmp_path / "r.sqlite") as store:
        host = __import__("socket").gethostname()
        store.claim([specs[0].key], "elsewhere:1:a", lease_s=0.6, limit=1)  # another host; lease runs out
        store.claim([specs[1].key], f"{host}:{dead.pid}:b", lease_s=3600, limit=1)  # this host, dead process
        store.claim([specs[2].key], "elsewhere:2:c", lease_s=3600, limit=1)  # alive elsewhere: it delivers
        finisher = threading.Timer(1.5, lambda: ResultStore(tmp_path / "r.sqlite").put(fake_run(specs[2]), specs[2]))
        finisher.start()
        summary = tabulate(specs, store, workers=1, progress=False, run_fn=fake_run, lease_s=2.0)
        finisher.join()
        assert (summary.done, summary.by_others, summary.skipped) == (5, 1, 0)
        assert "1 simulated by another process" in summary.report()
        assert set(store.statuses()) == {s.key for s in specs}


_ORPHAN_SCRIPT = textwrap.dedent("""
    import sys
    from simulation.store import ResultStore
    from simulation.tabulation import tabulate
    from tests.support.store_fakes import slow_fake_run, tiny_specs
    tabulate(tiny_specs(400), ResultStore(sys.argv[1]), workers=2, progress=False, run_fn=slow_fake_run)
""")


def test_sigkill_of_the_parent_leaves_no_worker_alive(tmp_path):
    psutil = pytest.importorskip("psutil")
    path = tmp_path / "r.sqlite"
    proc = subprocess.Popen([sys.executable, "-c", _ORPHAN_SCRIPT, str(path)], cwd=REPO,
                            env={**os.environ, "PYTHONPATH": str(REPO)}, start_new_session=True)
    try:
        assert wait_for_committed(path, 4) >= 4
        children = psutil.Process(proc.pid).children(recursive=True)
        assert len(children) >= 2  # the two worker processes
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        _gone, alive = psutil.wait_procs(children, timeout=10)
        alive = [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
        assert not alive, [p.cmdline() for p in alive]
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)


def test_unreachable_scheduler_is_one_line_within_10_s(tmp_path, capsys):
    from milpdesign.cli import main
    mini = str(REPO / "tests" / "data" / "mini.toml")
    start = time.perf_counter()
    code = main(["simulate", mini, "--scheduler", "tcp://127.0.0.1:9", "--cache", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert time.perf_counter() - start < 10
    assert code == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "tcp://127.0.0.1:9" in err and "no Dask scheduler answered" in err
