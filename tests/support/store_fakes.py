"""An analytic stand-in for simulation.run.simulate and the small run batches the store, tabulation,
design-table and command-line tests share.

``fake_run``: for a fleet of n robots on a map of area A (m^2),

    T = A / (1000 n)                          time scale of the run (s)
    coverage(t) = min(t / T, 0.97)            so coverage 0.95 is reached at exactly 0.95 T
    robot i: duration D_i = (1 + 0.1 i) T,    energy E_i(t) = f P_i min(t, D_i) / 3600 Wh,
             P_i = p_idle_w + p_req_w, f = height_m / 400 (constant power: a two-knot curve)
    target j: exposure e_j(t) = 0.002 (j + 1) n t on the 1 s grid up to ceil(max D_i)

It fails with "RuntimeError: planner exploded" for planner "FAIL" and for seed $FAKE_FAIL_SEED.
"""
from __future__ import annotations

import math
import os
import sqlite3
import time
from pathlib import Path

import numpy as np

from simulation.errors import StoreError
from simulation.evaluator import Evaluation
from simulation.geometry import free_area_m2
from simulation.model import MapSpec
from simulation.run import RobotRun, RunResult, RunSpec
from simulation.store import ResultStore
from tests.support.fleets import robot

REPO = Path(__file__).resolve().parents[2]
COVERAGE_CAP = 0.97


def fake_time_scale_s(spec: RunSpec) -> float:
    return free_area_m2(spec.world) / (1000.0 * len(spec.robots))


def fake_power_w(spec: RunSpec, r) -> float:
    return (r.p_idle_w + r.p_req_w) * spec.world.height_m / 400.0


def fake_run(spec: RunSpec) -> RunResult:
    if spec.planner == "FAIL" or os.environ.get("FAKE_FAIL_SEED") == str(spec.seed):
        raise RuntimeError("planner exploded")
    n = len(spec.robots)
    T = fake_time_scale_s(spec)
    fractions = np.arange(1001) / 1000
    cov_times = np.where(fractions <= COVERAGE_CAP + 1e-12, fractions * T, math.inf)
    robots = []
    for i, r in enumerate(spec.robots):
        d = (1 + 0.1 * i) * T
        p_wh_per_s = fake_power_w(spec, r) / 3600.0
        robots.append(RobotRun(r.robot_type, r.variant, 10 + i, d, np.array([0.0, d]), np.array([0.0, p_wh_per_s * d])))
    horizon = max(rr.duration_s for rr in robots)
    t_grid = np.arange(math.ceil(horizon / spec.dt_s) + 1) * spec.dt_s
    rates = 0.002 * (np.arange(len(spec.world.targets_xy)) + 1) * n
    exposure = rates[:, None] * t_grid[None, :]
    ev = Evaluation(fractions, cov_times, COVERAGE_CAP, t_grid, exposure)
    return RunResult(key=spec.key, status="ok", planner=spec.planner, map_name=spec.world.name,
                     robots=tuple(robots), evaluation=ev,
                     runtimes_s={"planner": 0.01, "executor": 0.02, "evaluator": 0.03},
                     total_s=0.06, cpu_s=0.05, notes=f"fake {n}")


def interrupting_fake_run(spec: RunSpec) -> RunResult:
    if spec.seed == 3:
        raise KeyboardInterrupt
    return fake_run(spec)


def slow_fake_run(spec: RunSpec) -> RunResult:
    time.sleep(0.05)
    return fake_run(spec)


def comparable(result: RunResult):
    """Everything of a result except wall-clock run times (which differ between executions); the
    store keeps energy curves and coverage times as float32, so they compare after that rounding."""
    meta, arrays = result.to_record()
    meta = {k: v for k, v in meta.items() if k not in ("runtimes_s", "total_s", "cpu_s")}
    rounded = ("energy", "coverage_times_s")
    return meta, {k: (v.astype(np.float32) if k.startswith(rounded) else v).tolist() for k, v in arrays.items()}


def tiny_specs(n: int, planner: str = "AGD") -> list[RunSpec]:
    world = MapSpec("W", 100.0, 60.0, ((10.0, 10.0), (50.0, 30.0)))
    return [RunSpec.build(world, planner, [robot("ground")] * (1 + i % 3), seed=i) for i in range(n)]



def wait_for_committed(path: Path, n: int, timeout_s: float = 30.0) -> int:
    """Poll the store another process writes until it holds ``n`` runs (or time runs out)."""
    deadline, committed = time.time() + timeout_s, 0
    while time.time() < deadline and committed < n:
        time.sleep(0.05)
        if path.exists():
            try:
                with ResultStore(path) as peek:
                    committed = len(peek)
            except (sqlite3.OperationalError, StoreError):
                pass  # the schema is being created
    return committed
