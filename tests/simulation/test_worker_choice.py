"""The default worker count: workers start only when they pay for their fixed cost (loading the
kernels), judged from runs simulated first in the calling process, and the summary says how many
ran and why. Uses the analytic ``fake_run`` with the CPU seconds it reports set per test."""
from __future__ import annotations

import dataclasses
import os
import time

import pytest

from simulation import tabulation
from simulation.store import ResultStore
from simulation.tabulation import SAMPLE_RUNS, _choose_workers, _spread_first, tabulate
from simulation.workers import WORKER_EXTRA_CPU_S, paying_workers
from tests.support.store_fakes import fake_run, tiny_specs

LOAD_CPU_S = 3.0  # what the first run of a planner in a process costs on top of a typical run
_SEEN_PLANNERS: set = set()


def cheap_run(spec):
    """0.05 CPU-s a run, LOAD_CPU_S more for the first run of a planner in this process."""
    first = spec.planner not in _SEEN_PLANNERS
    _SEEN_PLANNERS.add(spec.planner)
    return dataclasses.replace(fake_run(spec), cpu_s=0.05 + (LOAD_CPU_S if first else 0.0))


def costly_run(spec):
    return dataclasses.replace(fake_run(spec), cpu_s=2.0)


@pytest.fixture(autouse=True)
def fresh_process(monkeypatch):
    """Nothing loaded yet, two cores, the other one idle."""
    monkeypatch.setattr(tabulation, "_LOAD_CPU_S", {})
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(tabulation, "idle_cpu_s", time.perf_counter)
    _SEEN_PLANNERS.clear()


@pytest.mark.parametrize("runs_left, run_cpu_s, start_cpu_s, cores, expected", [
    (36, 0.5, 3.0, 2, 2),  # W = 18: two save 18 - (3 + 9) = 6 s of wall for 6 CPU-s: they pay
    (35, 0.5, 3.0, 2, 1),  # W = 17.5: they would save 5.75 s for 6 CPU-s
    (36, 0.5, 3.0, 4, 3),  # three save 9 s for 9 CPU-s; four would save 10.5 s for 15
    (1000, 0.5, 3.0, 1, 1),  # one core: nothing to gain
    (3, 100.0, 3.0, 8, 3),  # never more processes than runs
    (36, 0.5, 3.0, 1.5, 1),  # half a core idle: two would save 3 s for 6 CPU-s
    (100, 0.5, 3.0, 1.5, 2),  # W = 50: two save 50 - (3 + 33.3) s for 6 CPU-s
])
def test_paying_workers(runs_left, run_cpu_s, start_cpu_s, cores, expected):
    assert paying_workers(runs_left, run_cpu_s, start_cpu_s, cores) == expected


def test_spread_first_samples_across_the_batch_and_keeps_every_spec():
    todo = list(range(100))
    spread = _spread_first(todo, 12)
    assert spread[:12] == [0, 9, 18, 27, 36, 45, 54, 63, 72, 81, 90, 99]
    assert sorted(spread) == todo and _spread_first(todo[:5], 12) == todo[:5]


def test_small_batch_stays_in_process_and_says_why(tmp_path):
    specs = tiny_specs(60)  # one planner: one load of 3 CPU-s against ~2.4 CPU-s of runs left
    with ResultStore(tmp_path / "r.sqlite") as store:
        summary = tabulate(specs, store, progress=False, run_fn=cheap_run)
        assert len(store) == 60
    assert summary.backend == "in-process" and summary.done == 60
    start_cpu_s = WORKER_EXTRA_CPU_S + LOAD_CPU_S
    assert summary.workers_why == (f"1 (this process): the {60 - SAMPLE_RUNS} runs left take ~2.4 CPU-s (0.050 per "
                                   f"run, from {SAMPLE_RUNS} runs here), a worker ~{start_cpu_s:.1f} CPU-s to start, "
                                   "2.0 cores free; workers would not pay")
    assert f"workers: {summary.workers_why}" in summary.report()


def test_costly_batch_starts_workers_that_pay(tmp_path):
    specs = tiny_specs(40)
    with ResultStore(tmp_path / "r.sqlite") as store:
        summary = tabulate(specs, store, progress=False, run_fn=costly_run)
        assert len(store) == 40
    assert summary.backend == f"2 local processes after {SAMPLE_RUNS} runs in-process" and summary.done == 40
    assert summary.workers_why.startswith(f"2 local processes: the {40 - SAMPLE_RUNS} runs left take ~56.0 CPU-s")


def test_costly_batch_on_a_busy_machine_stays_in_process(tmp_path, monkeypatch):
    monkeypatch.setattr(tabulation, "idle_cpu_s", lambda: 1000.0)  # no core idle while sampling
    with ResultStore(tmp_path / "r.sqlite") as store:
        summary = tabulate(tiny_specs(40), store, progress=False, run_fn=costly_run)
    assert summary.backend == "in-process" and summary.workers_why.endswith("1.0 cores free; workers would not pay")


def test_asked_counts_and_tiny_batches_say_so(tmp_path):
    with ResultStore(tmp_path / "r.sqlite") as store:
        assert tabulate(tiny_specs(3), store, workers=1, progress=False, run_fn=fake_run).workers_why == \
            "1 (this process), as asked"
        assert tabulate(tiny_specs(8), store, progress=False, run_fn=fake_run).workers_why == \
            f"1 (this process): 5 runs, no more than the {SAMPLE_RUNS} the count is chosen from"
        assert tabulate(tiny_specs(9), store, progress=False, run_fn=fake_run).workers_why == "1 (this process)"
        assert tabulate(tiny_specs(9), store, progress=False, run_fn=fake_run).workers_why == ""  # nothing to run


def test_nothing_sampled_when_another_process_holds_every_run():
    assert _choose_workers([], 5, 2.0) == (1, "1 (this process): the 5 runs left are held by another process")


def test_runs_another_process_holds_are_waited_for_then_taken_over(tmp_path):
    specs = tiny_specs(6)
    with ResultStore(tmp_path / "r.sqlite") as store:
        store.claim([s.key for s in specs], "elsewhere:1:a", lease_s=0.6, limit=6)  # another host; its lease runs out
        summary = tabulate(specs, store, progress=False, run_fn=fake_run, lease_s=2.0)
        assert len(store) == 6
    assert summary.done == 6 and summary.backend == "in-process"
    assert summary.workers_why == "1 (this process): the 6 runs left are held by another process"
