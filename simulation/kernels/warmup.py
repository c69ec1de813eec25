"""Compile the kernels a batch of runs needs once per machine, before its worker processes start.

Numba compiles a kernel at its first call and caches the machine code (see
:mod:`simulation.kernels`). Worker processes started on an empty cache would each compile every
kernel they call, in parallel (twice the work on two workers), behind a progress bar that stays at
zero. :func:`compile_for_planners` instead, under a file lock beside the cache, has helper
processes compile the entry kernels of the given planners for the signatures runs call them with
(:data:`ENTRY_SIGNATURES`; the callees compile inside them), splitting them module by module so
that none is compiled twice, with a one-line message and a bar; the workers then load them from
the cache. Each compiled entry leaves a stamp file named after the kernel sources, numba, Python
and the CPU, so a later call costs a few ``stat`` calls and no numba import; a process waiting on
the lock finds the stamps when it gets it and compiles nothing.

A kernel called with other types than declared here still works: numba compiles that signature at
the call, in each process. A new entry kernel (one called from outside ``simulation/kernels``) gets
its line in :data:`ENTRY_SIGNATURES` and a place in its planner's tuple: tests/test_kernel_warmup.py
fails while runs of some planner call a kernel or signature not declared for it.
"""
from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

# What a run of every planner calls: the executor, its Reeds-Shepp sampling, the coverage raster,
# the energy curve and the same-bits exp/log.
COMMON = ("executor.waypoint_poses", "executor.merge_collinear", "executor.max_speed_sq",
          "executor.timed_trajectory", "reeds_shepp.sample_chain", "raster.fleet_first_visit",
          "energy_curve.dyadic_knots", "numeric.exp", "numeric.log")
TOUR = ("tour.spanning_tree", "tour.nearest_neighbour_path", "tour.local_search", "tour.kick_search",
        "matching.unique_min_matching", "matching.max_weight_matching")
STC = ("darp.kruskal_tree", "darp.stc_tree_candidates", "darp.stc_moves", "darp.stc_walk",
       "darp.nearest_subcell", "darp.turn_mask")
# planner -> the entry kernels its plans call besides COMMON (simulation.planners.PLANNER_MODULES)
PLANNER_KERNELS = {
    "AGD": ("agd.channel_extents", "partition.best_cut", *TOUR),
    "AGD-W": ("partition.best_cut",),
    "DARP": ("darp.darp_iterate", "darp.cell_components", *STC),
    "DARP-W": ("darp.darp_iterate",),
    "MRTA": ("ergodic.mean_cosines", "ergodic.smc_steps", "numeric.cos_sin"),
}
# kernel -> its argument types as runs pass them. Scalars F (float64), I (int64), B (boolean);
# C-contiguous arrays F1-F3, I1-I2, B1-B2, I8_1 (int8) of 1-3 dimensions; IA an int64 vector of
# any layout; RNG a numpy Generator.
ENTRY_SIGNATURES = {
    "executor.waypoint_poses": "F2 B",
    "executor.merge_collinear": "F2 B1 F I1 I I I I",
    "executor.max_speed_sq": "F1 F1 B1 F F F F",
    "executor.timed_trajectory": "F1 F1 F1 F1 F1 F1 I8_1 B1 F1 F F F F F F F",
    "reeds_shepp.sample_chain": "F2 F F",
    "raster.fleet_first_visit": "F1 F1 F1 I1 F1 F F I I F F",
    "energy_curve.dyadic_knots": "F1 F1 F1",
    "numeric.exp": "F1",
    "numeric.log": "F1",
    "numeric.cos_sin": "F",
    "agd.channel_extents": "F1 F1 F1",
    "partition.best_cut": "F1 F1 F1 F1 F F F1 F1",
    "tour.spanning_tree": "I1 I1 I1 I",
    "tour.nearest_neighbour_path": "F1 F1 F F",
    "tour.local_search": "I1 F1 F1 I2 I1 IA B F",
    "tour.kick_search": "I1 I2 I F1 F1 I2 I1 F",
    "matching.unique_min_matching": "F2 F",
    "matching.max_weight_matching": "F2",
    "darp.darp_iterate": "F2 B2 I1 B1 B2 B2 F1 I B F1 I I F F F F RNG",
    "darp.cell_components": "I2",
    "darp.kruskal_tree": "I I1 I1 F1 I1",
    "darp.stc_tree_candidates": "I2",
    "darp.stc_moves": "I2 I2",
    "darp.stc_walk": "I2 I2 I",
    "darp.nearest_subcell": "I2 F F F F",
    "darp.turn_mask": "I2",
    "ergodic.mean_cosines": "F2 F1 I I",
    "ergodic.smc_steps": "F3 F2 F2 F2 F2 F2 F2 F1 F1 F I I F B2 B2 I F F1 F1 F1 F2",
}
KERNELS_DIR = Path(__file__).resolve().parent
HELPER_POLL_S = 0.2  # how often the bar counts the helpers' stamps
log = logging.getLogger(__name__)


def kernels_for(planners: Iterable[str]) -> list[str]:
    """The entry kernels runs of ``planners`` call, COMMON first, each once (unknown planners add
    nothing beyond COMMON)."""
    names = dict.fromkeys(COMMON)
    for planner in sorted(set(planners)):
        names.update(dict.fromkeys(PLANNER_KERNELS.get(planner, ())))
    return list(names)


def cache_dir() -> Path:
    """The folder numba caches the kernels in (``NUMBA_CACHE_DIR``, defaulted by the package)."""
    import simulation.kernels  # noqa: F401  (sets the default)
    return Path(os.environ["NUMBA_CACHE_DIR"])


def _machine_tag() -> str:
    """What numba's cached code depends on besides the sources: numba, Python, the CPU (and the
    settings that choose another target for it)."""
    import importlib.util

    spec = importlib.util.find_spec("numba")  # its folder and age, without importing it
    numba_id = f"{spec.origin}:{os.stat(spec.origin).st_mtime_ns}" if spec and spec.origin else "?"
    cpu = platform.machine()
    with contextlib.suppress(OSError), open("/proc/cpuinfo", encoding="utf-8", errors="replace") as info:
        cpu += "".join(line for line in info if line.startswith(("model name", "flags")))[:4096]
    target = [os.environ.get(v, "") for v in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "NUMBA_OPT")]
    return f"{numba_id} {sys.version} {sys.platform} {cpu} {target}"


def _stamp_dir() -> Path:
    """A folder of stamps named after the kernel sources (path, size, mtime) and :func:`_machine_tag`:
    any edit of a kernel module, another numba or another CPU gives another folder."""
    digest = hashlib.sha256(_machine_tag().encode())
    for source in sorted(KERNELS_DIR.glob("*.py")):
        st = source.stat()
        digest.update(f"{source}:{st.st_size}:{st.st_mtime_ns}".encode())
    return cache_dir() / "milpdesign-compiled" / digest.hexdigest()[:24]


def missing(planners: Iterable[str]) -> list[str]:
    """The entry kernels of ``planners`` not yet compiled into the cache (stamps only: no numba)."""
    stamps = _stamp_dir()
    return [name for name in kernels_for(planners) if not (stamps / name).exists()]


def _argument_types():
    """The type names of :data:`ENTRY_SIGNATURES` as numba types (imports numba)."""
    import numba
    import numpy as np
    from numba import types

    f, i, b = types.float64, types.int64, types.boolean
    return {"F": f, "I": i, "B": b, "F1": f[::1], "F2": f[:, ::1], "F3": f[:, :, ::1], "I1": i[::1],
            "I2": i[:, ::1], "IA": i[:], "B1": b[::1], "B2": b[:, ::1], "I8_1": types.int8[::1],
            "RNG": numba.typeof(np.random.default_rng(0))}


@contextlib.contextmanager
def _machine_lock(folder: Path):
    """An exclusive lock on ``folder``/lock held across processes (fcntl; none where it is absent)."""
    try:
        import fcntl
    except ImportError:  # Windows: two first runs may compile side by side, as without this module
        yield
        return
    with open(folder / "lock", "a+b") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _compile_unclaimed(names: Iterable[str], stamps: Path) -> None:
    """Compile and stamp the kernels of ``names`` module by module, each module that no process of
    this warm-up has claimed yet (a claim is a file created exclusively), so that processes sharing
    the list split it. Whole modules, because a module's kernels share callees (and some compile
    theirs at import): two processes compiling one module at once would compile those twice."""
    import importlib

    arg_types = _argument_types()
    by_module: dict[str, list[str]] = {}
    for name in names:
        by_module.setdefault(name.split(".")[0], []).append(name)
    for module_name, module_kernels in by_module.items():
        try:
            os.close(os.open(stamps / f"{module_name}.claim", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            continue
        module = importlib.import_module(f"simulation.kernels.{module_name}")
        for name in module_kernels:
            kernel = getattr(module, name.split(".")[1])
            args = tuple(arg_types[t] for t in ENTRY_SIGNATURES[name].split())
            if args not in kernel.overloads:  # kernels with a signature in their decorator compile at import
                kernel.compile(args)
            (stamps / name).touch()


def _start_helper(names: list[str], stderr) -> subprocess.Popen:
    """A process compiling its share of ``names`` (``python -m simulation.kernels.warmup --share``)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(  # this very package first, as the workers do
        [str(KERNELS_DIR.parents[1]), *filter(None, [os.environ.get("PYTHONPATH")])]))
    return subprocess.Popen([sys.executable, "-m", "simulation.kernels.warmup", "--share", *names], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=stderr)


def compile_for_planners(planners: Iterable[str], processes: int = 1, progress: bool = True) -> int:
    """Compile into the cache the entry kernels of ``planners`` that are not there yet, in
    ``processes`` helper processes that split them module by module (this process never imports
    numba: it waits, drawing the bar from the stamps); returns how many kernels were missing (0
    when all were cached, also when another process compiled them while this one waited on the
    lock). ``progress``: a one-line message and a tqdm bar on stderr. A cache folder that cannot
    be written to is left to numba (each process then compiles for itself, as numba does without
    a cache); so are the kernels of a helper that fails (its last line is logged as a warning)."""
    planners = set(planners)
    if not missing(planners):
        return 0
    stamps = _stamp_dir()
    try:
        stamps.mkdir(parents=True, exist_ok=True)
    except OSError:
        return 0
    with _machine_lock(stamps):
        todo = missing(planners)  # another process may have compiled them while we waited
        if not todo:
            return 0
        from simulation.progress import progress_bar

        _drop_claims(stamps)  # claims of a warm-up that was killed: nobody else compiles under the lock
        if progress:
            print(f"compiling the {len(todo)} simulation kernels these planners use, once for this machine "
                  f"(cached in {cache_dir()})...", file=sys.stderr, flush=True)
        n_modules = len({name.split(".")[0] for name in todo})
        with contextlib.ExitStack() as stack:
            errors = [stack.enter_context(tempfile.TemporaryFile()) for _ in range(max(1, min(processes, n_modules)))]
            helpers = [_start_helper(todo, error) for error in errors]
            bar = stack.enter_context(progress_bar(total=len(todo), unit="kernel", desc="compiling",
                                                   disable=not progress))
            try:
                while any(helper.poll() is None for helper in helpers):
                    time.sleep(HELPER_POLL_S)
                    if (done := len(todo) - len(missing(planners))) != bar.n:
                        bar.update(done - bar.n)
            finally:
                for helper in helpers:
                    if helper.poll() is None:
                        helper.kill()
                    helper.wait()
                _drop_claims(stamps)
            bar.update(len(todo) - len(missing(planners)) - bar.n)
            for helper, error in zip(helpers, errors):
                if helper.returncode != 0:
                    error.seek(0)
                    words = error.read().decode("utf-8", "replace").strip().splitlines()
                    log.warning("a kernel-compiling process failed (%s); its kernels compile at their first call",
                                words[-1] if words else f"exit {helper.returncode}")
        return len(todo)


def _drop_claims(stamps: Path) -> None:
    for claim in stamps.glob("*.claim"):
        claim.unlink(missing_ok=True)


def compile_for_specs(specs: Iterable, processes: int = 1, progress: bool = True) -> int:
    """:func:`compile_for_planners` for the planners of run ``specs`` (``RunSpec.planner``)."""
    return compile_for_planners({spec.planner for spec in specs}, processes=processes, progress=progress)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--share"]:  # a helper of compile_for_planners (which holds the lock)
        _compile_unclaimed(sys.argv[2:], _stamp_dir())
    else:  # python -m simulation.kernels.warmup [PLANNER ...]: e.g. while building an image
        logging.basicConfig(format="%(message)s")
        compile_for_planners(sys.argv[1:] or PLANNER_KERNELS, processes=os.cpu_count() or 1)
