"""Store benchmark: design-table build time from the lean summaries against decoding every run in
full (the pre-summary path), side by side on one warm store, and the store's bytes per run.

The full path is the same ``build_design_table`` given an object that only offers ``get_many``
(every energy curve decoded); both tables must be equal (energies to float32 rounding, or to
``COVERAGE_ONLY_ENERGY_RTOL`` on maps without targets, whose curves the store keeps coarser). Needs a
store holding the study's runs (``milpdesign simulate cs1 --cache DIR``); it is opened read-only.

    PYTHONPATH=. python benchmarks/bench_store.py --cache .cache/milpdesign            # ~10 s
    PYTHONPATH=. python benchmarks/bench_store.py --cache DIR --study cs4 --repeat 3
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from functools import partial
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np

from simulation.store import COVERAGE_ONLY_ENERGY_RTOL, ResultStore

from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from milpdesign.tables.design_table import build_design_table


class FullDecode:
    """A store view without lean summaries: the design table decodes every run in full."""

    def __init__(self, store: ResultStore):
        self.path, self.get_many = store.path, store.get_many


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, value = float("inf"), None
    for _ in range(repeat):
        tic = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - tic)
    return best, value


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cache", required=True, help="store folder holding the study's runs")
    p.add_argument("--study", default="cs1")
    p.add_argument("--repeat", type=int, default=3, help="timed repetitions (best is printed)")
    args = p.parse_args()
    study, catalog = load_study(args.study), load_catalog()
    with ResultStore.open(args.cache, readonly=True) as store:
        n_runs = len(store)
        size = sum(os.path.getsize(f) for f in Path(args.cache).glob("results.sqlite*"))
        print(f"store {store.path}: {n_runs} runs, {size / 1e6:.1f} MB, {size / max(n_runs, 1) / 1e3:.1f} KB per run")
        print(f"{'task':40s} {'rows':>5s} {'full s':>8s} {'lean s':>8s} {'ratio':>6s}  equal")
        for task in study.tasks:
            full_s, full = best_of(partial(build_design_table, study, task, catalog, FullDecode(store)), args.repeat)
            lean_s, lean = best_of(partial(build_design_table, study, task, catalog, store), args.repeat)
            energy = [c for c in lean.columns if c.startswith("energy_wh_")]
            # curves of maps without targets are kept to COVERAGE_ONLY_ENERGY_RTOL (simulation.store)
            coarse = any(not study.maps[r.map].targets_xy for r in task.requirements)
            rtol = COVERAGE_ONLY_ENERGY_RTOL + 1e-6 if coarse else 2 ** -22
            same = (lean.drop(columns=energy).equals(full.drop(columns=energy))
                    and np.allclose(lean[energy], full[energy], rtol=rtol, atol=0, equal_nan=True))
            print(f"{task.name[:40]:40s} {len(lean):5d} {full_s:8.3f} {lean_s:8.3f} {full_s / lean_s:6.1f}  {same}")


if __name__ == "__main__":
    main()
