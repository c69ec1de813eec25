"""The results store: one SQLite file, one record per simulated run, keyed by the run's hash.

Durability. The database runs in WAL mode with ``synchronous=FULL``; each finished run is written
by one ``INSERT OR REPLACE`` in its own transaction, so a run is either entirely in the store or
absent. Killing the writer (even SIGKILL) mid-batch loses only runs that had not committed yet,
never a committed one, and cannot leave a half-written record or a duplicate (the key is the
primary key). Only one process writes (the tabulation's main process); readers may open the same
file concurrently.

Record format (table ``runs``)::

    key         TEXT PRIMARY KEY   RunSpec.key (sha256 hex)
    status      TEXT               "ok" | "failed"
    error       TEXT               last traceback line of a failed run, "" otherwise
    planner     TEXT, map_name TEXT, n_robots INTEGER     for inspection with the sqlite3 shell
    spec        TEXT               RunSpec.canonical_json() (what was simulated)
    meta        TEXT               JSON: RunResult.to_record()[0] (scalars, runtimes, notes)
    arrays      BLOB               the float64 arrays of RunResult.to_record()[1], packed below
    total_s     REAL               run seconds
    written_at  REAL               unix time of the commit

``arrays`` packing: 4-byte little-endian header length, a JSON header ``[[name, shape], ...]``,
then zlib (level 6) of the concatenated arrays after a byte shuffle (byte k of every float64
together), which compresses smooth curves ~2-4x better than raw bytes.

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

import json
import sqlite3
import struct
import time
import zlib
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from simulation.run import RunResult, RunSpec

DEFAULT_CACHE_DIR = Path(".cache") / "milpdesign"  # relative to the working folder (milpdesign adds $MILPDESIGN_CACHE)
STORE_FILENAME = "results.sqlite"
SCHEMA_VERSION = "1"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    key        TEXT PRIMARY KEY,
    status     TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
    error      TEXT NOT NULL DEFAULT '',
    planner    TEXT NOT NULL,
    map_name   TEXT NOT NULL,
    n_robots   INTEGER NOT NULL,
    spec       TEXT NOT NULL,
    meta       TEXT NOT NULL,
    arrays     BLOB NOT NULL,
    total_s    REAL NOT NULL,
    written_at REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS store_info (name TEXT PRIMARY KEY, value TEXT NOT NULL);
"""


def default_store_path(cache_dir: Path | str | None = None) -> Path:
    """``<cache_dir>/results.sqlite``; ``cache_dir`` defaults to ``./.cache/milpdesign``."""
    return Path(cache_dir if cache_dir is not None else DEFAULT_CACHE_DIR) / STORE_FILENAME


# --------------------------------------------------------------------------------------------
# Array packing
# --------------------------------------------------------------------------------------------
def pack_arrays(arrays: dict) -> bytes:
    """Named float64 arrays -> bytes (see the module docstring). O(total size)."""
    header, parts = [], []
    for name, a in arrays.items():
        a = np.ascontiguousarray(a, dtype="<f8")
        header.append([name, list(a.shape)])
        parts.append(a.reshape(-1))
    flat = np.concatenate(parts) if parts else np.zeros(0, "<f8")
    shuffled = flat.view(np.uint8).reshape(-1, 8).T.tobytes()
    head = json.dumps(header, separators=(",", ":")).encode()
    return struct.pack("<I", len(head)) + head + zlib.compress(shuffled, 6)


def unpack_arrays(blob: bytes) -> dict:
    """Inverse of :func:`pack_arrays`; arrays come back bit-identical."""
    (n_head,) = struct.unpack_from("<I", blob, 0)
    header = json.loads(blob[4:4 + n_head])
    raw = np.frombuffer(zlib.decompress(blob[4 + n_head:]), np.uint8)
    flat = raw.reshape(8, -1).T.copy().view("<f8").reshape(-1)
    arrays, offset = {}, 0
    for name, shape in header:
        size = int(np.prod(shape)) if shape else 1
        arrays[name] = flat[offset:offset + size].reshape(shape)  # views of one fresh buffer
        offset += size
    return arrays


# --------------------------------------------------------------------------------------------
# Store
# --------------------------------------------------------------------------------------------
class ResultStore:
    """A run-result store on one SQLite file (created with its folders when missing).

    Use as a context manager or call :meth:`close`. All methods are O(records touched).
    """

    def __init__(self, path: Path | str | None = None, *, timeout_s: float = 60.0):
        self.path = Path(path) if path is not None else default_store_path()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # isolation_level=None: we issue BEGIN/COMMIT ourselves, one transaction per run.
        self._db = sqlite3.connect(self.path, timeout=timeout_s, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        self._db.executescript(_SCHEMA)
        version = self._db.execute("SELECT value FROM store_info WHERE name = 'schema_version'").fetchone()
        if version is None:
            self._db.execute("INSERT OR IGNORE INTO store_info VALUES ('schema_version', ?)", (SCHEMA_VERSION,))
        elif version[0] != SCHEMA_VERSION:
            raise ValueError(f"{self.path}: store schema {version[0]}, this code reads {SCHEMA_VERSION}")

    @classmethod
    def open(cls, cache_dir: Path | str | None = None) -> ResultStore:
        """The store under ``cache_dir`` (the CLI's --cache), default ``.cache/milpdesign``."""
        return cls(default_store_path(cache_dir))

    def close(self) -> None:
        self._db.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- writing (single writer) ---
    def put(self, result: RunResult, spec: RunSpec | None = None) -> None:
        """Commit one run, replacing any earlier record with the same key (a retried failure)."""
        meta, arrays = result.to_record()
        row = (result.key, result.status, result.error, result.planner, result.map_name, len(result.robots),
               spec.canonical_json() if spec is not None else "", json.dumps(meta, allow_nan=False),
               pack_arrays(arrays), float(result.total_s), time.time())
        self._db.execute("BEGIN IMMEDIATE")
        try:
            self._db.execute("INSERT OR REPLACE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", row)
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    # --- reading ---
    def __len__(self) -> int:
        return self._db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]

    def __contains__(self, key: str) -> bool:
        return self._db.execute("SELECT 1 FROM runs WHERE key = ?", (key,)).fetchone() is not None

    def statuses(self, keys: Iterable[str] | None = None) -> dict:
        """key -> status for the given keys that are stored (all records when ``keys`` is None)."""
        if keys is None:
            return dict(self._db.execute("SELECT key, status FROM runs"))
        out = {}
        for chunk in _chunks(list(keys)):
            marks = ",".join("?" * len(chunk))
            out.update(self._db.execute(f"SELECT key, status FROM runs WHERE key IN ({marks})", chunk))
        return out

    def get(self, key: str) -> RunResult | None:
        return self.get_many([key]).get(key)

    def get_many(self, keys: Iterable[str]) -> dict:
        """key -> RunResult for the given keys that are stored. ~0.1-1 ms per record."""
        out = {}
        for chunk in _chunks(list(keys)):
            marks = ",".join("?" * len(chunk))
            for key, meta, blob in self._db.execute(
                    f"SELECT key, meta, arrays FROM runs WHERE key IN ({marks})", chunk):
                out[key] = RunResult.from_record(json.loads(meta), unpack_arrays(blob))
        return out

    def cpu_seconds(self, keys: Iterable[str]) -> float:
        """Process CPU seconds of the given stored runs, read from their metadata only (no arrays)."""
        total = 0.0
        for chunk in _chunks(list(keys)):
            marks = ",".join("?" * len(chunk))
            for (meta,) in self._db.execute(f"SELECT meta FROM runs WHERE key IN ({marks})", chunk):
                total += json.loads(meta).get("cpu_s", 0.0)
        return total

    def spec_json(self, key: str) -> str | None:
        row = self._db.execute("SELECT spec FROM runs WHERE key = ?", (key,)).fetchone()
        return None if row is None else row[0]

    def failures(self) -> dict:
        """key -> error of every failed record."""
        return dict(self._db.execute("SELECT key, error FROM runs WHERE status = 'failed'"))

    def integrity_ok(self) -> bool:
        return self._db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def _chunks(items: list, size: int = 500):
    """SQLite bounds the number of ``?`` parameters per statement."""
    for i in range(0, len(items), size):
        yield items[i:i + size]
