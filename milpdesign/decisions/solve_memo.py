"""Solved fronts and verified cross-checks, remembered beside the run records so a warm run does
not redo them.

A front depends only on the design problem (the design table's content, the catalog, the
constraints, the robot types), the objectives, the solver, and the code that solves: the source of
``milpdesign.solvers`` and ``milpdesign.model`` and the libraries it computes with (HiGHS, Pyomo,
numpy, pandas). A cross-check's verdict (:func:`milpdesign.model.front.fronts_equal` against an
independent solver) depends on the same and on the second solver. :func:`problem_digest` hashes a
problem's content once; the entries' keys add the rest, so any change of an input or of that code
is a miss (honestly, if sometimes needlessly).

Entries live in one JSON file, ``solved.json``, in the results store's folder, newest last and
within ``MAX_ENTRIES`` and ``MAX_BYTES`` (the oldest go when one is added). A front keeps the wall
seconds its solve took, which the report quotes. A missing, unreadable or foreign file or entry is
a miss; a folder that cannot be written remembers nothing.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import pickle
import time
from pathlib import Path

from milpdesign.model.front import Front, FrontPoint, TypeDesign, fronts_equal

FILE_NAME = "solved.json"
MAX_ENTRIES = 512  # about 60 studies' fronts, cross-checks and coverage re-queries
MAX_BYTES = 4 << 20  # and at most 4 MiB (a warm run reads the whole file: ~10 ms per MiB)
LIBRARIES = ("highspy", "pyomo", "numpy", "pandas")  # what the solvers compute with


@functools.lru_cache(maxsize=1)
def solver_code_digest() -> str:
    """SHA-256 of the source of milpdesign.solvers and milpdesign.model (every .py, path order)
    and of the installed versions of the libraries they compute with."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for package in ("solvers", "model"):
        for path in sorted((root / package).rglob("*.py")):
            h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    for name in LIBRARIES:
        h.update(f"{_installed_version(name)}\0".encode())
    return h.hexdigest()


def _installed_version(name: str) -> str:
    """``name-version`` of an installed distribution: the name of its ``.dist-info`` folder beside
    the package (1 ms), else importlib.metadata's answer (whose import costs a warm run ~30 ms)."""
    import importlib.util

    spec = importlib.util.find_spec(name)
    if spec is None or spec.origin is None:
        return f"{name} absent"
    found = sorted(p.name for p in Path(spec.origin).parent.parent.glob(f"{name}-*.dist-info"))
    if len(found) == 1:
        return found[0]
    from importlib.metadata import version

    return f"{name}-{version(name)}"


def problem_digest(problem) -> str:
    """SHA-256 of a design problem's content: table, catalog, constraints, robot types."""
    content = pickle.dumps((problem.table, problem.catalog, problem.constraints, problem.robot_types), protocol=5)
    return hashlib.sha256(content).hexdigest()


def _key(kind: str, digest: str, objectives, *solvers: str) -> str:
    parts = (kind, digest, ",".join(objectives), *solvers, solver_code_digest())
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


def front_key(digest: str, objectives, solver: str) -> str:
    """The identity of a front: problem (``problem_digest``), objectives, solver, solver code."""
    return _key("front", digest, objectives, solver)


def cross_check_key(digest: str, objectives, solver: str, other: str) -> str:
    """The identity of a cross-check: a front's identity and the second solver."""
    return _key("cross-check", digest, objectives, solver, other)


def solve(folder: Path, problem, solver: str, objectives, digest: str | None = None) -> tuple[Front, float]:
    """The front of ``problem`` by ``solver`` and the wall seconds its solve took: remembered, or
    solved now (``milpdesign.solvers.solve``) and remembered. ``digest``: ``problem_digest(problem)``
    when the caller has it. Raises what the solver raises (infeasible problems are not remembered)."""
    from milpdesign.solvers import solve as solve_now

    key = front_key(digest or problem_digest(problem), objectives, solver)
    remembered = _front(_entries(folder).get(key))
    if remembered is not None:
        return remembered
    start = time.perf_counter()
    front = solve_now(problem, solver, objectives)
    solve_s = time.perf_counter() - start
    _remember(folder, key, _front_entry(front, solve_s))
    return front, solve_s


def cross_check(folder: Path, problem, front: Front, solver: str, other: str, objectives,
                digest: str | None = None) -> list[str]:
    """The differences between ``front`` (``solver``'s) and ``other``'s front of ``problem``, point by
    point (empty: identical): remembered, or solved by ``other`` now and remembered."""
    from milpdesign.solvers import solve as solve_now

    key = cross_check_key(digest or problem_digest(problem), objectives, solver, other)
    verdict = _entries(folder).get(key)
    if isinstance(verdict, list) and all(isinstance(d, str) for d in verdict):
        return verdict
    verdict = [str(d) for d in fronts_equal(front, solve_now(problem, other, objectives))]
    _remember(folder, key, verdict)
    return verdict


def _front_entry(front: Front, solve_s: float) -> dict:
    points = [[p.cost_usd, p.energy_wh, p.time_s, p.planner,
               [[t, int(d.count), d.actuation, d.battery, d.capacity_wh] for t, d in p.types.items()]]
              for p in front.points]
    return {"objectives": list(front.objectives), "solver": front.solver, "stats": front.stats, "solve_s": solve_s,
            "points": points}


def _front(entry) -> tuple[Front, float] | None:
    """The front and solve seconds of an entry of ``_front_entry``'s shape, else None (floats
    round-trip through JSON bit for bit)."""
    try:
        points = [FrontPoint(float(cost), float(energy), float(time_s), str(planner),
                             {str(t): TypeDesign(int(n), str(a), str(b), float(cap)) for t, n, a, b, cap in types})
                  for cost, energy, time_s, planner, types in entry["points"]]
        return Front(tuple(entry["objectives"]), points, str(entry["solver"]), dict(entry["stats"])), \
            float(entry["solve_s"])
    except (TypeError, KeyError, ValueError):
        return None


_LOADED: dict = {}  # file path -> ((mtime_ns, size), entries): read once per process while unchanged


def _entries(folder: Path) -> dict:
    path = Path(folder) / FILE_NAME
    try:
        stat = path.stat()
        stamp = (stat.st_mtime_ns, stat.st_size)
        if path in _LOADED and _LOADED[path][0] == stamp:
            return _LOADED[path][1]
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    data = data if isinstance(data, dict) else {}
    _LOADED[path] = (stamp, data)
    return data


def _remember(folder: Path, key: str, value) -> None:
    """Add an entry (atomically: a temporary file, then a rename; the oldest beyond MAX_ENTRIES or
    MAX_BYTES go)."""
    folder = Path(folder)
    data = dict(_entries(folder))
    data.pop(key, None)
    data[key] = value
    for old in list(data)[:max(len(data) - MAX_ENTRIES, 0)]:
        del data[old]
    text = json.dumps(data)
    while len(text) > MAX_BYTES and len(data) > 1:  # drop the oldest quarter until it fits
        for old in list(data)[:max(len(data) // 4, 1)]:
            del data[old]
        text = json.dumps(data)
    tmp = folder / f"{FILE_NAME}.{os.getpid()}.tmp"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp.write_text(text)
        os.replace(tmp, folder / FILE_NAME)
    except OSError:  # a read-only store folder: nothing is remembered
        with contextlib.suppress(OSError):
            tmp.unlink()
