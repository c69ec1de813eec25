"""Run many simulations into the results store: local process pool or a Dask cluster, resumable.

:func:`tabulate` deduplicates the specs by key, skips every run already finished in the store
(failed ones too, unless ``retry_failed``), sends the rest out and commits each result in the
calling process (the writer) as soon as it comes back, one transaction per run. Hence:

- re-running a batch only simulates what is missing; the same spec is never simulated twice;
- Ctrl-C, a crash or SIGKILL of the caller lose at most the runs in flight: the store stays
  consistent and the next call resumes; worker processes end with the caller (SIGKILL included);
- two processes tabulating into one store share the work through leased claims (a run claimed
  by a live process is not simulated by the other; a crashed claimer's runs are taken over
  once its lease expires);
- results do not depend on where a run executed: a run is a pure function of its spec, and
  every backend calls the same ``run_fn`` on the same pickled spec.

Backends: ``workers == 1`` runs in-process (no pool; easiest to debug); otherwise local worker
processes of :mod:`simulation.workers`, fresh interpreters that never re-import the caller's
``__main__``, so a plain script, ``python -c``, standard input and a Jupyter kernel all work
without a main guard; with ``scheduler="tcp://host:8786"`` a ``dask.distributed.Client`` ships runs to the
cluster's workers (which must import this repository, e.g. started from its root with
``PYTHONPATH=.``). ``run_fn`` must be a module-level function (picklable by reference); it is
wrapped so that an exception becomes a failed :class:`~simulation.run.RunResult`.

The default (``workers=None``) starts workers only when they pay: every worker process loads the
compiled kernels before its first run, a fixed cost that a small batch never earns back. It
simulates ``SAMPLE_RUNS`` runs spread over the batch in this process, which measures the CPU per
run, from each planner's first run here, the cost of loading its kernels, and how many cores stood
idle meanwhile (on a machine others keep busy, more processes of ours gain nothing); then
:func:`~simulation.workers.paying_workers` says how many processes (at most all cores) finish the
rest soonest without spending more CPU on starting than they save in wall time, and the summary
says how many ran and why.

Example
-------
>>> summary = tabulate(specs, ResultStore.open(), workers=2)   # doctest: +SKIP
>>> print(summary.report())                                     # doctest: +SKIP
"""
from __future__ import annotations

import contextlib
import dataclasses
import os
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from simulation.errors import SetupError, StoreError
from simulation.optional import require
from simulation.progress import progress_bar
from simulation.run import STAGES, RunResult, RunSpec, error_line, failed_result, simulate
from simulation.store import ResultStore, new_owner
from simulation.store.integrity import verify_runs
from simulation.workers import WORKER_EXTRA_CPU_S, WorkerPool, idle_cpu_s, paying_workers, run_guarded

SAMPLE_RUNS = 12  # runs the default simulates in this process before choosing how many workers pay
LEASE_S = 30.0  # a claim not renewed for this long belongs to a crashed process and is taken over
SCHEDULER_TIMEOUT_S = 4.0  # connecting to a Dask scheduler (the CLI answers within 10 s)

# CPU seconds the first run of each planner in this process spent beyond a typical run: loading its
# compiled kernels, which every worker process pays again (measured once per process).
_LOAD_CPU_S: dict[str, float] = {}


@dataclass
class TabulationSummary:
    """What one :func:`tabulate` call did. Seconds: ``cpu_s`` sums the runs' process CPU times
    (the single-core cost, robust to other load on the machine), ``run_s`` their elapsed times,
    ``stage_s`` the elapsed times per stage, ``wall_s`` the whole call."""

    runs_total: int = 0  # distinct specs asked for
    done: int = 0  # simulated now (ok or failed)
    skipped: int = 0  # already finished in the store
    skipped_failed: int = 0  # of the skipped, how many are stored failures (retry_failed re-runs them)
    by_others: int = 0  # stored meanwhile by another process tabulating into the same store
    failed: int = 0  # of the done, how many failed
    errors: dict = field(default_factory=dict)  # error line -> keys of the runs that failed with it
    cpu_s: float = 0.0
    run_s: float = 0.0
    wall_s: float = 0.0
    stage_s: dict = field(default_factory=lambda: {s: 0.0 for s in STAGES})
    backend: str = ""
    workers_why: str = ""  # how many processes simulated and why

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
                 + (f" ({self.skipped_failed} stored failures, not retried)" if self.skipped_failed else "")
                 + (f", {self.by_others} simulated by another process" if self.by_others else "")]
        if self.workers_why:
            lines.append(f"workers: {self.workers_why}")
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

    def to_json(self) -> dict:
        """A JSON-ready dict of every field (``errors``: error line -> run keys)."""
        return dataclasses.asdict(self)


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
             run_fn: Callable[[RunSpec], RunResult] = simulate, lease_s: float = LEASE_S) -> TabulationSummary:
    """Simulate every spec not yet finished in ``store`` and commit each result as it arrives.

    ``workers``: local processes (1 = in this process; None = as many as pay, at most all cores:
    see the module docstring); ignored when ``scheduler`` (a Dask scheduler address) is given.
    ``progress`` draws a tqdm bar (rate, ETA) on stderr. Other processes may tabulate into the
    same store at the same time: runs are claimed a few at a time with a lease of ``lease_s``
    seconds that a heartbeat thread renews, runs claimed by a live process are left to it (and
    counted in ``by_others`` once it stores them), runs whose lease expired are taken over.
    Returns a :class:`TabulationSummary`; re-raises KeyboardInterrupt after stopping the backend
    (the store keeps every committed run).
    Complexity: one run_fn call per pending spec, one SQLite transaction per result and per claim
    batch.
    """
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    wall_start, started_at = time.perf_counter(), time.time()
    unique, todo, skipped, skipped_failed = pending_specs(specs, store, retry_failed=retry_failed)
    pending = {s.key for s in todo}
    # stored, but unreadable: never count them as "already in the store"
    verify_runs(store, (s.key for s in unique if s.key not in pending))
    chosen = workers is None and scheduler is None and len(todo) > 1
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    if scheduler is not None:
        backend, why = f"dask {scheduler}", ""
    elif chosen:
        todo = _spread_first(todo, SAMPLE_RUNS)
        backend, why = "in-process", ""  # until the sample says otherwise
    elif n_workers == 1 or len(todo) <= 1:
        backend, why = "in-process", "1 (this process)" + (", as asked" if workers == 1 else "")
    else:
        backend = f"{min(n_workers, len(todo))} local processes"
        why = f"{min(n_workers, len(todo))} local processes, as asked"
    summary = TabulationSummary(runs_total=len(unique), skipped=skipped, skipped_failed=skipped_failed,
                                backend=backend, workers_why=why if todo else "")
    client = _dask_client(scheduler) if scheduler is not None and todo else None  # fail before the bar
    _compile_kernels(todo, run_fn, backend, n_workers, progress)
    bar = progress_bar(total=len(todo), unit="run", disable=not (progress and todo), desc="simulating")
    claims = _Claims(store, todo, lease_s, retry_before=started_at if retry_failed else None)

    def commit(result: RunResult) -> None:
        store.put(result, claims.finish(result.key))
        summary.add(result)
        bar.update(1)
        if summary.failed:
            bar.set_postfix(failed=summary.failed, refresh=False)

    try:
        if not todo:
            pass
        elif client is not None:
            _run_dask(claims, client, run_fn, commit)
        elif chosen:
            idle_s, sample_start = idle_cpu_s(), time.perf_counter()
            sample = _run_here(claims, run_fn, commit, limit=SAMPLE_RUNS)
            idle_after_s, sample_s = idle_cpu_s(), time.perf_counter() - sample_start
            cores = n_workers if idle_s is None or idle_after_s is None or sample_s <= 0 \
                else min(n_workers, 1 + (idle_after_s - idle_s) / sample_s)  # ours and the idle ones
            k, summary.workers_why = _choose_workers(sample, len(claims.pending), cores)
            if k > 1:
                summary.backend = f"{k} local processes after {len(sample)} runs in-process"
                _run_pool(claims, k, run_fn, commit)
            else:
                _run_here(claims, run_fn, commit)
        elif backend == "in-process":
            _run_here(claims, run_fn, commit)
        else:
            _run_pool(claims, min(n_workers, len(todo)), run_fn, commit)
    finally:
        if client is not None:
            client.close()
        claims.close()
        summary.by_others = claims.by_others
        bar.update(claims.by_others)
        bar.close()
        summary.wall_s = time.perf_counter() - wall_start
    return summary


def _spread_first(todo: list, n: int) -> list:
    """``todo`` reordered so that its first ``n`` specs are spread evenly over it (a sample of
    every planner and fleet size), the others following in their order."""
    if len(todo) <= n:
        return todo
    picked = sorted({round(i * (len(todo) - 1) / (n - 1)) for i in range(n)})
    chosen = set(picked)
    return [todo[i] for i in picked] + [s for i, s in enumerate(todo) if i not in chosen]


def _run_here(claims: _Claims, run_fn, commit, limit: int | None = None) -> list:
    """Simulate claimed runs in this process (at most ``limit``, without waiting for runs other
    processes hold; else until every run is stored); returns the results."""
    done: list = []
    while limit is None or len(done) < limit:
        batch = claims.take(2 if limit is None else min(2, limit - len(done)))
        if not batch:
            if limit is None and claims.wait_for_others():
                continue
            break
        for spec in batch:
            done.append(run_guarded(run_fn, spec))
            commit(done[-1])
    return done


def _choose_workers(sample: list, runs_left: int, cores: float) -> tuple[int, str]:
    """(processes, why) for the ``runs_left`` runs after ``sample`` (results simulated in this
    process) on ``cores`` free cores: the CPU per run is the sample's mean without each planner's first run here, whose
    excess over it is the cost of loading that planner's kernels (kept in ``_LOAD_CPU_S``)."""
    if not runs_left:
        return 1, f"1 (this process): {len(sample)} runs, no more than the {SAMPLE_RUNS} the count is chosen from"
    if not sample:
        return 1, f"1 (this process): the {runs_left} runs left are held by another process"
    firsts, rest = {}, []
    for result in sample:
        if result.planner in _LOAD_CPU_S or result.planner in firsts:
            rest.append(result.cpu_s)
        else:
            firsts[result.planner] = result.cpu_s
    run_cpu_s = sum(rest) / len(rest) if rest else sum(r.cpu_s for r in sample) / len(sample)
    for planner, cpu_s in firsts.items():
        _LOAD_CPU_S[planner] = max(0.0, cpu_s - run_cpu_s)
    start_cpu_s = WORKER_EXTRA_CPU_S + sum(_LOAD_CPU_S[p] for p in {r.planner for r in sample})
    k = paying_workers(runs_left, run_cpu_s, start_cpu_s, cores)
    estimate = (f"the {runs_left} runs left take ~{runs_left * run_cpu_s:.1f} CPU-s ({run_cpu_s:.3f} per run, "
                f"from {len(sample)} runs here), a worker ~{start_cpu_s:.1f} CPU-s to start, {cores:.1f} cores free")
    if k > 1:
        return k, f"{k} local processes: {estimate}; {k} save more wall time than they cost"
    return 1, f"1 (this process): {estimate}; workers would not pay"


def _compile_kernels(todo: list, run_fn, backend: str, n_workers: int, progress: bool) -> None:
    """Before local runs of :func:`simulate` start: the kernels they use compiled once, by up to as
    many processes as may run them (:mod:`simulation.kernels.warmup`), so that each worker loads
    them instead of compiling them all itself."""
    if todo and run_fn is simulate and not backend.startswith("dask"):
        from simulation.kernels.warmup import compile_for_specs
        compile_for_specs(todo, processes=min(n_workers, len(todo)), progress=progress)


class _Claims:
    """This process's share of a batch: claims pending runs in the store a few at a time, renews
    their lease from a heartbeat thread (its own SQLite connection), and watches the runs other
    live processes hold until they are stored (or their lease expires and they become ours)."""

    def __init__(self, store: ResultStore, todo: list, lease_s: float, retry_before: float | None):
        self.store, self.lease_s, self.retry_before = store, lease_s, retry_before
        self.pending = {s.key: s for s in todo}  # not yet stored (as far as we know)
        self.mine: set = set()
        self.by_others = 0
        self.owner = new_owner()
        self._stop = threading.Event()
        self._heartbeat: threading.Thread | None = None

    def take(self, n: int) -> list:
        """Up to ``n`` more specs claimed for this process (fewer or none when others hold the rest)."""
        free = [k for k in self.pending if k not in self.mine]
        if not free or n <= 0:
            return []
        keys = self.store.claim(free, self.owner, lease_s=self.lease_s, limit=n, retry_before=self.retry_before)
        self.mine.update(keys)
        if keys and self._heartbeat is None:
            self._heartbeat = threading.Thread(target=self._renew, name="claims-heartbeat", daemon=True)
            self._heartbeat.start()
        return [self.pending[k] for k in keys]

    def finish(self, key: str) -> RunSpec | None:
        self.mine.discard(key)
        return self.pending.pop(key, None)

    def wait_for_others(self) -> bool:
        """With nothing left to claim: True (after a short sleep) while other processes still hold
        runs of this batch, False once every run is stored. Runs they stored are dropped here."""
        others = [k for k in self.pending if k not in self.mine]
        if not others:
            return False
        done = self.store.finished(others, retry_before=self.retry_before)
        for key in done:
            self.pending.pop(key)
        self.by_others += len(done)
        if len(done) == len(others):
            return False
        time.sleep(min(1.0, self.lease_s / 4))
        return True

    def _renew(self) -> None:
        with ResultStore(self.store.path, check=False) as own:
            while not self._stop.wait(self.lease_s / 3):
                with contextlib.suppress(StoreError):  # a busy store: the next beat retries well within the lease
                    own.renew_claims(self.owner, self.lease_s)

    def close(self) -> None:
        self._stop.set()
        if self._heartbeat is not None:
            self._heartbeat.join()
            self.store.release_claims(self.owner)


def _run_pool(claims: _Claims, n_workers: int, run_fn, commit) -> None:
    """Local worker processes (:mod:`simulation.workers`), each kept busy with one run; claims
    are taken in batches (one store transaction per batch) and only as workers free up, so
    Ctrl-C stops promptly."""
    with WorkerPool(n_workers, run_fn) as pool:
        queued: list = []
        while True:
            if len(queued) < pool.idle():
                queued += claims.take(2 * n_workers - len(queued) - pool.busy())
            while queued and pool.idle():
                pool.submit(queued.pop(0))
            if not pool.busy():
                if claims.wait_for_others():
                    continue
                return
            for _spec, result in pool.results(timeout_s=claims.lease_s / 4):
                commit(result)


def _dask_client(scheduler):
    """A Dask client of ``scheduler`` (an address or a cluster object); an unreachable scheduler
    is a one-line SetupError after ``SCHEDULER_TIMEOUT_S``."""
    Client = require("distributed", "dask").Client
    address = getattr(scheduler, "scheduler_address", scheduler)
    try:
        return Client(address, timeout=SCHEDULER_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise SetupError(f"--scheduler {address}: no Dask scheduler answered within {SCHEDULER_TIMEOUT_S:g} s "
                         f"({type(exc).__name__}); start one (`dask scheduler`) or drop --scheduler") from None


def _run_dask(claims: _Claims, client, run_fn, commit) -> None:
    """Ship runs to a Dask cluster; results stream back to this (the writer) process.

    Claims everything free at once (the cluster schedules it), then waits for runs other
    processes hold. A task that kills its worker repeatedly (Dask's KilledWorker) is recorded as
    a failed run.
    """
    as_completed = require("distributed", "dask").as_completed

    while (todo := claims.take(len(claims.pending))) or claims.wait_for_others():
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
