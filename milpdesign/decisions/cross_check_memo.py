"""Verified cross-checks, remembered beside the run records so a warm run does not redo them.

A cross-check solves a front again with an independent solver and compares point by point
(:func:`milpdesign.model.front.fronts_equal`). Its verdict depends only on the design problem (the
design table's content, the catalog, the constraints), the objectives, the two solvers' names and
the code that solves and compares. :func:`problem_key` hashes exactly those: the problem's pickled
content and the source of every module of ``milpdesign.solvers`` and ``milpdesign.model`` (a code
change of either invalidates every remembered verdict, honestly if sometimes needlessly). The
verdicts live in ``cross_checks.json`` in the results store's folder, one entry per key; a missing,
unreadable or foreign file is simply a miss.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import pickle
from pathlib import Path

FILE_NAME = "cross_checks.json"


@functools.lru_cache(maxsize=1)
def solver_code_digest() -> str:
    """SHA-256 of the source of milpdesign.solvers and milpdesign.model (every .py, path order)."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for package in ("solvers", "model"):
        for path in sorted((root / package).rglob("*.py")):
            h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def problem_key(problem, objectives, solver: str, other: str) -> str:
    """The cross-check's identity: problem content, objectives, both solvers, the solver code."""
    content = pickle.dumps((problem.table, problem.catalog, problem.constraints, problem.robot_types, tuple(objectives),
                            solver, other), protocol=5)
    return hashlib.sha256(content + solver_code_digest().encode()).hexdigest()


def _read(folder: Path) -> dict:
    try:
        data = json.loads((folder / FILE_NAME).read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def recall(folder: Path, key: str) -> list | None:
    """The remembered differences (a list, empty when the fronts were identical), or None."""
    entry = _read(folder).get(key)
    return entry if isinstance(entry, list) else None


def remember(folder: Path, key: str, differences: list) -> None:
    """Store a verdict (atomically: write a temporary file, then rename)."""
    data = _read(folder)
    data[key] = [str(d) for d in differences]
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f"{FILE_NAME}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(data, sort_keys=True))
    os.replace(tmp, folder / FILE_NAME)
