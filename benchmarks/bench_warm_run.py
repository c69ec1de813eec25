"""Wall and CPU seconds of a warm ``milpdesign run`` (every run already in the results store),
side by side with a baseline checkout.

    python benchmarks/bench_warm_run.py --baseline ../main [--study cs1] [--runs 10] [--cache DIR]

Each side runs ``python -m milpdesign run STUDY -q`` in a fresh interpreter with its checkout first
on ``PYTHONPATH``, on the same results store (default: the one the command line would use), with
its own reports folder; one run per side first (it may draw figures and solve what its code has
not remembered yet), then the two take turns. Bytecode is written, as on a user's machine.
Printed per side: median, fastest and slowest wall seconds and median CPU seconds; ratio =
baseline / this.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def timed_run(checkout: Path, study: str, cache: Path, reports: Path) -> tuple[float, float]:
    """(wall s, CPU s of the child) of one ``milpdesign run``; a failure stops the benchmark."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = str(checkout)
    start = time.perf_counter()
    child = subprocess.Popen([sys.executable, "-m", "milpdesign", "run", study, "-q", "--cache", str(cache),
                              "--reports", str(reports)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             cwd=reports.parent)  # not a checkout: `-m` puts the working folder first on sys.path
    _, status, usage = os.wait4(child.pid, 0)
    wall_s = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{checkout}: milpdesign run {study} failed: {child.stderr.read().decode().strip()[-500:]}")
    child.stderr.close()
    return wall_s, usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, type=Path, help="checkout whose code is the baseline")
    parser.add_argument("--study", default="cs1", help="a simulated study (default cs1)")
    parser.add_argument("--runs", type=int, default=10, help="timed runs per side")
    parser.add_argument("--cache", type=Path, help="results store folder (default: the command line's)")
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    from milpdesign.tables.store_access import cache_path

    cache = cache_path(args.cache).resolve()
    sides = {"baseline": args.baseline.resolve(), "this": ROOT}
    times = {name: [] for name in sides}
    with tempfile.TemporaryDirectory() as tmp:
        for name, checkout in sides.items():
            timed_run(checkout, args.study, cache, Path(tmp) / name)
        for _ in range(args.runs):
            for name, checkout in sides.items():
                times[name].append(timed_run(checkout, args.study, cache, Path(tmp) / name))
    print(f"warm `milpdesign run {args.study}`, {args.runs} runs per side, store {cache}")
    print(f"{'side':10s} {'wall median':>12s} {'fastest':>8s} {'slowest':>8s} {'CPU median':>11s}")
    medians = {}
    for name, runs in times.items():
        walls, cpus = [w for w, _ in runs], [c for _, c in runs]
        medians[name] = statistics.median(walls), statistics.median(cpus)
        print(f"{name:10s} {medians[name][0]:11.2f}s {min(walls):7.2f}s {max(walls):7.2f}s {medians[name][1]:10.2f}s")
    base, this = medians["baseline"], medians["this"]
    print(f"ratio baseline / this: wall {base[0] / this[0]:.2f}x, CPU {base[1] / this[1]:.2f}x")


if __name__ == "__main__":
    main()
