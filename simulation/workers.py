"""Local worker processes for :func:`simulation.tabulation.tabulate` that work from any caller.

multiprocessing's "spawn" and "forkserver" start methods re-import the caller's ``__main__`` in
every worker, so a plain script without an ``if __name__ == "__main__":`` guard (or a script read
from standard input) starts the tabulation again inside each worker and fails. "fork" would copy
a process that may hold threads and SQLite connections. These workers are instead fresh
interpreters running ``python -m simulation.workers``: they import only the library and the
module that defines the run function, never the caller's ``__main__``.

Protocol: length-prefixed pickles over the worker's stdin/stdout. The first frame is the caller's
``sys.path`` (so a run function defined in the caller's own modules is found); then each request
is ``(run_fn, spec)`` and each answer the :class:`~simulation.run.RunResult` of
:func:`~simulation.tabulation.run_guarded`. A worker ends when its stdin closes, when its parent
dies (``PR_SET_PDEATHSIG`` on Linux, a polling thread elsewhere) or when it is killed; it ignores
SIGINT so that Ctrl-C is handled once, by the caller. A worker that dies mid-run is reported with
its exit status and the last lines it wrote to stderr.
"""
from __future__ import annotations

import contextlib
import math
import os
import pickle
import selectors
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

from simulation.errors import SetupError
from simulation.run import RunResult, RunSpec, error_line, failed_result

PARENT_POLL_S = 1.0  # workers check this often that their parent is alive
# CPU a worker costs beyond the kernel loading the caller measures: its interpreter and imports, what
# its first runs warm up besides the kernels, the pickles it exchanges (calibrated: docs/performance.md)
WORKER_EXTRA_CPU_S = 1.4
_HEADER = struct.Struct("!Q")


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


def paying_workers(runs_left: int, run_cpu_s: float, start_cpu_s: float, cores: float) -> int:
    """How many worker processes finish ``runs_left`` runs of ``run_cpu_s`` CPU seconds each
    soonest on ``cores`` free cores (the caller's own and the idle ones, possibly fractional), each
    worker costing ``start_cpu_s`` CPU seconds before its first run; 1 means none (the runs stay in
    the calling process). k workers are chosen only when they pay: the wall time they save,
    ``W - (start_cpu_s + W / min(k, cores))`` with ``W = runs_left * run_cpu_s``, is at least the
    CPU they add, ``k * start_cpu_s`` (a shared machine's cores are not spent for nothing). O(cores)."""
    work_s = runs_left * run_cpu_s
    best, best_wall_s = 1, work_s
    for k in range(2, min(math.ceil(cores), runs_left) + 1):
        wall_s = start_cpu_s + work_s / min(k, cores)
        if work_s - wall_s >= k * start_cpu_s and wall_s < best_wall_s:
            best, best_wall_s = k, wall_s
    return best


def idle_cpu_s() -> float | None:
    """Seconds the machine's cores have been idle in all since boot (``/proc/stat``: idle and
    iowait), None where the system does not say. The difference over an interval, divided by its
    length, is how many cores stood idle meanwhile."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return (int(fields[4]) + int(fields[5])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


class WorkerDied(SetupError):
    """A worker process ended while running a spec (killed, out of memory, crashed); one line with
    its exit status, which the CLI prints as an error (the finished runs are stored: a re-run resumes)."""


def _write_frame(stream, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def _read_exactly(stream, n: int) -> bytes | None:
    chunks, missing = [], n
    while missing:
        chunk = stream.read(missing)
        if not chunk:
            return None
        chunks.append(chunk)
        missing -= len(chunk)
    return b"".join(chunks)


def _read_frame(stream):
    header = _read_exactly(stream, _HEADER.size)
    if header is None:
        raise EOFError
    data = _read_exactly(stream, _HEADER.unpack(header)[0])
    if data is None:
        raise EOFError
    return pickle.loads(data)


class _Worker:
    """One worker process and the spec it is running (None when idle)."""

    def __init__(self):
        self.stderr = tempfile.TemporaryFile()  # noqa: SIM115 (kept open for the worker's life, closed in close())
        # the folder holding this very package first, however the caller found it (sys.path edits too)
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [str(Path(__file__).resolve().parents[1]), *filter(None, [os.environ.get("PYTHONPATH")])]))
        self.proc = subprocess.Popen([sys.executable, "-m", "simulation.workers", str(os.getpid())],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.stderr,
                                     env=env, close_fds=True)
        self.spec = None
        _write_frame(self.proc.stdin, list(sys.path))

    def send(self, run_fn, spec) -> None:
        self.spec = spec
        with contextlib.suppress(BrokenPipeError, OSError):  # it died; the read that follows reports why
            _write_frame(self.proc.stdin, (run_fn, spec))

    def receive(self):
        try:
            result = _read_frame(self.proc.stdout)
        except (EOFError, OSError, pickle.UnpicklingError):
            raise WorkerDied(self.death_cause()) from None
        self.spec = None
        return result

    def death_cause(self) -> str:
        code = self.proc.wait(timeout=10)
        status = f"killed by {signal.Signals(-code).name}" if code < 0 else f"exit code {code}"
        self.stderr.seek(0)
        tail = [line for line in self.stderr.read().decode("utf-8", "replace").splitlines() if line.strip()]
        return status + (f"; its last words: {tail[-1].strip()}" if tail else "")

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.proc.stdin.close()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.proc.stdout.close()
        self.stderr.close()


class WorkerPool:
    """``n`` worker processes running ``run_fn(spec)`` one spec at a time each.

    ``submit`` hands a spec to an idle worker; ``results(timeout_s)`` yields ``(spec, result)``
    for the runs that finished within the timeout. Use as a context manager: leaving it stops
    every worker (stdin closed, then killed if it does not end).
    """

    def __init__(self, n_workers: int, run_fn):
        if getattr(run_fn, "__module__", None) == "__main__":
            raise ValueError(f"run function {run_fn.__name__!r} is defined in __main__; worker processes "
                             "never import the caller's script: define it in an importable module")
        self.run_fn = run_fn
        self.workers = []
        self.selector = selectors.DefaultSelector()
        try:
            for _ in range(n_workers):
                worker = _Worker()
                self.workers.append(worker)
                self.selector.register(worker.proc.stdout, selectors.EVENT_READ, worker)
        except BaseException:
            self.close()
            raise

    def idle(self) -> int:
        return sum(w.spec is None for w in self.workers)

    def busy(self) -> int:
        return len(self.workers) - self.idle()

    def submit(self, spec) -> None:
        worker = next(w for w in self.workers if w.spec is None)
        worker.send(self.run_fn, spec)

    def results(self, timeout_s: float):
        """(spec, result) of each run finished within ``timeout_s``; WorkerDied when a worker died."""
        for key, _ in self.selector.select(timeout_s):
            worker = key.data
            spec = worker.spec
            try:
                result = worker.receive()
            except WorkerDied as exc:
                raise WorkerDied(f"a worker process died while running {spec.key[:12]} ({exc}); the runs finished "
                                 "before it are stored: re-run the command to resume") from None
            yield spec, result

    def close(self) -> None:
        self.selector.close()
        for worker in self.workers:
            worker.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _end_with_parent(parent_pid: int) -> None:
    """End this worker with its parent, even when the parent is SIGKILLed."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def _serve(parent_pid: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the caller's to handle
    _end_with_parent(parent_pid)
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr  # a run that prints must not corrupt the result stream
    sys.path[:] = _read_frame(stdin)
    while True:
        try:
            run_fn, spec = _read_frame(stdin)
        except EOFError:
            return
        _write_frame(stdout, run_guarded(run_fn, spec))


if __name__ == "__main__":
    _serve(int(sys.argv[1]))
