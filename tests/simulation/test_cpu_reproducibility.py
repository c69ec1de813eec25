"""Runs are the same bits on every CPU: every planner, on a rectangle and on a holed polygon, gives
bit-identical run records with each of numpy's SIMD dispatch levels this CPU offers disabled
(``NPY_DISABLE_CPU_FEATURES``: AVX-512 and AVX2 where present, the levels where numpy's own float64
``exp``, ``log`` and ``arctan2`` differ from the C library's), with OpenBLAS forced to older core
types (``OPENBLAS_CORETYPE``), with the C library's AVX-512 variants disabled (``GLIBC_TUNABLES``)
and with numba compiling for a generic x86-64 (``NUMBA_CPU_NAME``), as on another machine. The
test ids name the levels covered.

Not covered, because it cannot agree: a CPU without FMA (x86-64 before 2013), where the C
library's ``exp``, ``sin``, ``atan2`` and kin take their non-FMA variants, whose last bit differs
in about one call in 1,500 (``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA`` shows it).

Each environment runs tests/support/cpu_repro.py in a fresh subprocess.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from simulation.planners import PLANNER_MODULES
from tests.support.cpu_repro import MAPS

ROOT = Path(__file__).resolve().parents[2]


def _simd_levels() -> list[str]:
    """numpy's dispatch targets this CPU has (beyond the build's baseline, which cannot be disabled)."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    return [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]


ENVIRONMENTS = ([{"NPY_DISABLE_CPU_FEATURES": level} for level in _simd_levels()]
                + [{"OPENBLAS_CORETYPE": core} for core in ("Sandybridge", "Prescott")]
                + [{"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX512F"}]
                + [{"NUMBA_CPU_NAME": "generic"}])


def _digests(extra_env: dict) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE", "GLIBC_TUNABLES")}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in sys.path if p])
    env.update(extra_env)
    out = subprocess.run([sys.executable, str(ROOT / "tests" / "support" / "cpu_repro.py")], env=env,
                         capture_output=True, text=True, timeout=300, check=True)
    return json.loads(out.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def reference() -> dict:
    return _digests({})


@pytest.mark.parametrize("extra_env", ENVIRONMENTS, ids=lambda e: ",".join(f"{k}={v}" for k, v in e.items()))
def test_every_planner_gives_the_same_bits_under(extra_env, reference):
    assert set(reference) == {f"{p} {m.name}" for p in PLANNER_MODULES for m in MAPS}
    digests = _digests(extra_env)
    differing = sorted(run for run in reference if digests[run] != reference[run])
    assert not differing, f"runs whose records differ under {extra_env}: {differing}"


def test_the_kernels_call_no_vector_math_library():
    """With Intel's SVML installed numba would vectorise ``math.exp`` and kin into SVML calls,
    whose bits are not the C library's."""
    import numba
    assert not numba.config.USING_SVML


# numpy float64 ufuncs that numpy computes with its own SIMD code on AVX-512 CPUs (checked with
# NPY_DISABLE_CPU_FEATURES on numpy 2.4: their last bit then differs from the C library's), and
# fractional powers (np.power). The simulation takes these from simulation.kernels.numeric or math.
_SIMD_DEPENDENT = re.compile(r"\bnp\.(exp|exp2|expm1|log|log2|log10|log1p|arctan2|arctan|arcsin|arccos|tan|sinh|cosh|"
                             r"tanh|arcsinh|arccosh|arctanh|power|float_power|cbrt|angle)\(|\*\*\s*\(?-?\d*\.\d")


def test_the_simulation_calls_no_cpu_dependent_numpy_function():
    hits = [f"{path.relative_to(ROOT)}:{n}: {line.strip()}"
            for path in sorted((ROOT / "simulation").rglob("*.py"))
            for n, line in enumerate(path.read_text().splitlines(), start=1)
            if _SIMD_DEPENDENT.search(line.split("#")[0])]
    assert not hits, "numpy calls whose bits depend on the CPU's SIMD level:\n" + "\n".join(hits)
