"""A worker process killed mid-run (SIGKILL, the OOM killer) ends ``simulate`` with one line
naming the run and the worker's exit status, no traceback; the runs finished before are stored
and the re-run simulates only the rest."""
from __future__ import annotations

import functools
import os
import signal
from pathlib import Path

from simulation.store import ResultStore
from simulation.tabulation import tabulate
from tests.support.store_fakes import fake_run

from milpdesign.cli import main
from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from milpdesign.tables import store_access
from milpdesign.tables.study_runs import study_runs

MINI = str(Path(__file__).resolve().parents[1] / "data" / "mini.toml")
DIE_ON = "MILPDESIGN_TEST_DIE_ON_KEY"


def dying_run(spec):
    """fake_run, except that the worker running the spec named by $MILPDESIGN_TEST_DIE_ON_KEY kills itself."""
    if spec.key == os.environ.get(DIE_ON):
        os.kill(os.getpid(), signal.SIGKILL)
    return fake_run(spec)


def test_simulate_reports_a_killed_worker_in_one_line_and_the_rerun_resumes(tmp_path, monkeypatch, capfd):
    keys = list(dict.fromkeys(s.key for *_, s in study_runs(load_study(MINI), load_catalog())))
    monkeypatch.setattr(store_access, "tabulate", functools.partial(tabulate, run_fn=dying_run))
    monkeypatch.setenv(DIE_ON, keys[len(keys) // 2])
    cache = tmp_path / "cache"
    code = main(["-q", "simulate", MINI, "--workers", "2", "--cache", str(cache)])
    err = capfd.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and "Traceback" not in err and len(lines) == 1, err
    assert lines[0].startswith(f"error: a worker process died while running {keys[len(keys) // 2][:12]} "
                               "(killed by SIGKILL)") and "re-run the command to resume" in lines[0]
    with ResultStore.open(cache) as store:
        stored = len(store.statuses(keys))
    assert 0 < stored < len(keys)
    monkeypatch.delenv(DIE_ON)
    assert main(["simulate", MINI, "--workers", "2", "--cache", str(cache)]) == 0
    assert f"{len(keys) - stored} simulated now (0 failed), {stored} already in the store" in capfd.readouterr().out
