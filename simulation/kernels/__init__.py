"""Compiled inner loops of the simulation (numba, ahead of use, cached on disk).

Why compiled: the stages these serve (planners, executor, coverage raster) are loops over a few
cells, edges or samples, repeated 10^4-10^6 times per run; as numpy array programs or Python loops
they pay for temporaries, index arrays and interpreter steps many times the work itself. Each
kernel does the same floating-point operations, in the same order, as its reference: the
readable statement of its algorithm (numpy array programs, Python loops, networkx) in
tests/references/, one module per kernel module, which every kernel test compares it with bit for
bit (documented per kernel); so runs are the reference's bits and their run keys stay valid.

Reproducibility rules kept by every kernel:

* ``fastmath`` is off: no reassociation, no fused multiply-add contraction (LLVM fuses only
  when asked), so every operation is the IEEE one the source names, on any x86-64 or ARM CPU.
* No ``parallel``: reductions run in source order, the same on every run.
* ``+ - * /``, ``sqrt`` (correctly rounded by IEEE 754), ``floor``/``ceil`` and comparisons are
  the same bits everywhere. Transcendental functions are the C library's scalar ones (glibc's
  ``sin``, ``cos``, ``atan2``, ``asin``, ``acos``, ``hypot``, ``log1p``, ``exp``, ``log``), never
  numpy's: on AVX-512 CPUs numpy computes float64 ``exp``, ``log``, ``log1p``, ``arctan2``,
  ``arccos`` and ``arcsin`` with its own SIMD code, whose last bit differs. Simulation code outside
  the kernels takes ``exp`` and ``log`` of arrays from :mod:`~simulation.kernels.numeric` for the
  same reason. Numba is kept from Intel's vector math library (``NUMBA_DISABLE_INTEL_SVML``), so
  a loop over ``math.exp`` stays a loop of C-library calls. The ergodic kernel's cosines are
  :func:`cos_sin`, a fixed polynomial, and ``python_hypot`` reproduces CPython's ``math.hypot``
  (whose last bit differs from libm's ``hypot`` in some cases) where the reference uses that.
  The C library itself picks FMA variants at run time: CPUs without FMA (before 2013) are the one
  x86-64 family whose bits can differ (tests/simulation/test_cpu_reproducibility.py).
* Matrix products (``@``, BLAS: fused multiply-adds on some CPUs) and numpy's pairwise sums are
  not reproduced: a kernel that needs one either decides only when the result is certain under
  any rounding and hands the rest to numpy (the executor's waypoint merge) or leaves it in numpy.
* Sorting stays in numpy (a stable sort's permutation is unique): a compiled sort costs seconds of
  compilation for each element type.

Modules, one per stage: :mod:`~simulation.kernels.raster` (the evaluator's first-visit sweep),
:mod:`~simulation.kernels.energy_curve` (energy-curve knots), :mod:`~simulation.kernels.reeds_shepp`
and :mod:`~simulation.kernels.executor` (the executor: words, sampling, waypoint merge, speed
profile), :mod:`~simulation.kernels.ergodic` (MRTA), :mod:`~simulation.kernels.darp` (DARP and its
spanning-tree coverage), :mod:`~simulation.kernels.partition`, :mod:`~simulation.kernels.agd`,
:mod:`~simulation.kernels.tour` and :mod:`~simulation.kernels.matching` (AGD: area partition, cell
layout, tour construction and improvement, Christofides' blossom matching as networkx computes
it), and :mod:`~simulation.kernels.numeric` (the shared same-bits arithmetic).

Numba compiles each kernel once per machine; ``cache=True`` writes the machine code under
``NUMBA_CACHE_DIR``, which defaults to the user's cache folder (:func:`default_cache_dir`): a read-only install
works, the cache persists across runs and a container can mount it; a set ``NUMBA_CACHE_DIR`` is
honoured. Later processes
load the compiled code (docs/performance.md has the costs). Before a batch of runs starts its
workers, :mod:`~simulation.kernels.warmup` compiles the kernels its planners use, once, in one
process. Compile time is kept down by giving each
kernel one signature (callers pass one dtype and layout; no constant arguments that numba would
specialise on) and by avoiding numba features that compile slowly (typed lists, array slice
assignment, its sorts). The kernel modules are imported only by
the functions that run a kernel, so commands that do not simulate never load numba.
"""
from __future__ import annotations

import os


def default_cache_dir() -> str:
    """Where compiled kernels are cached unless ``NUMBA_CACHE_DIR`` says otherwise:
    ``$XDG_CACHE_HOME/milpdesign/numba`` (``~/.cache/milpdesign/numba`` when unset; on Windows
    ``%LOCALAPPDATA%\\milpdesign\\numba``). Numba keeps one subfolder per source folder, so installs
    in different folders do not share entries."""
    base = os.environ.get("XDG_CACHE_HOME") or (os.environ.get("LOCALAPPDATA") if os.name == "nt" else None)
    return os.path.join(base or os.path.join(os.path.expanduser("~"), ".cache"), "milpdesign", "numba")


# Before numba is first imported (every kernel module imports this package first): no SVML, and
# the cache in the user's folder (numba reads both once, at its import).
os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")
os.environ.setdefault("NUMBA_CACHE_DIR", default_cache_dir())

# the options every kernel compiles with (see above)
JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
