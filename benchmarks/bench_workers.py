"""Wall and CPU seconds of ``milpdesign simulate`` from an empty results store: the default worker
count against ``--workers 1`` (and, with ``--baseline``, a baseline checkout's default), per study.

    python benchmarks/bench_workers.py [--study quick --study cs1-372 --study cs1] [--repeat 1]
                                       [--baseline ../main]

``cs1-372`` is Case Study I with at most two robots of a type and six in all (372 runs). Each side
runs in a fresh interpreter with its checkout first on ``PYTHONPATH``, into a fresh store folder;
the sides take turns. CPU seconds are the command's and its worker processes' (``wait4``). The
compiled kernels must already be in numba's cache (run any simulation once first): this measures
the fixed cost of loading them, not of compiling them. Printed per study and side: median wall and
CPU seconds over the repeats, the ratio to ``--workers 1`` (above 1: slower) and the summary's
``workers:`` line.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DERIVED = {"cs1-372": ("cs1", "max_per_type = { aerial_m = 2, aerial_l = 2, ground = 2 }\nmax_total = 6\n")}


def study_file(name: str, folder: Path) -> str:
    """A bundled study's name, or the path of a derived study's TOML written into ``folder``."""
    if name not in DERIVED:
        return name
    base, fleet = DERIVED[name]
    text = (ROOT / "data" / "studies" / f"{base}.toml").read_text()
    start = text.index("max_per_type")
    end = text.index("\n", text.index("max_total", start)) + 1
    path = folder / f"{name}.toml"
    path.write_text(text[:start].replace(f'name = "{base}"', f'name = "{name}"', 1) + fleet + text[end:])
    return str(path)


def timed_simulate(checkout: Path, study: str, cache: Path, workers: list[str]) -> tuple[float, float, dict]:
    """(wall s, CPU s of the command and its workers, the summary) of one ``simulate``."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = str(checkout)
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        start = time.perf_counter()
        child = subprocess.Popen([sys.executable, "-m", "milpdesign", "simulate", study, "-q", "--json", "--cache",
                                  str(cache), *workers], env=env, stdout=out, stderr=err, cwd=cache.parent)
        _, status, usage = os.wait4(child.pid, 0)  # the workers' CPU too: they are waited for
        wall_s = time.perf_counter() - start
        out.seek(0)
        err.seek(0)
        if os.waitstatus_to_exitcode(status) != 0:
            sys.exit(f"{checkout}: milpdesign simulate {study} failed: {err.read().decode().strip()[-500:]}")
        return wall_s, usage.ru_utime + usage.ru_stime, json.loads(out.read())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", action="append", help="bundled study or cs1-372 (default: quick, cs1-372)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per side")
    parser.add_argument("--baseline", type=Path, help="a checkout whose default is measured too")
    args = parser.parse_args()
    sides = {"--workers 1": (ROOT, ["--workers", "1"]), "default": (ROOT, [])}
    if args.baseline is not None:
        sides["baseline default"] = (args.baseline.resolve(), [])
    with tempfile.TemporaryDirectory(prefix="bench-workers-") as tmp:
        for name in args.study or ["quick", "cs1-372"]:
            study = study_file(name, Path(tmp))
            times: dict = {side: [] for side in sides}
            why: dict = {}
            for i in range(args.repeat):
                for side, (checkout, workers) in sides.items():
                    cache = Path(tmp) / f"{name}-{side.replace(' ', '_')}-{i}" / "cache"
                    cache.parent.mkdir()
                    wall_s, cpu_s, summary = timed_simulate(checkout, study, cache, workers)
                    times[side].append((wall_s, cpu_s))
                    why[side] = summary.get("workers_why") or summary["backend"]
            runs = summary["runs_total"]
            base = [statistics.median(v) for v in zip(*times["--workers 1"])]
            print(f"{name}: {runs} runs from an empty store, {args.repeat} per side, load {os.getloadavg()[0]:.1f}")
            for side, measured in times.items():
                wall_s, cpu_s = (statistics.median(v) for v in zip(*measured))
                print(f"  {side:17s} wall {wall_s:6.1f} s ({wall_s / base[0]:.2f}x)  CPU {cpu_s:6.1f} s "
                      f"({cpu_s / base[1]:.2f}x)  workers: {why[side]}")


if __name__ == "__main__":
    main()
