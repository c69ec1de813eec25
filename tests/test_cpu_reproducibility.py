"""Runs are the same bits on every CPU: every planner, on a rectangle and on a holed polygon, gives
bit-identical run records with numpy's SIMD dispatch levels disabled one by one
(``NPY_DISABLE_CPU_FEATURES``; on main, MRTA's BLAS-dispatched sums already differed), with OpenBLAS forced to older core types (``OPENBLAS_CORETYPE``)
and with numba compiling for a generic x86-64 (``NUMBA_CPU_NAME``), as on another machine.

Each environment runs tests/cpu_repro.py in a fresh subprocess (about 3 s each).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from simulation.planners import PLANNER_MODULES
from tests.cpu_repro import MAPS

ROOT = Path(__file__).resolve().parent.parent


def _simd_levels() -> list[str]:
    """numpy's dispatch targets this CPU has (beyond the build's baseline, which cannot be disabled)."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    return [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]


ENVIRONMENTS = ([{"NPY_DISABLE_CPU_FEATURES": level} for level in _simd_levels()]
                + [{"OPENBLAS_CORETYPE": core} for core in ("Sandybridge", "Prescott")]
                + [{"NUMBA_CPU_NAME": "generic"}])


def _digests(extra_env: dict) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE")}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in sys.path if p])
    env.update(extra_env)
    out = subprocess.run([sys.executable, str(ROOT / "tests" / "cpu_repro.py")], env=env, capture_output=True,
                         text=True, timeout=300, check=True)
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
