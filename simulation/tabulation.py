"""Run many simulations into the results store: local process pool or a Dask cluster, resumable.

:func:`tabulate` deduplicates the specs by key, skips every run already finished in the store
(failed ones too, unless ``retry_failed``), sends the rest out and commits each result in the
calling process (the single writer) as soon as it comes back, one transaction per run. Hence:

- re-running a batch only simulates what is missing; the same spec is never simulated twice;
- Ctrl-C, a crash or SIGKILL of the caller lose at most the runs in flight: the store stays
  consistent and the next call resumes;
- results do not depend on where a run executed: a run is a pure function of its spec, and
  every backend calls the same ``run_fn`` on the same pickled spec.

Backends: ``workers == 1`` runs in-process (no pool; easiest to debug); otherwise a
``concurrent.futures.ProcessPoolExecutor`` with the "spawn" start method (``workers=None``: all
cores); with ``scheduler="tcp://host:8786"`` a ``dask.distributed.Client`` ships runs to the
cluster's workers (which must import this repository, e.g. started from its root with
``PYTHONPATH=.``). ``run_fn`` must be a module-level function (picklable by reference); it is
wrapped so that an exception becomes a failed :class:`~simulation.run.RunResult`.

Example
-------
>>> summary = tabulate(specs, ResultStore.open(), workers=2)   # doctest: +SKIP
>>> print(summary.report())                                     # doctest: +SKIP
"""
from __future__ import annotations

import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field

from simulation.optional import require
from simulation.run import STAGES, RunResult, RunSpec, error_line, failed_result, simulate
from simulation.store import ResultStore


@dataclass
class TabulationSummary:
    """What one :func:`tabulate` call did. Seconds: ``cpu_s`` sums the runs' process CPU times
    (the single-core cost, robust to other load on the machine), ``run_s`` their elapsed times,
    ``stage_s`` the elapsed times per stage, ``wall_s`` the whole call."""

    runs_total: int = 0  # distinct specs asked for
    done: int = 0  # simulated now (ok or failed)
    skipped: int = 0  # already finished in the store
    skipped_failed: int = 0  # of the skipped, how many are stored failures (retry_failed re-runs them)
    failed: int = 0  # of the done, how many failed
    errors: dict = field(default_factory=dict)  # error line -> keys of the runs that failed with it
    cpu_s: float = 0.0
    run_s: float = 0.0
    wall_s: float = 0.0
    stage_s: dict = field(default_factory=lambda: {s: 0.0 for s in STAGES})
    backend: str = ""

    def add(self, result: RunResult) -> None:
        self.done += 1
        self.cpu_s += result.cpu_s
        self.run_s += result.total_s
        for stage, seconds in result.runtimes_s.items():
            self.stage_s[stage] = self.stage_s.get(stage, 0.0) + seconds
        if not result.ok:
            self.failed += 1
            self.errors.setdefault(result.error, []).append(result.key)

    def report(self, max_errors: int = 8) -> str:
        """A one-screen, human-readable summary."""
        lines = [f"tabulation ({self.backend}): {self.runs_total} runs: {self.done} simulated now "
                 f"({self.failed} failed), {self.skipped} already in the store"
                 + (f" ({self.skipped_failed} stored failures, not retried)" if self.skipped_failed else "")]
        if self.done:
            per_run = self.cpu_s / self.done
            lines.append(f"time: {self.cpu_s:.1f} CPU-s ({per_run:.2f} CPU-s/run; {self.run_s:.1f} s elapsed in runs), "
                         f"{self.wall_s:.1f} s wall (x{self.run_s / max(self.wall_s, 1e-9):.2f} parallel)")
            staged = sum(self.stage_s.values())
            shares = ", ".join(f"{s} {v:.1f} s ({100 * v / staged:.0f}%)" if staged else f"{s} 0 s"
                               for s, v in self.stage_s.items())
            lines.append(f"stages: {shares}")
        for i, (error, keys) in enumerate(sorted(self.errors.items(), key=lambda kv: -len(kv[1]))):
            if i == max_errors:
                lines.append(f"... and {len(self.errors) - max_errors} more distinct errors")
                break
            lines.append(f"  {len(keys)} x {error}  (e.g. run {keys[0][:12]})")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.report()


def run_guarded(run_fn: Callable[[RunSpec], RunResult], spec: RunSpec) -> RunResult:
    """``run_fn(spec)``, with any exception turned into a failed result (runs in the workers)."""
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        result = run_fn(spec)
    except Exception as exc:
        return failed_result(spec, error_line(exc), total_s=time.perf_counter() - start,
                             cpu_s=time.process_time() - cpu_start)
    if result.key != spec.key:  # a run function must not answer for another spec
        return failed_result(spec, f"ValueError: run function returned key {result.key[:12]} for {spec.key[:12]}",
                             total_s=result.total_s, cpu_s=result.cpu_s)
    return result


def pending_specs(specs: Iterable[RunSpec], store: ResultStore, *, retry_failed: bool = False):
    """(distinct specs in first-seen order, the ones still to run, skipped count, skipped failures)."""
    unique = {}
    for spec in specs:
        unique.setdefault(spec.key, spec)
    stored = store.statuses(unique)
    todo = [s for k, s in unique.items() if k not in stored or (retry_failed and stored[k] == "failed")]
    skipped = len(unique) - len(todo)
    skipped_failed = 0 if retry_failed else sum(1 for st in stored.values() if st == "failed")
    return list(unique.values()), todo, skipped, skipped_failed


def tabulate(specs: Iterable[RunSpec], store: ResultStore, *, workers: int | None = None,
             scheduler: str | None = None, retry_failed: bool = False, progress: bool = True,
             run_fn: Callable[[RunSpec], RunResult] = simulate) -> TabulationSummary:
    """Simulate every spec not yet finished in ``store`` and commit each result as it arrives.

    ``workers``: local processes (None = all cores, 1 = in this process); ignored when
    ``scheduler`` (a Dask scheduler address) is given. ``progress`` draws a tqdm bar (rate, ETA)
    on stderr. Returns a :class:`TabulationSummary`; re-raises KeyboardInterrupt after stopping
    the backend (the store keeps every committed run). Complexity: one run_fn call per pending
    spec, one SQLite transaction per result.
    """
    from tqdm.auto import tqdm

    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    wall_start = time.perf_counter()
    unique, todo, skipped, skipped_failed = pending_specs(specs, store, retry_failed=retry_failed)
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    if scheduler is not None:
        backend = f"dask {scheduler}"
    elif n_workers == 1 or len(todo) <= 1:
        backend = "in-process"
    else:
        backend = f"{min(n_workers, len(todo))} local processes"
    summary = TabulationSummary(runs_total=len(unique), skipped=skipped, skipped_failed=skipped_failed,
                                backend=backend)
    specs_by_key = {s.key: s for s in todo}
    bar = tqdm(total=len(todo), unit="run", disable=not progress, file=sys.stderr, dynamic_ncols=True,
               desc="simulating")

    def commit(result: RunResult) -> None:
        store.put(result, specs_by_key.get(result.key))
        summary.add(result)
        bar.update(1)
        if summary.failed:
            bar.set_postfix(failed=summary.failed, refresh=False)

    try:
        if not todo:
            pass
        elif scheduler is not None:
            _run_dask(todo, scheduler, run_fn, commit)
        elif backend == "in-process":
            for spec in todo:
                commit(run_guarded(run_fn, spec))
        else:
            _run_pool(todo, min(n_workers, len(todo)), run_fn, commit)
    finally:
        bar.close()
        summary.wall_s = time.perf_counter() - wall_start
    return summary


def _run_pool(todo: list, n_workers: int, run_fn, commit) -> None:
    """Process pool; keeps at most 2 x workers runs queued so Ctrl-C stops promptly."""
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=n_workers, mp_context=context)
    queue = iter(todo)
    in_flight = {}
    try:
        def refill():
            while len(in_flight) < 2 * n_workers:
                spec = next(queue, None)
                if spec is None:
                    return
                in_flight[pool.submit(run_guarded, run_fn, spec)] = spec

        refill()
        while in_flight:
            finished, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            for future in finished:
                spec = in_flight.pop(future)
                exc = future.exception()
                if exc is not None:  # the worker process itself died (e.g. out of memory)
                    raise RuntimeError(f"a worker process died while running {spec.key[:12]} "
                                       f"({error_line(exc)}); finished runs are stored, re-run to resume") from exc
                commit(future.result())
            refill()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_dask(todo: list, scheduler, run_fn, commit) -> None:
    """Ship runs to a Dask cluster; results stream back to this (the writer) process.

    A task that kills its worker repeatedly (Dask's KilledWorker) is recorded as a failed run.
    """
    distributed = require("distributed", "dask")
    Client, as_completed = distributed.Client, distributed.as_completed

    address = getattr(scheduler, "scheduler_address", scheduler)  # an address or a cluster object
    with Client(address) as client:
        futures = client.map(run_guarded, [run_fn] * len(todo), todo, key=[f"run-{s.key}" for s in todo],
                             pure=False)
        spec_of = {f.key: s for f, s in zip(futures, todo)}
        try:
            for future in as_completed(futures):
                if future.status == "error":
                    spec = spec_of[future.key]
                    commit(failed_result(spec, error_line(future.exception())))
                else:
                    commit(future.result())
                future.release()
        finally:
            client.cancel(futures)
