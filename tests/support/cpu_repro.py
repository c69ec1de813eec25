"""Digests of whole runs of every planner on small maps, for the cross-CPU reproducibility test.

Run as a script (``python tests/support/cpu_repro.py``) it prints one JSON object ``{"PLANNER map": sha256}``:
the SHA-256 of each run's stored record (waypoint counts, durations, energy curves, coverage
curve, exposure; the wall-clock stage times left out), bit for bit. tests/simulation/test_cpu_reproducibility.py
runs it in subprocesses with numpy's SIMD levels or OpenBLAS's core type forced and compares.
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from simulation.model import MapSpec
from simulation.planners import PLANNER_MODULES, coverage_target
from simulation.run import RunSpec, simulate
from tests.support.fleets import robot

# A small rectangle and a small holed L-shaped polygon (depot in a corner), with one target each.
MAPS = (
    MapSpec("rect", 160.0, 120.0, ((80.0, 60.0),)),
    MapSpec("holed", 160.0, 140.0, ((40.0, 100.0),), ((0, 0), (160, 0), (160, 80), (80, 80), (80, 140), (0, 140)),
            (((100, 20), (130, 20), (130, 50), (100, 50)),), starts_xy=((5.0, 5.0),)),
)
FLEET = (robot("aerial_m", "V1"), robot("ground", "V2"))


def digests() -> dict[str, str]:
    """{"PLANNER map": SHA-256 of the run's record} for every planner on every map of MAPS."""
    out = {}
    for planner in PLANNER_MODULES:
        for world in MAPS:
            spec = RunSpec.build(world, planner, FLEET, seed=3, coverage_target=coverage_target(planner, 0.9))
            result = simulate(spec)
            meta, arrays = result.to_record()
            meta = {k: v for k, v in meta.items() if k not in ("runtimes_s", "total_s", "cpu_s")}
            h = hashlib.sha256(json.dumps(meta, sort_keys=True).encode())
            for name in sorted(arrays):
                h.update(name.encode() + arrays[name].tobytes())
            out[f"{planner} {world.name}"] = h.hexdigest()
    return out


if __name__ == "__main__":
    print(json.dumps(digests()))
