"""The results store: one SQLite file, one record per simulated run, keyed by the run's hash.

Durability. The database runs in WAL mode with ``synchronous=FULL``; each finished run is written
in its own transaction, so a run is either entirely in the store or absent. Killing a writer
(even SIGKILL) mid-batch loses only runs that had not committed yet, never a committed one, and
cannot leave a half-written record or a duplicate (the key is the primary key).

Several writers. Two ``simulate`` on one store share the work through the ``claims`` table: a
process claims a few keys at a time with a lease it renews while alive (see
:func:`simulation.tabulation.tabulate`); a key claimed by a live owner is left to it, a key whose
lease expired (its owner crashed) is taken over. Committing a run drops its claim.

Integrity. Opening checks the file (``PRAGMA quick_check`` and the schema version) and a damaged
or foreign store raises :class:`~simulation.errors.StoreError` with one line telling how to
recover (:func:`salvage` copies every readable record into a new store). A store in a folder that
is not writable opens read-only (SQLite ``mode=ro``, else ``immutable=1``); a missing store reads
as empty and is created only by the first write, so read-only commands never create one.

Schema 3 (tables)::

    runs     key TEXT PRIMARY KEY (RunSpec.key), status "ok" | "failed", error, planner, map_name,
             n_robots, final_coverage, cpu_s, total_s, written_at (unix time of the commit),
             meta TEXT (JSON: RunResult.to_record()[0]), summary BLOB and exposure BLOB (below)
    curves   key, spec BLOB (zlib of RunSpec.canonical_json()), energy BLOB (per-robot curves)
    claims   key, owner, expires_at (unix time)
    store_info  name -> value ('schema_version' = '3')

Lean summary. What a design table reads, so that building one touches no energy curve: the
coverage curve (``coverage_times_s``: the time each 0.1 % level is first reached, inf if never)
and per robot type the largest energy of its robots at every level's time (``level_energy_wh``)
and at the end of the trajectories (``final_energy_wh``, float64, in the JSON header). Times and
level energies are float32 (2^-24 relative: ~0.1 ms at 1000 s, far below the trajectories' own
sampling step), packed as one matrix as :func:`pack_arrays` packs an array: ~7 KB per Case
Study I run, decoded in ~70 us. In a column of its own, read only for detection requirements,
the exposure grid and curves (float64).

Energy curves (knots of :class:`~simulation.run.RobotRun`, float32: at most 2^-24 relative
rounding, below 3 % of ``simulation.run.ENERGY_RTOL``). The level energies are computed from
these float32 knots at the stored float32 times, so the lean lookup and interpolating the
decoded curves agree to float32 rounding (~1e-7 relative). A run whose map has targets keeps its
curves at ``ENERGY_RTOL``: a detection requirement finishes between coverage levels and the design
table reads its energies from the curves. A run without targets is only ever read at coverage
levels, whose energies the summary holds exactly, so its curves are re-simplified to
``COVERAGE_ONLY_ENERGY_RTOL`` (1e-3; ~1.1 KB instead of ~5.3 KB per robot), enough for plots and
inspection. Measured on a store of 12,216 runs (the reports'): 48.2 KB per run on disk in schema 2, 18.2
KB in schema 3 (Case Study I 16.3 KB; maps with targets ~26 KB).

Array packing: 4-byte little-endian header length, a JSON header ``[[name, shape, dtype], ...]``,
then zlib of the concatenated arrays. Each array is stored as the differences of consecutive bit
patterns along its last axis (modulo 2^bits: exact) and byte-shuffled by its item size (byte k of
every value together). Positive floats order like their bit patterns, so a smooth increasing
curve becomes small integers, which zlib packs ~1.5x tighter than shuffled floats.

Older stores (schema 1: every array float64 in one blob per run, ~100 KB per Case Study I run;
schema 2: raw float64 summaries and full-precision curves for every run, ~48 KB) are migrated in
place by the first writable open (~7 ms per run; a migrated record equals a freshly simulated
one); read-only, they are refused with one line.

Example
-------
>>> import tempfile, pathlib
>>> from simulation.run import RunResult
>>> with ResultStore(pathlib.Path(tempfile.mkdtemp()) / "r.sqlite") as store:
...     store.put(RunResult(key="k1", status="failed", planner="AGD", map_name="M1", error="boom"))
...     store.get("k1").error, store.statuses()
('boom', {'k1': 'failed'})
"""
from __future__ import annotations

import functools
import json
import math
import os
import shutil
import socket
import sqlite3
import struct
import sys
import tempfile
import time
import urllib.parse
import uuid
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simulation.errors import StoreError
from simulation.evaluator import Evaluation
from simulation.run import RobotRun, RunResult, RunSpec, simplify_energy_curve

DEFAULT_CACHE_DIR = Path(".cache") / "milpdesign"  # relative to the working folder (milpdesign adds $MILPDESIGN_CACHE)
STORE_FILENAME = "results.sqlite"
SCHEMA_VERSION = "3"
COVERAGE_ONLY_ENERGY_RTOL = 1e-3  # energy curves of runs without targets (no table reads them)
_SQLITE_MAGIC = b"SQLite format 3\x00"

# Stores this process has quick-checked, by (path, size, mtime): a command opening the same unchanged
# file several times (simulate, tables, report) pays the O(file size) check once.
_QUICK_CHECKED: set[tuple] = set()
# Decoded summaries of successful runs, by (store path, key, with exposure): a command reads the same
# runs for several tables (the coverage re-queries, the dual query). A key is a content hash of the
# run and a successful record is never rewritten, so an entry cannot go stale. ~25 KB each.
_DECODED: dict[tuple, RunSummary] = {}
_DECODED_MAX = 8192


def _file_stamp(path: Path) -> tuple:
    st = path.stat()
    return (str(path.resolve()), st.st_size, st.st_mtime_ns)


def _use_wal(db: sqlite3.Connection) -> None:
    """WAL journal (readers never block the writer), full sync. Switching the mode needs an
    exclusive lock, so it is only asked for when the file is not in WAL mode yet: a store another
    process is writing is opened without waiting for that lock."""
    if db.execute("PRAGMA journal_mode").fetchone()[0] != "wal":
        db.execute("PRAGMA journal_mode=WAL")
    db.execute("PRAGMA synchronous=FULL")


_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    key            TEXT PRIMARY KEY,
    status         TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
    error          TEXT NOT NULL DEFAULT '',
    planner        TEXT NOT NULL,
    map_name       TEXT NOT NULL,
    n_robots       INTEGER NOT NULL,
    final_coverage REAL,
    cpu_s          REAL NOT NULL,
    total_s        REAL NOT NULL,
    written_at     REAL NOT NULL,
    meta           TEXT NOT NULL,
    summary        BLOB NOT NULL,
    exposure       BLOB NOT NULL
);
CREATE TABLE IF NOT EXISTS curves (key TEXT PRIMARY KEY, spec BLOB NOT NULL, energy BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS claims (key TEXT PRIMARY KEY, owner TEXT NOT NULL, expires_at REAL NOT NULL);
CREATE TABLE IF NOT EXISTS store_info (name TEXT PRIMARY KEY, value TEXT NOT NULL);
"""
_RUN_COLUMNS = ("key, status, error, planner, map_name, n_robots, final_coverage, cpu_s, total_s, written_at, "
                "meta, summary, exposure")


def default_store_path(cache_dir: Path | str | None = None) -> Path:
    """``<cache_dir>/results.sqlite``; ``cache_dir`` defaults to ``./.cache/milpdesign``."""
    return Path(cache_dir if cache_dir is not None else DEFAULT_CACHE_DIR) / STORE_FILENAME


def _one_line(problem) -> str:
    """SQLite's integrity reports span lines (``*** in database main ***`` then details)."""
    return " ".join(str(problem).replace("*** in database main ***", "").split())


def recovery_hint(path: Path) -> str:
    return (f"run `milpdesign store salvage --cache {path.parent}` to copy every readable run into a new "
            f"store, or delete {path} and re-simulate")


# --------------------------------------------------------------------------------------------
# Array packing
# --------------------------------------------------------------------------------------------
def _delta_bytes(a: np.ndarray) -> bytes:
    """A contiguous little-endian float array as the modular differences of consecutive bit
    patterns along its last axis (exact, and small for smooth monotone curves), byte-shuffled by
    its item size (module docstring)."""
    width = a.dtype.itemsize
    bits = a.view(f"<u{width}").copy()
    if bits.ndim and bits.shape[-1] > 1:
        bits[..., 1:] -= a.view(bits.dtype)[..., :-1]
    return bits.reshape(-1).view(np.uint8).reshape(-1, width).T.tobytes()


def _from_delta_bytes(raw: bytes, offset: int, shape, dtype: str) -> np.ndarray:
    """Inverse of :func:`_delta_bytes` for the array of ``shape`` and ``dtype`` at ``offset``."""
    width, size = np.dtype(dtype).itemsize, math.prod(shape)
    bits = np.frombuffer(raw, np.uint8, size * width, offset).reshape(width, size).T.copy().view(f"<u{width}")
    bits = bits.reshape(shape)
    if bits.ndim and bits.shape[-1] > 1:
        bits = np.cumsum(bits, axis=-1, dtype=bits.dtype)  # wraps modulo 2^bits, undoing the differences
    return bits.view(dtype)


def pack_arrays(arrays: dict, level: int = 6) -> bytes:
    """Named numeric arrays -> bytes (see the module docstring). Float arrays keep their dtype
    (float32 or float64), anything else becomes float64. O(total size)."""
    header, parts = [], []
    for name, a in arrays.items():
        a = np.asarray(a)
        dtype = "<f4" if a.dtype == np.float32 else "<f8"
        a = np.ascontiguousarray(a, dtype=dtype)
        header.append([name, list(a.shape), dtype])
        parts.append(_delta_bytes(a))
    head = json.dumps(header, separators=(",", ":")).encode()
    return struct.pack("<I", len(head)) + head + zlib.compress(b"".join(parts), level)


def unpack_arrays(blob: bytes) -> dict:
    """Inverse of :func:`pack_arrays` (and of schema 1's all-float64 packing); bit-identical."""
    (n_head,) = struct.unpack_from("<I", blob, 0)
    header = json.loads(blob[4:4 + n_head])
    raw = zlib.decompress(blob[4 + n_head:])
    arrays, offset = {}, 0
    if header and len(header[0]) == 2:  # schema 1: one float64 shuffle over all arrays together
        flat = np.frombuffer(raw, np.uint8).reshape(8, -1).T.copy().view("<f8").reshape(-1)
        for name, shape in header:
            size = math.prod(shape)
            arrays[name] = flat[offset:offset + size].reshape(shape)
            offset += size
        return arrays
    for name, shape, dtype in header:
        arrays[name] = _from_delta_bytes(raw, offset, shape, dtype)
        offset += math.prod(shape) * np.dtype(dtype).itemsize
    if offset != len(raw):
        raise ValueError(f"array payload has {len(raw)} bytes, header describes {offset}")
    return arrays


# --------------------------------------------------------------------------------------------
# Record encoding
# --------------------------------------------------------------------------------------------
@dataclass(eq=False)
class RunSummary:
    """The lean view of one stored run: what a design table needs, no energy curve.

    ``evaluation`` is the run's full :class:`~simulation.evaluator.Evaluation` (None for a
    failed run); ``level_energy_wh[t][j]`` is the largest energy any robot of type ``t`` has drawn
    by ``evaluation.coverage_times_s[j]`` (reached levels only), ``final_energy_wh[t]`` the largest
    over whole trajectories.
    """

    key: str
    status: str
    error: str
    evaluation: Evaluation | None
    level_energy_wh: dict
    final_energy_wh: dict

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def energy_by_type_at(self, tau_s: float) -> dict | None:
        """Per robot type, the largest energy drawn up to ``tau_s``, when the summary holds it
        (``tau_s`` infinite, 0 or equal to a reached coverage level's time); None otherwise."""
        if math.isinf(tau_s):
            return dict(self.final_energy_wh)
        if tau_s <= 0.0:  # curves start at zero energy
            return {t: 0.0 for t in self.final_energy_wh}
        times = self.evaluation.coverage_times_s
        j = int(np.searchsorted(times, tau_s, side="left"))
        if j >= len(times) or times[j] != tau_s:
            return None
        return {t: float(levels[j]) for t, levels in self.level_energy_wh.items()}


def _level_energies(robots, times_s: np.ndarray) -> tuple[dict, dict]:
    level, final = {}, {}
    for r in robots:
        clipped = np.clip(times_s, 0.0, r.duration_s)  # unreached levels (inf) take the final energy
        on_curve = np.interp(clipped, r.energy_t_s, r.energy_wh) if len(r.energy_t_s) else np.zeros(len(times_s))
        e = np.where(times_s >= r.duration_s, r.final_energy_wh, on_curve)
        level[r.robot_type] = np.maximum(level[r.robot_type], e) if r.robot_type in level else e
        final[r.robot_type] = max(final.get(r.robot_type, 0.0), r.final_energy_wh)
    return {t: v.astype(np.float32) for t, v in level.items()}, final


def _has_targets(evaluation: Evaluation | None) -> bool:
    return evaluation is not None and np.asarray(evaluation.exposure).size > 0


def _coarsened(robot: RobotRun) -> RobotRun:
    """``robot`` with its float32 curve re-simplified to ``COVERAGE_ONLY_ENERGY_RTOL`` (module docstring)."""
    t_s, e_wh = simplify_energy_curve(robot.energy_t_s.astype(float), robot.energy_wh.astype(float),
                                      rtol=COVERAGE_ONLY_ENERGY_RTOL)
    return RobotRun(robot.robot_type, robot.variant, robot.n_waypoints, robot.duration_s,
                    t_s.astype(np.float32), e_wh.astype(np.float32))


def encode_result(result: RunResult) -> tuple[dict, bytes, bytes, bytes]:
    """(meta, summary blob, exposure blob, energy blob) of a result, as the store keeps it:
    float32 coverage times and energy knots (coverage-only runs: coarse curves), the summary's
    level energies computed from the full-precision float32 knots at the float32 times (module
    docstring)."""
    meta, _ = result.to_record()
    robots = [RobotRun(r.robot_type, r.variant, r.n_waypoints, r.duration_s,
                       np.asarray(r.energy_t_s, np.float32), np.asarray(r.energy_wh, np.float32))
              for r in result.robots]
    body, exposure, info = b"", {}, {}
    ev = result.evaluation
    if ev is not None:
        fractions = np.asarray(ev.coverage_fractions, float)
        times = np.asarray(ev.coverage_times_s, np.float32)
        level, final = _level_energies(robots, times.astype(float))
        info.update(final_coverage=float(ev.final_coverage), types=list(level),
                    final_energy_wh=[final[t] for t in level], n_fractions=len(fractions),
                    regular=bool(np.array_equal(fractions, _regular_fractions(len(fractions)))))
        body = _delta_bytes(np.ascontiguousarray(np.vstack([times, *(level[t] for t in level)]), "<f4"))
        if not info["regular"]:
            body += np.ascontiguousarray(fractions, "<f8").tobytes()
        exposure["exposure_t_s"] = np.asarray(ev.exposure_t_s, float)
        exposure["exposure"] = np.asarray(ev.exposure, float).reshape(-1, len(ev.exposure_t_s))
    if not _has_targets(ev):
        robots = [_coarsened(r) for r in robots]
    energy = {}
    for i, r in enumerate(robots):
        energy[f"energy_t_s.{i}"], energy[f"energy_wh.{i}"] = r.energy_t_s, r.energy_wh
    head = json.dumps(info, separators=(",", ":"), allow_nan=False).encode()
    summary = struct.pack("<I", len(head)) + head + zlib.compress(body, 6)  # zlib checks its own Adler-32
    return meta, summary, pack_arrays(exposure, 9), pack_arrays(energy, 9)


@functools.lru_cache(maxsize=8)
def _regular_fractions(n: int) -> np.ndarray:
    fractions = np.arange(n) / max(n - 1, 1)
    fractions.flags.writeable = False
    return fractions


_NO_EXPOSURE = {"exposure_t_s": np.zeros(0), "exposure": np.zeros((0, 0))}


def _evaluation(info: dict, times: np.ndarray, fractions: np.ndarray | None, exposure_blob: bytes | None):
    exposure = _NO_EXPOSURE if exposure_blob is None else unpack_arrays(exposure_blob)
    return Evaluation(_regular_fractions(info["n_fractions"]) if fractions is None else fractions, times,
                      info["final_coverage"], exposure["exposure_t_s"], exposure["exposure"])


def decode_summary(key: str, status: str, error: str, blob: bytes, exposure_blob: bytes | None) -> RunSummary:
    """A :class:`RunSummary`; without ``exposure_blob`` its evaluation has no targets. One inflate
    of ~20 KB and a cumulative sum (~70 us) plus the exposure's inflate."""
    (n_info,) = struct.unpack_from("<I", blob, 0)
    info = json.loads(blob[4:4 + n_info])
    evaluation, level, final = None, {}, {}
    if "n_fractions" in info:
        n, types = info["n_fractions"], info["types"]
        raw = zlib.decompress(blob[4 + n_info:])
        expected = 4 * n * (1 + len(types)) + (0 if info["regular"] else 8 * n)
        if len(raw) != expected:
            raise ValueError(f"summary of run {key[:12]} has {len(raw)} bytes, its header describes {expected}")
        matrix = _from_delta_bytes(raw, 0, (1 + len(types), n), "<f4")
        fractions = None if info["regular"] else np.frombuffer(raw, "<f8", n, 4 * n * (1 + len(types)))
        level = dict(zip(types, matrix[1:]))
        final = dict(zip(types, info["final_energy_wh"]))
        evaluation = _evaluation(info, matrix[0].astype(float), fractions, exposure_blob)
    return RunSummary(key, status, error, evaluation, level, final)


def _decode_summary_v2(key: str, status: str, error: str, blob: bytes, exposure_blob: bytes | None) -> RunSummary:
    """A schema 2 summary (CRC-32, header, raw float64 times and float32 level energies), read
    only to migrate or salvage a schema 2 store."""
    crc, n_info = struct.unpack_from("<II", blob, 0)
    if zlib.crc32(memoryview(blob)[4:]) != crc:
        raise ValueError(f"summary of run {key[:12]} fails its CRC-32 check")
    info = json.loads(blob[8:8 + n_info])
    evaluation, level, final = None, {}, {}
    if "n_fractions" in info:
        n, offset = info["n_fractions"], 8 + n_info
        times = np.frombuffer(blob, "<f8", n, offset)
        offset += 8 * n
        fractions = None
        if not info["regular"]:
            fractions = np.frombuffer(blob, "<f8", n, offset)
            offset += 8 * n
        for t, e in zip(info["types"], info["final_energy_wh"]):
            level[t] = np.frombuffer(blob, "<f4", n, offset)
            final[t] = e
            offset += 4 * n
        if offset != len(blob):
            raise ValueError(f"summary of run {key[:12]} has {len(blob)} bytes, its header describes {offset}")
        evaluation = _evaluation(info, times, fractions, exposure_blob)
    return RunSummary(key, status, error, evaluation, level, final)


def decode_result(meta: dict, summary: RunSummary, energy_blob: bytes) -> RunResult:
    arrays = unpack_arrays(energy_blob)
    ev = summary.evaluation
    if ev is not None:
        arrays.update(coverage_fractions=ev.coverage_fractions, coverage_times_s=ev.coverage_times_s,
                      exposure_t_s=ev.exposure_t_s, exposure=ev.exposure)
    return RunResult.from_record(meta, arrays)


# --------------------------------------------------------------------------------------------
# Store
# --------------------------------------------------------------------------------------------
def _guarded(method=None, *, decoding: bool = False):
    """SQLite errors (and, for methods that decode records, decoding errors of a damaged blob)
    become one-line StoreErrors; other errors (a bad value to store) pass through."""
    if method is None:
        return functools.partial(_guarded, decoding=decoding)
    damage = (sqlite3.DatabaseError, zlib.error, struct.error, ValueError, KeyError, IndexError) if decoding \
        else (sqlite3.DatabaseError,)

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except StoreError:
            raise
        except sqlite3.OperationalError as exc:
            if "locked" in str(exc) or "busy" in str(exc):
                raise StoreError(f"{self.path}: {exc} (another process holds it too long); try again") from None
            raise StoreError(f"{self.path}: {_one_line(exc)}; {recovery_hint(self.path)}") from None
        except damage as exc:
            raise StoreError(f"{self.path}: damaged store ({type(exc).__name__}: {_one_line(exc)}); "
                             f"{recovery_hint(self.path)}") from None
    return wrapper


def _decoded_record(version: str, key, status, error, meta, summary, exposure, energy) -> RunResult:
    """A schema 2 or 3 record (its runs and curves columns) as the full RunResult."""
    decode = decode_summary if version == SCHEMA_VERSION else _decode_summary_v2
    return decode_result(json.loads(meta), decode(key, status, error, summary, exposure), energy)


def _old_records(db: sqlite3.Connection, version: str, path: Path):
    """(RunResult, spec JSON, written_at) of every record of the renamed ``runs_old`` (and, schema
    2, ``curves_old``) tables, read in batches of keys; a record that does not decode raises
    StoreError with the recovery hint."""
    keys = [k for (k,) in db.execute("SELECT key FROM runs_old").fetchall()]
    if version == "1":
        sql = "SELECT key, meta, arrays, spec, written_at FROM runs_old WHERE key IN ({marks})"
    else:
        sql = ("SELECT r.key, r.status, r.error, r.meta, r.summary, r.exposure, c.energy, c.spec, r.written_at "
               "FROM runs_old r JOIN curves_old c ON c.key = r.key WHERE r.key IN ({marks})")
    for chunk in _chunks(keys, 200):
        for row in db.execute(sql.format(marks=",".join("?" * len(chunk))), chunk).fetchall():
            try:
                if version == "1":
                    key, meta, blob, spec_json, written_at = row
                    result = RunResult.from_record(json.loads(meta), unpack_arrays(blob))
                else:
                    key, status, error, meta, summary, exposure, energy, spec, written_at = row
                    result = _decoded_record(version, key, status, error, meta, summary, exposure, energy)
                    spec_json = zlib.decompress(spec).decode()
            except (zlib.error, struct.error, ValueError, KeyError) as exc:
                raise StoreError(f"{path}: run {row[0][:12]} is damaged ({exc}); {recovery_hint(path)}") from None
            yield result, spec_json, written_at


class ResultStore:
    """A run-result store on one SQLite file (see the module docstring).

    ``readonly=True`` never writes; otherwise the store opens read-only by itself when its
    file or folder is not writable, and a missing file is created by the first write. ``check``
    runs ``PRAGMA quick_check`` on open (O(file size), ~0.05 s per 10 MB). Use as a context
    manager or call :meth:`close`. Methods are O(records touched).
    """

    def __init__(self, path: Path | str | None = None, *, timeout_s: float = 60.0, readonly: bool = False,
                 check: bool = True):
        self.path = Path(path) if path is not None else default_store_path()
        self.timeout_s = timeout_s
        self.readonly = readonly
        self._db: sqlite3.Connection | None = None
        self._writable = False
        for parent in self.path.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise StoreError(f"{parent}: is a regular file, not a folder; pass a folder as --cache")
                break
        if self.path.is_dir():
            raise StoreError(f"{self.path}: is a folder, expected the store file")
        if self.path.exists():
            self._connect(check)

    @classmethod
    def open(cls, cache_dir: Path | str | None = None, *, readonly: bool = False) -> ResultStore:
        """The store under ``cache_dir`` (the CLI's --cache), default ``.cache/milpdesign``."""
        return cls(default_store_path(cache_dir), readonly=readonly)

    # --- opening ---
    def _uri(self, **params) -> str:
        return f"file:{urllib.parse.quote(str(self.path.resolve()))}?{urllib.parse.urlencode(params)}"

    def _connect(self, check: bool) -> None:
        path = self.path
        try:
            with open(path, "rb") as f:
                magic = f.read(len(_SQLITE_MAGIC))
        except OSError as exc:
            raise StoreError(f"{path}: cannot read the store ({exc.strerror})") from None
        if magic and magic != _SQLITE_MAGIC:
            raise StoreError(f"{path}: not a results store (no SQLite header); {recovery_hint(path)}")
        self._writable = (not self.readonly and os.access(path, os.W_OK) and os.access(path.parent, os.W_OK))
        try:
            if self._writable:
                # isolation_level=None: we issue BEGIN/COMMIT ourselves, one transaction per run.
                self._db = sqlite3.connect(self._uri(mode="rw"), uri=True, timeout=self.timeout_s,
                                           isolation_level=None)
                _use_wal(self._db)
            else:
                self._db = self._connect_readonly()
            stamp = _file_stamp(path)
            if check and stamp not in _QUICK_CHECKED:
                problem = self._db.execute("PRAGMA quick_check(1)").fetchone()[0]
                if problem != "ok":
                    raise StoreError(f"{path}: damaged store ({_one_line(problem)}); {recovery_hint(path)}")
                _QUICK_CHECKED.add(stamp)
            tables = {name for (name,) in self._db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            version = None
            if "store_info" in tables:
                row = self._db.execute("SELECT value FROM store_info WHERE name = 'schema_version'").fetchone()
                version = row[0] if row else None
        except sqlite3.OperationalError as exc:
            self.close()
            if "locked" in str(exc) or "busy" in str(exc):  # another process's transaction, not damage
                raise StoreError(f"{path}: busy ({_one_line(exc)}): another process holds the store; retry") from None
            raise StoreError(f"{path}: damaged store ({_one_line(exc)}); {recovery_hint(path)}") from None
        except sqlite3.DatabaseError as exc:
            self.close()
            raise StoreError(f"{path}: damaged store ({_one_line(exc)}); {recovery_hint(path)}") from None
        if version is None and not tables - {"store_info"}:
            if self._writable:  # an empty file (or one whose creation was interrupted)
                self._create_schema()
            return
        if version == SCHEMA_VERSION:
            return
        if version in ("1", "2"):
            if not self._writable:
                self.close()
                raise StoreError(f"{path}: store schema {version} (older); open it once from a writable folder (e.g. "
                                 f"`milpdesign simulate STUDY --cache {path.parent}`) to migrate it in place")
            self._migrate(version)
            return
        self.close()
        raise StoreError(f"{path}: unsupported store schema {version!r} (this code reads {SCHEMA_VERSION}); "
                         f"use another --cache folder, or delete {path} and re-simulate")

    def _connect_readonly(self) -> sqlite3.Connection:
        return _open_readonly(self.path, self.timeout_s)

    def _create_schema(self) -> None:
        """Tables and version in one transaction: a concurrent opener sees all or nothing."""
        self._db.executescript(f"BEGIN IMMEDIATE; {_SCHEMA} INSERT OR IGNORE INTO store_info "
                               f"VALUES ('schema_version', '{SCHEMA_VERSION}'); COMMIT;")

    def _writer(self) -> sqlite3.Connection:
        """The connection for writing, creating the store (and its folders) on first use."""
        if self._db is not None and self._writable:
            return self._db
        if self.readonly or self._db is not None:
            raise StoreError(f"{self.path}: the store is read-only here (file or folder not writable); "
                             f"pass a writable --cache folder")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            raise StoreError(f"{self.path.parent}: is a regular file, not a folder; pass a folder as --cache") from None
        except OSError as exc:
            raise StoreError(f"{self.path.parent}: cannot create the store folder ({exc.strerror})") from None
        if not os.access(self.path.parent, os.W_OK):
            raise StoreError(f"{self.path.parent}: folder not writable; pass a writable --cache folder")
        self._db = sqlite3.connect(self._uri(mode="rwc"), uri=True, timeout=self.timeout_s, isolation_level=None)
        _use_wal(self._db)
        self._writable = True
        self._create_schema()
        return self._db

    def _migrate(self, version: str) -> None:
        """Schema 1 or 2 -> current, in place, in one transaction (an interruption leaves the old
        schema), then VACUUM to return the freed pages. Every record is decoded by its schema's
        reader and encoded anew, exactly as a fresh run would be (~7 ms per run)."""
        db = self._db
        print(f"{self.path}: migrating store schema {version} to {SCHEMA_VERSION} ...", file=sys.stderr)
        db.execute("BEGIN IMMEDIATE")
        try:
            db.execute("ALTER TABLE runs RENAME TO runs_old")
            if version == "2":
                db.execute("ALTER TABLE curves RENAME TO curves_old")
            for statement in _SCHEMA.split(";"):
                if statement.strip():
                    db.execute(statement)
            n = 0
            for result, spec_json, written_at in _old_records(db, version, self.path):
                self._insert(result, spec_json, written_at)
                n += 1
            db.execute("DROP TABLE runs_old")
            if version == "2":
                db.execute("DROP TABLE curves_old")
            db.execute("INSERT OR REPLACE INTO store_info VALUES ('schema_version', ?)", (SCHEMA_VERSION,))
        except BaseException:
            db.execute("ROLLBACK")
            raise
        db.execute("COMMIT")
        db.execute("VACUUM")
        print(f"{self.path}: migrated {n} runs from store schema {version} to {SCHEMA_VERSION}", file=sys.stderr)

    def close(self) -> None:
        if self._db is not None:
            self._db.close()
            self._db = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _rows(self, sql: str, keys: Iterable[str] | None = None, params: tuple = ()):
        """Rows of ``sql`` (which ends in ``IN ({marks})`` when ``keys`` is given), chunked."""
        if self._db is None:
            return
        if keys is None:
            yield from self._db.execute(sql, params)
            return
        for chunk in _chunks(list(keys)):
            yield from self._db.execute(sql.format(marks=",".join("?" * len(chunk))), (*params, *chunk))

    # --- writing ---
    def _insert(self, result: RunResult, spec_json: str, written_at: float) -> None:
        meta, summary, exposure, energy = encode_result(result)
        final = None if result.evaluation is None else float(result.evaluation.final_coverage)
        self._insert_row((result.key, result.status, result.error, result.planner, result.map_name,
                          len(result.robots), final, float(result.cpu_s), float(result.total_s), written_at,
                          json.dumps(meta, allow_nan=False), summary, exposure),
                         zlib.compress(spec_json.encode(), 9), energy)

    def _insert_row(self, row: tuple, spec_blob: bytes, energy: bytes) -> None:
        """One record as stored (``row``: the runs columns in ``_RUN_COLUMNS`` order), dropping its claim."""
        self._db.execute(f"INSERT OR REPLACE INTO runs ({_RUN_COLUMNS}) VALUES ({','.join('?' * len(row))})", row)
        self._db.execute("INSERT OR REPLACE INTO curves VALUES (?, ?, ?)", (row[0], spec_blob, energy))
        self._db.execute("DELETE FROM claims WHERE key = ?", (row[0],))

    @_guarded
    def put(self, result: RunResult, spec: RunSpec | None = None) -> None:
        """Commit one run, replacing any earlier record with the same key (a retried failure),
        and drop its claim."""
        db = self._writer()
        db.execute("BEGIN IMMEDIATE")
        try:
            self._insert(result, spec.canonical_json() if spec is not None else "", time.time())
        except BaseException:
            db.execute("ROLLBACK")
            raise
        db.execute("COMMIT")

    # --- claims (several writers) ---
    def _finished(self, db: sqlite3.Connection, chunk: list, retry_before: float | None) -> set:
        return {k for k, status, written in db.execute(
                f"SELECT key, status, written_at FROM runs WHERE key IN ({','.join('?' * len(chunk))})", chunk)
                if not (retry_before is not None and status == "failed" and written < retry_before)}

    @_guarded
    def finished(self, keys: Iterable[str], *, retry_before: float | None = None) -> set:
        """The keys with a record, not counting failures written before ``retry_before``."""
        if self._db is None:
            return set()
        return set().union(*(self._finished(self._db, chunk, retry_before) for chunk in _chunks(list(keys))))

    @_guarded
    def claim(self, keys: Iterable[str], owner: str, *, lease_s: float, limit: int,
              retry_before: float | None = None) -> list[str]:
        """Claim up to ``limit`` of ``keys`` for ``owner`` (in the given order) and return them.

        A key is claimable when it is not :meth:`finished` and has no live claim of another
        owner (lease not expired, and for an owner on this host, its process alive). One
        transaction.
        """
        db = self._writer()
        now = time.time()
        taken = []
        db.execute("BEGIN IMMEDIATE")
        try:
            for chunk in _chunks(list(keys)):
                done = self._finished(db, chunk, retry_before)
                held = {k for k, holder in db.execute(
                    f"SELECT key, owner FROM claims WHERE key IN ({','.join('?' * len(chunk))}) AND owner != ? "
                    f"AND expires_at > ?", (*chunk, owner, now)) if owner_alive(holder)}
                taken.extend(k for k in chunk if k not in done and k not in held)
                if len(taken) >= limit:
                    break
            taken = taken[:limit]
            db.executemany("INSERT OR REPLACE INTO claims VALUES (?, ?, ?)",
                           [(k, owner, now + lease_s) for k in taken])
        except BaseException:
            db.execute("ROLLBACK")
            raise
        db.execute("COMMIT")
        return taken

    @_guarded
    def renew_claims(self, owner: str, lease_s: float) -> None:
        self._writer().execute("UPDATE claims SET expires_at = ? WHERE owner = ?", (time.time() + lease_s, owner))

    @_guarded
    def release_claims(self, owner: str) -> None:
        if self._db is not None and self._writable:
            self._db.execute("DELETE FROM claims WHERE owner = ?", (owner,))

    @_guarded
    def live_claims(self, keys: Iterable[str], owner: str) -> set:
        """The keys claimed by another owner whose lease has not expired."""
        return {k for (k,) in self._rows("SELECT key FROM claims WHERE owner != ? AND expires_at > ? "
                                         "AND key IN ({marks})", keys, (owner, time.time()))}

    # --- reading ---
    @_guarded
    def __len__(self) -> int:
        return next(self._rows("SELECT COUNT(*) FROM runs"), (0,))[0]

    @_guarded
    def __contains__(self, key: str) -> bool:
        return any(True for _ in self._rows("SELECT 1 FROM runs WHERE key IN ({marks})", [key]))

    @_guarded
    def statuses(self, keys: Iterable[str] | None = None) -> dict:
        """key -> status for the given keys that are stored (all records when ``keys`` is None)."""
        if keys is None:
            return dict(self._rows("SELECT key, status FROM runs"))
        return dict(self._rows("SELECT key, status FROM runs WHERE key IN ({marks})", keys))

    def get(self, key: str) -> RunResult | None:
        return self.get_many([key]).get(key)

    @_guarded(decoding=True)
    def summaries(self, keys: Iterable[str], *, exposure: bool = True) -> dict:
        """key -> :class:`RunSummary` for the given keys that are stored (no energy curve read;
        ``exposure=False``: no detection data either, for coverage-only queries). Summaries of
        successful runs decoded earlier in this process are reused (``_DECODED``)."""
        keys = list(keys)
        where = str(self.path.resolve())
        out = {k: hit for k in keys if (hit := _DECODED.get((where, k, exposure))) is not None}
        column = "exposure" if exposure else "NULL"
        for key, status, error, blob, exposure_blob in self._rows(
                f"SELECT key, status, error, summary, {column} FROM runs WHERE key IN ({{marks}})",
                [k for k in keys if k not in out]):
            out[key] = decode_summary(key, status, error, blob, exposure_blob)
            if status == "ok":
                if len(_DECODED) >= _DECODED_MAX:
                    _DECODED.clear()
                _DECODED[(where, key, exposure)] = out[key]
        return out

    @_guarded(decoding=True)
    def get_many(self, keys: Iterable[str]) -> dict:
        """key -> full RunResult (energy curves included) for the given keys that are stored."""
        out = {}
        for key, status, error, meta, summary, exposure, energy in self._rows(
                "SELECT r.key, r.status, r.error, r.meta, r.summary, r.exposure, c.energy FROM runs r "
                "JOIN curves c ON c.key = r.key WHERE r.key IN ({marks})", keys):
            out[key] = _decoded_record(SCHEMA_VERSION, key, status, error, meta, summary, exposure, energy)
        return out

    @_guarded
    def cpu_seconds(self, keys: Iterable[str]) -> float:
        """Process CPU seconds of the given stored runs (a column: no record decoded)."""
        return float(sum(cpu for (cpu,) in self._rows("SELECT cpu_s FROM runs WHERE key IN ({marks})", keys)))

    @_guarded(decoding=True)
    def run_stats(self, keys: Iterable[str]) -> dict:
        """key -> (process CPU seconds, elapsed seconds per stage) of the given stored runs."""
        return {key: (cpu, json.loads(meta)["runtimes_s"]) for key, cpu, meta in self._rows(
            "SELECT key, cpu_s, meta FROM runs WHERE key IN ({marks})", keys)}

    @_guarded(decoding=True)
    def spec_json(self, key: str) -> str | None:
        row = next(self._rows("SELECT spec FROM curves WHERE key IN ({marks})", [key]), None)
        return None if row is None else zlib.decompress(row[0]).decode()

    @_guarded
    def failures(self) -> dict:
        """key -> error of every failed record."""
        return dict(self._rows("SELECT key, error FROM runs WHERE status = 'failed'"))

    def integrity_ok(self) -> bool:
        return self._db is None or self._db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def new_owner() -> str:
    """A claim owner id: ``host:pid:random``."""
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


def owner_alive(owner: str) -> bool:
    """False when ``owner`` is a process of this host that no longer exists (its claims need not
    wait for their lease to expire); True otherwise, including owners on other hosts."""
    host, _, rest = owner.partition(":")
    pid = rest.partition(":")[0]
    if host != socket.gethostname() or not pid.isdigit():
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def _open_readonly(path: Path, timeout_s: float) -> sqlite3.Connection:
    """``mode=ro`` when SQLite can share the file (WAL needs the -shm file or a writable folder),
    else ``immutable=1`` (no locking, WAL not read: the file must not change while we read it)."""
    uri = f"file:{urllib.parse.quote(str(path.resolve()))}?mode=ro"
    for suffix in ("", "&immutable=1"):
        db = sqlite3.connect(uri + suffix, uri=True, timeout=timeout_s, isolation_level=None)
        try:
            db.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
            return db
        except sqlite3.OperationalError:
            db.close()
    raise sqlite3.OperationalError("unable to open the store read-only")


def _chunks(items: list, size: int = 500):
    """SQLite bounds the number of ``?`` parameters per statement."""
    for i in range(0, len(items), size):
        yield items[i:i + size]


# --------------------------------------------------------------------------------------------
# Check and salvage
# --------------------------------------------------------------------------------------------
def check_store(path: Path | str) -> str:
    """A one-line report on the store at ``path`` after a full ``PRAGMA integrity_check`` and a
    decode of every record; raises StoreError (one line, with the recovery command) otherwise.
    Read-only. O(file size)."""
    path = Path(path)
    with ResultStore(path, readonly=True) as store:
        if store._db is None:
            raise StoreError(f"{path}: no results store here; run `milpdesign simulate STUDY` first")
        problem = store._db.execute("PRAGMA integrity_check(1)").fetchone()[0]
        if problem != "ok":
            raise StoreError(f"{path}: damaged store ({_one_line(problem)}); {recovery_hint(path)}")
        statuses = store.statuses()
        keys = list(statuses)
        for chunk in _chunks(keys, 200):
            decoded = store.get_many(chunk)
            if len(decoded) != len(chunk):
                lost = next(k for k in chunk if k not in decoded)
                raise StoreError(f"{path}: run {lost[:12]} has no energy curves; {recovery_hint(path)}")
        n_failed = sum(1 for s in statuses.values() if s == "failed")
    size = sum(f.stat().st_size for f in path.parent.glob(path.name + "*"))
    return (f"{path}: ok: schema {SCHEMA_VERSION}, {len(keys)} runs ({len(keys) - n_failed} ok, {n_failed} failed), "
            f"{size / 1e6:.1f} MB ({size / max(len(keys), 1) / 1e3:.1f} KB per run); every record decodes")


def _read_rows(db: sqlite3.Connection, sql: str, upper: int, batch: int = 64):
    """(rowid, row) of ``sql`` (which selects ``rowid, ...`` with ``rowid BETWEEN ? AND ?``) for rowids
    1..upper, skipping what SQLite cannot read; the count of rowids that raised comes last."""
    unreadable = 0
    for low in range(1, upper + 1, batch):
        try:
            rows = db.execute(sql, (low, low + batch - 1)).fetchall()
        except sqlite3.DatabaseError:
            rows = []
            for rowid in range(low, low + batch):
                try:
                    rows.extend(db.execute(sql, (rowid, rowid)).fetchall())
                except sqlite3.DatabaseError:
                    unreadable += 1
        yield from rows
    yield unreadable


def salvage(src: Path | str, out: Path | str) -> tuple[int, int]:
    """Copy every readable run of the (possibly damaged, schema 1, 2 or 3) store file ``src`` into
    a new store file ``out``; returns (copied, lost). A record is lost when SQLite cannot read it
    or it does not decode (a damaged blob). ``src`` is only read. O(file size)."""
    src, out = Path(src), Path(out)
    if out.exists():
        raise StoreError(f"{out}: already exists; salvage writes a new store, pass an empty --out folder")
    with tempfile.TemporaryDirectory(prefix="salvage-") as scratch:
        copy = Path(scratch) / src.name
        _padded_copy(src, copy)
        try:
            db = _open_readonly(copy, timeout_s=5.0)
            columns = {row[1] for row in db.execute("PRAGMA table_info(runs)")}
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{src}: nothing to salvage ({_one_line(exc)}); delete it and re-simulate") from None
        try:
            return _salvage_rows(db, columns, src, out)
        finally:
            db.close()


def _padded_copy(src: Path, copy: Path) -> None:
    """Copy the store file (and its WAL) so SQLite may read it freely; a file shorter than its
    header's page count (truncated) is padded with zero pages, so that the schema and every
    intact page stay readable (SQLite refuses the whole file otherwise)."""
    shutil.copyfile(src, copy)
    wal = src.with_name(src.name + "-wal")
    if wal.exists():
        shutil.copyfile(wal, copy.with_name(copy.name + "-wal"))
    with open(copy, "rb") as f:
        head = f.read(100)
    if len(head) == 100 and head.startswith(_SQLITE_MAGIC):
        (page_size,), (n_pages,) = struct.unpack(">H", head[16:18]), struct.unpack(">I", head[28:32])
        expected = (65536 if page_size == 1 else page_size) * n_pages
        if copy.stat().st_size < expected:
            with open(copy, "r+b") as f:
                f.truncate(expected)


def _salvage_rows(db: sqlite3.Connection, columns: set, src: Path, out: Path) -> tuple[int, int]:
    if not columns:
        raise StoreError(f"{src}: nothing to salvage (no runs table left); delete it and re-simulate")
    try:
        upper = db.execute("SELECT max(rowid) FROM runs").fetchone()[0] or 0
    except sqlite3.DatabaseError:
        upper = max(1, src.stat().st_size // 512)  # a record takes well over 512 bytes
    v1 = "arrays" in columns
    if v1:
        sql = "SELECT rowid, key, meta, arrays, spec, written_at FROM runs WHERE rowid BETWEEN ? AND ?"
        version = "1"
    else:
        sql = (f"SELECT rowid, {_RUN_COLUMNS} FROM runs WHERE rowid BETWEEN ? AND ?")
        try:
            version = db.execute("SELECT value FROM store_info WHERE name = 'schema_version'").fetchone()[0]
        except (sqlite3.DatabaseError, TypeError):
            version = SCHEMA_VERSION
    curves = {}
    if not v1:  # by rowid too: the key index may be what the damage hit
        try:
            n_curves = db.execute("SELECT max(rowid) FROM curves").fetchone()[0] or 0
        except sqlite3.DatabaseError:
            n_curves = upper
        for item in _read_rows(db, "SELECT rowid, key, spec, energy FROM curves WHERE rowid BETWEEN ? AND ?",
                               n_curves):
            if not isinstance(item, int):
                curves[item[1]] = item[2:]
    copied = lost = 0
    with ResultStore(out) as dest:
        db_out = dest._writer()
        db_out.execute("BEGIN IMMEDIATE")
        for item in _read_rows(db, sql, upper):
            if isinstance(item, int):
                lost += item
                continue
            try:
                if v1:
                    _, key, meta, blob, spec_json, written_at = item
                    result = RunResult.from_record(json.loads(meta), unpack_arrays(blob))
                else:
                    key, status, error, written_at, meta, summary, exposure = (*item[1:4], *item[10:14])
                    spec_blob, energy = curves[key]
                    result = _decoded_record(version, key, status, error, meta, summary, exposure, energy)
                    spec_json = zlib.decompress(spec_blob).decode()
                if result.key != key:
                    raise ValueError("key mismatch")
            except (sqlite3.DatabaseError, zlib.error, struct.error, ValueError, KeyError, TypeError, IndexError):
                lost += 1
                continue
            if version == SCHEMA_VERSION:  # verbatim: re-encoding would coarsen the curves again
                dest._insert_row(item[1:], spec_blob, energy)
            else:
                dest._insert(result, spec_json, written_at)
            copied += 1
        db_out.execute("COMMIT")
    return copied, lost
