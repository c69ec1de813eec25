"""Simulation with parallel workers from any caller: a plain script without a main guard, a script
read from standard input, ``python -c``; and a worker that truly dies is reported with its cause.

Each caller runs in a fresh folder with an empty cache (a new user's first step). The workers are
fresh interpreters (simulation.workers) that never re-import the caller's ``__main__``.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from simulation.store import ResultStore
from simulation.tabulation import tabulate
from simulation.workers import WorkerDied
from tests.support.store_fakes import REPO, fake_run, tiny_specs

# No main guard, on purpose: the README example is run like this by new users.
SCRIPT = """
import json, milpdesign as md
from simulation.store import ResultStore
from simulation.tabulation import tabulate
from tests.support.store_fakes import fake_run, tiny_specs
with ResultStore("runs.sqlite") as store:
    summary = tabulate(tiny_specs(6), store, workers=2, progress=False, run_fn=fake_run)
print(json.dumps({"done": summary.done, "backend": summary.backend}))
"""


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(REPO), "MILPDESIGN_CACHE": "cache"}


@pytest.mark.parametrize("caller", ["script", "stdin", "-c"])
def test_parallel_tabulation_works_without_a_main_guard(tmp_path, caller):
    if caller == "script":
        (tmp_path / "example.py").write_text(SCRIPT)
        argv, stdin = [sys.executable, "example.py"], None
    elif caller == "stdin":
        argv, stdin = [sys.executable, "-"], SCRIPT
    else:
        argv, stdin = [sys.executable, "-c", SCRIPT], None
    proc = subprocess.run(argv, input=stdin, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == {"done": 6, "backend": "2 local processes"}
    with ResultStore(tmp_path / "runs.sqlite") as store:
        assert len(store.statuses([s.key for s in tiny_specs(6)])) == 6


def dying_run(spec):
    """Kills its own worker process (as the kernel's OOM killer would) on the second spec."""
    if spec.seed == 1:
        os.kill(os.getpid(), 9)
    return fake_run(spec)


def test_a_worker_that_dies_is_reported_with_its_cause(tmp_path):
    specs = tiny_specs(4)
    died = r"worker process died while running \w{12} \(killed by SIGKILL\)"
    with ResultStore(tmp_path / "runs.sqlite") as store, pytest.raises(WorkerDied, match=died):
        tabulate(specs, store, workers=2, progress=False, run_fn=dying_run)


def test_a_run_function_of_the_callers_main_is_refused_with_a_reason(tmp_path):
    def local(spec):
        return fake_run(spec)
    local.__module__ = "__main__"
    with ResultStore(tmp_path / "runs.sqlite") as store, pytest.raises(ValueError, match="defined in __main__"):
        tabulate(tiny_specs(3), store, workers=2, progress=False, run_fn=local)


def test_workers_do_not_outlive_the_pool():
    psutil = pytest.importorskip("psutil")
    from simulation.workers import WorkerPool
    with WorkerPool(2, fake_run) as pool:
        pids = [w.proc.pid for w in pool.workers]
        assert all(psutil.pid_exists(p) for p in pids)
    assert not any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE for p in pids)
