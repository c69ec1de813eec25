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
seconds its solve took, which the report quotes. A folder that cannot be written remembers nothing.

Nothing read back is trusted. The file is read only when it is a regular file inside the folder
(else a one-line StoreError, :mod:`simulation.store.files`) and at most ``MAX_BYTES`` of it. Each
entry is its canonical JSON text with the text's SHA-256, and names its kind, key and problem
digest; it is decoded strictly (types, finite numbers, ranges, at most ``MAX_DEPTH`` deep), and a
front is used only when each of its points is an admissible row of the current design table that
the solvers' resource model recomputes to the same cost, energy and time (:func:`_front`). A file
or entry failing any of this is a miss with one warning (logging), and is solved again.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import logging
import math
import os
import pickle
import re
import tempfile
import time
from pathlib import Path

import numpy as np

from simulation.store.files import checked_file, read_bounded

from milpdesign.model.front import Front, FrontPoint, TypeDesign, designed_point, fronts_equal
from milpdesign.model.limits import MAX_MEMO_BYTES, MAX_MEMO_DEPTH, ROBOT_COUNT
from milpdesign.model.objectives import OBJECTIVES, nondominated_mask
from milpdesign.model.resources import design_robot

log = logging.getLogger(__name__)

FILE_NAME = "solved.json"
FORMAT = "milpdesign solved fronts 2"  # the file's "format": entries sealed by checksums
MAX_ENTRIES = 512  # about 60 studies' fronts, cross-checks and coverage re-queries
MAX_BYTES = MAX_MEMO_BYTES  # and at most 4 MiB, written and read (a warm run reads the whole file)
MAX_DEPTH = MAX_MEMO_DEPTH  # of an entry's JSON: entry, front, points, point, types, type; stats nest two deep
MAX_DIFFERENCE_CHARS = 1000  # one line of a cross-check verdict (fronts_equal's are ~100)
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
    the package (one directory listing), else importlib.metadata's answer (an import a warm run
    otherwise avoids; docs/performance.md has the costs)."""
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
    """The front of ``problem`` by ``solver`` and the wall seconds its solve took: remembered (and
    verified, :func:`_front`), or solved now (``milpdesign.solvers.solve``) and remembered.
    ``digest``: ``problem_digest(problem)`` when the caller has it. Raises what the solver raises
    (infeasible problems are not remembered) and StoreError for a ``solved.json`` that is not a
    regular file inside ``folder``."""
    from milpdesign.solvers import solve as solve_now

    digest = digest or problem_digest(problem)
    key = front_key(digest, objectives, solver)
    remembered = _recall(folder, key, "front", digest, lambda content: _front(content, problem, objectives))
    if remembered is not None:
        return remembered
    start = time.perf_counter()
    front = solve_now(problem, solver, objectives)
    solve_s = time.perf_counter() - start
    _remember(folder, key, "front", digest, _front_entry(front, solve_s))
    return front, solve_s


def cross_check(folder: Path, problem, front: Front, solver: str, other: str, objectives,
                digest: str | None = None) -> list[str]:
    """The differences between ``front`` (``solver``'s) and ``other``'s front of ``problem``, point by
    point (empty: identical): remembered, or solved by ``other`` now and remembered."""
    from milpdesign.solvers import solve as solve_now

    digest = digest or problem_digest(problem)
    key = cross_check_key(digest, objectives, solver, other)
    verdict = _recall(folder, key, "cross-check", digest, _verdict)
    if verdict is not None:
        return verdict
    verdict = [str(d) for d in fronts_equal(front, solve_now(problem, other, objectives))]
    _remember(folder, key, "cross-check", digest, verdict)
    return verdict


# --- entries: written canonical, checksummed, bound to their key and problem ----------------------

class _Mismatch(ValueError):
    """A remembered entry that is damaged or does not hold for the current problem (says why)."""


def _canonical(value) -> str:
    """The JSON text of ``value`` as sealed: no spaces, ASCII, keys in their order (a front's stats
    come back in the order the solver wrote them), floats that round-trip bit for bit."""
    return json.dumps(value, separators=(",", ":"), allow_nan=False)


def _sealed(key: str, kind: str, digest: str, content) -> list[str]:
    """An entry as stored: ``[SHA-256 of its text, its text]``, the text binding ``content`` to
    its key, kind and problem digest."""
    text = _canonical({"kind": kind, "key": key, "digest": digest, "content": content})
    return [hashlib.sha256(text.encode()).hexdigest(), text]


_BRACKETS = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"|[\[\]{}]')  # a string (skipped whole) or a bracket


def _strict_json(text: str, max_depth: int):
    """``json.loads`` of ``text`` nested at most ``max_depth`` deep (counted before parsing, so
    deep nesting cannot exhaust the stack), with finite numbers only (no NaN, Infinity or 1e999)."""
    depth = 0
    for match in _BRACKETS.finditer(text):
        token = match.group()
        if token in "[{":
            depth += 1
            if depth > max_depth:
                raise _Mismatch(f"nested deeper than {max_depth} levels")
        elif token in "]}":
            depth -= 1
    return json.loads(text, parse_float=_finite_float, parse_constant=_no_constant)


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _Mismatch(f"a number out of range ({text[:20]})")
    return value


def _no_constant(text: str):
    raise _Mismatch(f"a non-finite number ({text})")


def _recall(folder: Path, key: str, kind: str, digest: str, decode):
    """``decode`` of the content remembered under ``key``, or None: nothing remembered, or an entry
    that is damaged or does not hold (then one warning says why: a miss, never an answer)."""
    stored = _entries(folder).get(key)
    if stored is None:
        return None
    try:
        if not (isinstance(stored, list) and len(stored) == 2 and all(isinstance(x, str) for x in stored)):
            raise _Mismatch("not a [checksum, entry] pair")
        checksum, text = stored
        if hashlib.sha256(text.encode()).hexdigest() != checksum:
            raise _Mismatch("its checksum does not match: changed after it was written")
        entry = _strict_json(text, MAX_DEPTH)
        if not (isinstance(entry, dict) and set(entry) == {"kind", "key", "digest", "content"}):
            raise _Mismatch("not an entry")
        if (entry["kind"], entry["key"]) != (kind, key):
            raise _Mismatch("written for another key")
        if entry["digest"] != digest:
            raise _Mismatch("written for another design problem")
        return decode(entry["content"])
    except (ValueError, TypeError, LookupError, ArithmeticError, RecursionError) as exc:
        why = str(exc) if isinstance(exc, _Mismatch) else f"{type(exc).__name__}: {exc}"
        log.warning("%s: remembered %s %s not used (%s); solving it again", Path(folder) / FILE_NAME, kind,
                    key[:12], why[:200])
        return None


# --- fronts and verdicts, decoded strictly and checked against the problem ------------------------

def _front_entry(front: Front, solve_s: float) -> dict:
    points = [[p.cost_usd, p.energy_wh, p.time_s, p.planner,
               [[t, int(d.count), d.actuation, d.battery, d.capacity_wh] for t, d in p.types.items()]]
              for p in front.points]
    return {"objectives": list(front.objectives), "solver": front.solver, "stats": front.stats, "solve_s": solve_s,
            "points": points}


def _front(content, problem, objectives) -> tuple[Front, float]:
    """The front and solve seconds of ``_front_entry``'s ``content`` (floats round-trip through
    JSON bit for bit), once every field has its type and range, no point dominates another, and
    :func:`_check_front` finds every point an admissible design of ``problem``'s design table that
    the solvers' resource model recomputes equal and every admissible design weakly dominated by a
    point: then it is the exact front (up to which of several designs with equal objectives stands
    for them). _Mismatch otherwise. O(rows x points)."""
    if not (isinstance(content, dict) and set(content) == {"objectives", "solver", "stats", "solve_s", "points"}):
        raise _Mismatch("not a front")
    if content["objectives"] != list(objectives):
        raise _Mismatch("solved for other objectives")
    if not (isinstance(content["solver"], str) and isinstance(content["stats"], dict)):
        raise _Mismatch("solver or stats of the wrong type")
    raw = content["points"]
    if not (isinstance(raw, list) and 1 <= len(raw) <= len(problem.table)):
        raise _Mismatch(f"not a list of 1 to {len(problem.table)} points (the design table's rows)")
    points = [_point(p, problem.robot_types) for p in raw]
    if not nondominated_mask(np.array([p.objectives(objectives) for p in points])).all():
        raise _Mismatch("a point is dominated by another")
    _check_front(points, problem, objectives)
    front = Front(tuple(objectives), points, content["solver"], dict(content["stats"]))
    return front, _number(content["solve_s"], "solve_s")


def _number(value, what: str) -> float:
    """A finite number >= 0 (the decoder already refused non-finite ones), as a float."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
        raise _Mismatch(f"{what} is not a number >= 0")
    return float(value)


def _point(raw, robot_types) -> FrontPoint:
    if not (isinstance(raw, list) and len(raw) == 5 and isinstance(raw[3], str) and isinstance(raw[4], list)):
        raise _Mismatch("a point is not [cost, energy, time, planner, types]")
    cost, energy, time_s, planner, types = raw
    if len(types) != len(robot_types):
        raise _Mismatch(f"a point does not have the {len(robot_types)} robot types of the problem")
    designs = {}
    for t, design in zip(robot_types, types):
        if not (isinstance(design, list) and len(design) == 5 and design[0] == t):
            raise _Mismatch(f"a point's design of {t} is not [type, count, actuation, battery, capacity]")
        _, count, actuation, battery, capacity_wh = design
        if isinstance(count, bool) or not isinstance(count, int) or not 0 <= count <= ROBOT_COUNT.high:
            raise _Mismatch(f"a count of {t} is not an integer in [0, {ROBOT_COUNT.high}]")
        if not (isinstance(actuation, str) and isinstance(battery, str)):
            raise _Mismatch(f"an actuation or battery of {t} is not text")
        if count == 0 and (actuation, battery, capacity_wh) != ("", "", 0.0):
            raise _Mismatch(f"a design without {t} has an actuation, battery or capacity for it")
        designs[t] = TypeDesign(count, actuation, battery, _number(capacity_wh, f"capacity_wh of {t}"))
    return FrontPoint(_number(cost, "cost_usd"), _number(energy, "energy_wh"), _number(time_s, "time_s"), planner,
                      designs)


def _check_front(points: list[FrontPoint], problem, objectives) -> None:
    """_Mismatch unless each point is the design of an admissible design-table row (its planner,
    counts and actuations; capacities C = E, the row's energies; the row's time) whose robots
    ``resources.design_robot`` sizes with the point's batteries and whose objectives
    ``front.designed_point`` sums to the point's, equal to the row's exact objectives
    (solvers.row_design, bit-identical to the solvers' row_point: so the batteries are least-cost),
    and unless every admissible row is weakly dominated by a point. O(rows x points)."""
    from milpdesign.solvers.row_design import candidate_mask, exact_row_objectives

    table, catalog, side = problem.table, problem.catalog, problem.constraints.side
    rows = exact_row_objectives(problem)
    admissible = candidate_mask(problem, rows)  # designed, within every fleet limit and budget
    planners = table["planner"].astype(str).to_numpy()
    columns = {t: (np.asarray(table[f"n_{t}"], dtype=float), table[f"actuation_{t}"].astype(str).to_numpy(),
                   np.asarray(table[f"energy_wh_{t}"], dtype=float)) for t in problem.robot_types}
    time_s = np.asarray(table["time_s"], dtype=float)
    for p in points:
        same = admissible.copy()
        for objective in OBJECTIVES:  # numbers first: they leave a row or two to compare as designs
            same &= rows.values[objective] == getattr(p, objective)
        if not any(planners[r] == p.planner and time_s[r] == p.time_s and all(
                n[r] == p.types[t].count and (p.types[t].count == 0 or (v[r] == p.types[t].actuation and
                                                                        e[r] == p.types[t].capacity_wh))
                for t, (n, v, e) in columns.items()) for r in np.flatnonzero(same)):
            raise _Mismatch(f"no admissible design-table row is {p.planner} {p.fleet_label} with cost "
                            f"{p.cost_usd!r} USD, energy {p.energy_wh!r} Wh, time {p.time_s!r} s")
        try:
            robots = {t: design_robot(catalog, t, d.actuation, d.capacity_wh, battery=d.battery, side=side)
                      for t, d in p.types.items() if d.count}
        except ValueError as exc:  # resources.InfeasibleRobot: the remembered batteries do not fit
            raise _Mismatch(f"{p.planner} {p.fleet_label} with the remembered batteries: {exc}") from None
        if designed_point(p.planner, p.types, robots, p.time_s) != p:
            raise _Mismatch(f"{p.planner} {p.fleet_label} with the remembered batteries does not cost "
                            f"{p.cost_usd!r} USD")
    candidates = rows.matrix(objectives)[admissible]
    best = candidates[nondominated_mask(candidates)]  # a point must weakly dominate each of these
    covered = np.zeros(len(best), dtype=bool)
    for point in (p.objectives(objectives) for p in points):
        covered |= (np.asarray(point) <= best).all(axis=1)
    if not covered.all():
        raise _Mismatch(f"{int((~covered).sum())} nondominated admissible designs are weakly dominated by no "
                        "point: the front is incomplete")


def _verdict(content) -> list[str]:
    if not (isinstance(content, list) and all(isinstance(d, str) and len(d) <= MAX_DIFFERENCE_CHARS
                                              for d in content)):
        raise _Mismatch(f"not a list of differences (lines of at most {MAX_DIFFERENCE_CHARS} characters)")
    return content


# --- the file --------------------------------------------------------------------------------------

_LOADED: dict = {}  # file path -> ((inode, mtime_ns, size), entries): read once per process while unchanged


def _entries(folder: Path) -> dict:
    """key -> stored entry of the folder's file; {} when it is missing, and {} with one warning when
    it is larger than MAX_BYTES, not JSON, nested too deep or of another format. StoreError when it
    is not a regular file inside ``folder`` (simulation.store.files)."""
    path = Path(folder) / FILE_NAME
    status = checked_file(path, folder)
    if status is None:
        return {}
    stamp = (status.st_ino, status.st_mtime_ns, status.st_size)
    if path in _LOADED and _LOADED[path][0] == stamp:
        return _LOADED[path][1]
    entries = {}
    data = read_bounded(path, MAX_BYTES, folder)
    try:
        if data is not None and len(data) > MAX_BYTES:
            raise _Mismatch(f"larger than {MAX_BYTES >> 20} MiB")
        top = {} if data is None else _strict_json(data.decode(), 3)
        if top and not (isinstance(top, dict) and top.get("format") == FORMAT and isinstance(top.get("entries"), dict)):
            raise _Mismatch(f"not a {FORMAT!r} file")
        entries = top.get("entries", {}) if top else {}
    except ValueError as exc:  # _Mismatch, JSONDecodeError, UnicodeDecodeError, too many digits
        log.warning("%s: ignored: not a solve memo of this version, or damaged (%s); what it held is solved "
                    "again and the file rewritten", path, str(exc)[:200])
    _LOADED[path] = (stamp, entries)
    return entries


def _remember(folder: Path, key: str, kind: str, digest: str, content) -> None:
    """Add an entry (atomically: a new temporary file, then a rename; the oldest beyond MAX_ENTRIES
    or MAX_BYTES go). Content the file cannot hold exactly (a non-finite number) is not remembered."""
    folder = Path(folder)
    try:
        entry = _sealed(key, kind, digest, content)
    except ValueError:
        return
    entries = dict(_entries(folder))
    entries.pop(key, None)
    entries[key] = entry
    for old in list(entries)[:max(len(entries) - MAX_ENTRIES, 0)]:
        del entries[old]
    text = json.dumps({"format": FORMAT, "entries": entries})
    while len(text) > MAX_BYTES and len(entries) > 1:  # drop the oldest quarter until it fits (ASCII: chars = bytes)
        for old in list(entries)[:max(len(entries) // 4, 1)]:
            del entries[old]
        text = json.dumps({"format": FORMAT, "entries": entries})
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f"{FILE_NAME}.", suffix=".tmp", dir=folder)  # a new file, never a link
        with open(fd, "w") as f:
            f.write(text)
        os.replace(tmp, folder / FILE_NAME)
    except OSError:  # a read-only store folder: nothing is remembered
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
