"""The results store: one SQLite file, one record per simulated run, keyed by the run's hash
(:class:`ResultStore`: opening and its checks, the schema and its migration, writing, the claims of
several writers, reading). Records are encoded by :mod:`simulation.store.codec`.

Durability. The database runs in WAL mode with ``synchronous=FULL``; each finished run is written
in its own transaction, so a run is either entirely in the store or absent. Killing a writer
(even SIGKILL) mid-batch loses only runs that had not committed yet, never a committed one, and
cannot leave a half-written record or a duplicate (the key is the primary key).

Integrity. Opening checks the file (``PRAGMA quick_check`` and the schema version) and a damaged
or foreign store raises :class:`~simulation.errors.StoreError` with one line telling how to
recover, and so does a store file (or one SQLite keeps beside it) that is not a regular file inside
its folder (:mod:`simulation.store.files`) (:func:`~simulation.store.integrity.salvage` copies
every readable record into a new store). A store verified once is not checked again while its
files are unchanged (see :mod:`simulation.store.verified` and
:mod:`simulation.store.integrity`). A store in a folder that is not writable opens read-only
(SQLite ``mode=ro``, else ``immutable=1``); a missing store reads as empty and is created only by
the first write, so read-only commands never create one.

Schema 3 (tables)::

    runs     key TEXT PRIMARY KEY (RunSpec.key), status "ok" | "failed", error, planner, map_name,
             n_robots, final_coverage, cpu_s, total_s, written_at (unix time of the commit),
             meta TEXT (JSON: RunResult.to_record()[0]), summary BLOB and exposure BLOB (codec)
    curves   key, spec BLOB (zlib of RunSpec.canonical_json()), energy BLOB (per-robot curves)
    claims   key, owner, expires_at (unix time)  (leases)
    store_info  name -> value ('schema_version' = '3')

Older stores (schema 1: every array float64 in one blob per run, ~100 KB per Case Study I run;
schema 2: raw float64 summaries and full-precision curves for every run, ~48 KB) are migrated in
place by the first writable open (O(runs); a migrated record equals a freshly simulated one);
read-only, they are refused with one line.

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
import os
import sqlite3
import struct
import sys
import time
import urllib.parse
import zlib
from collections.abc import Iterable
from pathlib import Path

from simulation.errors import StoreError
from simulation.run import RunResult, RunSpec
from simulation.store.codec import (
    SCHEMA_VERSION,
    RunSummary,
    _decoded_record,
    decode_summary,
    encode_result,
    unpack_arrays,
    without_exposure,
)
from simulation.store.files import check_store_files, read_bounded
from simulation.store.leases import owner_alive
from simulation.store.verified import store_state, verified_runs

DEFAULT_CACHE_DIR = Path(".cache") / "milpdesign"  # relative to the working folder (milpdesign adds $MILPDESIGN_CACHE)
STORE_FILENAME = "results.sqlite"
_SQLITE_MAGIC = b"SQLite format 3\x00"

# Stores this process has quick-checked, by store_state: a command opening the same unchanged file
# several times (simulate, tables, report) pays the O(file size) check once.
_QUICK_CHECKED: set[tuple] = set()
# Decoded summaries of successful runs, by (store path, key, with exposure): a command reads the same
# runs for several tables (the coverage re-queries, the dual query). A key is a content hash of the
# run and a successful record is never rewritten, so an entry cannot go stale. ~25 KB each.
_DECODED: dict[tuple, RunSummary] = {}
_DECODED_MAX = 8192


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
    runs ``PRAGMA quick_check`` on open (O(file size)). Use as a context
    manager or call :meth:`close`. Methods are O(records touched).
    """

    def __init__(self, path: Path | str | None = None, *, timeout_s: float = 60.0, readonly: bool = False,
                 check: bool = True):
        self.path = Path(path) if path is not None else default_store_path()
        self.timeout_s = timeout_s
        self.readonly = readonly
        self._db: sqlite3.Connection | None = None
        self._writable = False
        self._identity: tuple | None = None  # (device, inode) of the file the connection writes
        for parent in self.path.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise StoreError(f"{parent}: is a regular file, not a folder; pass a folder as --cache")
                break
        if self.path.is_dir():
            raise StoreError(f"{self.path}: is a folder, expected the store file")
        check_store_files(self.path)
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
        magic = (read_bounded(path, len(_SQLITE_MAGIC)) or b"")[:len(_SQLITE_MAGIC)]
        if magic and magic != _SQLITE_MAGIC:
            raise StoreError(f"{path}: not a results store (no SQLite header); {recovery_hint(path)}")
        self._writable = (not self.readonly and os.access(path, os.W_OK) and os.access(path.parent, os.W_OK))
        self._identity = _identity(path)
        try:
            if self._writable:
                # isolation_level=None: we issue BEGIN/COMMIT ourselves, one transaction per run.
                self._db = sqlite3.connect(self._uri(mode="rw"), uri=True, timeout=self.timeout_s,
                                           isolation_level=None)
                _use_wal(self._db)
            else:
                self._db = self._connect_readonly()
            state = store_state(path)
            if check and state not in _QUICK_CHECKED and verified_runs(path, state) is None:
                problem = self._db.execute("PRAGMA quick_check(1)").fetchone()[0]
                if problem != "ok":
                    raise StoreError(f"{path}: damaged store ({_one_line(problem)}); {recovery_hint(path)}")
                _QUICK_CHECKED.add(state)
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
        """The connection for writing, creating the store (and its folders) on first use. Every
        write first checks that the file at ``path`` is still the one the connection writes (same
        device and inode): SQLite would go on committing into a deleted or replaced file, and the
        runs would be lost with nothing said."""
        if self._db is not None and self._writable:
            if _identity(self.path) != self._identity:
                raise StoreError(f"{self.path}: the store file was deleted or replaced while this command was writing "
                                 "to it; the runs finished since are not stored: re-run the command to simulate them")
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
        check_store_files(self.path)  # what SQLite is about to create or open, as it is now
        self._db = sqlite3.connect(self._uri(mode="rwc"), uri=True, timeout=self.timeout_s, isolation_level=None)
        _use_wal(self._db)
        self._writable = True
        self._identity = _identity(self.path)
        self._create_schema()
        return self._db

    def _migrate(self, version: str) -> None:
        """Schema 1 or 2 -> current, in place, in one transaction (an interruption leaves the old
        schema), then VACUUM to return the freed pages. Every record is decoded by its schema's
        reader and encoded anew, exactly as a fresh run would be; O(runs)."""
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
        successful runs decoded earlier in this process are reused (``_DECODED``; a lean request is
        also answered from a summary decoded with exposure, e.g. by the check before a batch)."""
        keys = list(keys)
        where = str(self.path.resolve())
        out = {k: hit for k in keys if (hit := _DECODED.get((where, k, exposure))) is not None}
        if not exposure:
            for k in keys:
                if k not in out and (full := _DECODED.get((where, k, True))) is not None:
                    out[k] = without_exposure(full)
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

    def undecodable(self, keys: Iterable[str]) -> dict:
        """key -> why, for the given stored runs whose summary does not decode (a damaged record:
        what ``milpdesign store check`` finds). Decodes in batches, one by one only in a batch that
        fails; the decoded summaries are cached for the queries that follow."""
        keys, bad = list(keys), {}
        for chunk in _chunks(keys, 200):
            try:
                self.summaries(chunk)
                continue
            except StoreError:
                pass
            for key in chunk:
                try:
                    self.summaries([key])
                except StoreError as exc:
                    bad[key] = str(exc).split("(", 1)[-1].split(")", 1)[0]
        return bad

    def integrity_ok(self) -> bool:
        return self._db is None or self._db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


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


def _identity(path: Path) -> tuple | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino)


def _chunks(items: list, size: int = 500):
    """SQLite bounds the number of ``?`` parameters per statement."""
    for i in range(0, len(items), size):
        yield items[i:i + size]
