"""Compiled inner loops of the simulation (numba, ahead of use, cached on disk).

Why compiled: the stages these serve (the coverage raster's first-visit times, the ergodic
planner's steps) are loops over a few cells or basis functions per sample, repeated 10^4-10^5
times per run; as numpy array programs they pay for temporaries and index arrays many times the
work itself. Each kernel here does the same floating-point operations as the array program it
replaces (documented per kernel), in a fixed order, so its results do not depend on the CPU.

Reproducibility rules kept by every kernel:

* ``fastmath`` is off: no reassociation, no fused multiply-add contraction (LLVM fuses only
  when asked), so every operation is the IEEE one the source names, on any x86-64 or ARM CPU.
* No ``parallel``: reductions run in source order, the same on every run.
* No libm transcendental call (``exp``, ``sin``, ``cos``, ...) whose last bit depends on the CPU's
  instruction set (glibc and numpy pick SIMD/FMA variants at run time): only ``+ - * /``,
  ``sqrt`` (correctly rounded by IEEE 754), ``floor``/``ceil``, comparisons; the ergodic kernel
  evaluates its cosines with :func:`cos_sin`, a fixed polynomial.

One module per stage: :mod:`~simulation.kernels.raster` (the evaluator's first-visit sweep),
:mod:`~simulation.kernels.ergodic` (MRTA), :mod:`~simulation.kernels.darp`, :mod:`~simulation.kernels.tour`
(AGD's tour improvement) and :mod:`~simulation.kernels.numeric` (the shared same-bits arithmetic).
Numba compiles each kernel once per machine (``cache=True`` writes the machine code beside its
file, or under ``NUMBA_CACHE_DIR`` when that folder is read-only) and the kernel modules are
imported only by the functions that run a kernel, so commands that do not simulate never load numba.
"""
from __future__ import annotations

JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}  # the options every kernel compiles with (see above)
