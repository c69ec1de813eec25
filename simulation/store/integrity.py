"""Check and salvage of a store file: :func:`check_store` runs a full ``PRAGMA integrity_check``
and decodes every record (read-only); :func:`verify_runs` checks that the stored runs a batch needs
decode, once per state of the store; :func:`salvage` copies every readable run of a damaged (or
schema 1 or 2) store into a new store. Opening a store only quick-checks it
(:class:`~simulation.store.results.ResultStore`), and its errors name the salvage command.

Verified once. After a check passes, the store's state (:func:`~simulation.store.verified.store_state`:
device, inode, size, mtime and ctime of the file and its WAL) and the runs found to decode are
remembered beside it (``results.sqlite.verified``). While the files are in that state, opening skips
the quick check and :func:`verify_runs` decodes only runs not verified yet; a store that changed in
any way, by this code or behind its back, is checked again.
"""
from __future__ import annotations

import json
import shutil
import sqlite3
import struct
import tempfile
import zlib
from collections.abc import Iterable
from pathlib import Path

from simulation.errors import StoreError
from simulation.run import RunResult
from simulation.store.codec import SCHEMA_VERSION, _decoded_record, unpack_arrays
from simulation.store.files import check_store_files
from simulation.store.results import (
    _QUICK_CHECKED,
    _RUN_COLUMNS,
    _SQLITE_MAGIC,
    ResultStore,
    _chunks,
    _one_line,
    _open_readonly,
    recovery_hint,
)
from simulation.store.verified import VERIFIED_SUFFIX, remember_verified, store_state, verified_runs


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
    size = sum(f.stat().st_size for f in path.parent.glob(path.name + "*") if not f.name.endswith(VERIFIED_SUFFIX))
    return (f"{path}: ok: schema {SCHEMA_VERSION}, {len(keys)} runs ({len(keys) - n_failed} ok, {n_failed} failed), "
            f"{size / 1e6:.1f} MB ({size / max(len(keys), 1) / 1e3:.1f} KB per run); every record decodes")


def verify_runs(store: ResultStore, keys: Iterable[str]) -> None:
    """Check that every one of the stored runs ``keys`` decodes; StoreError (one line, with the
    recovery command) naming how many do not. Runs verified in the store's current state are not
    decoded again; when the file was quick-checked in that state and every run decodes, the runs
    are remembered as verified (see the module docstring). O(runs not verified yet)."""
    keys = list(keys)
    state = store_state(store.path)
    known = verified_runs(store.path, state) or frozenset()
    todo = [k for k in keys if k not in known]
    if not todo:
        return
    damaged = store.undecodable(todo)
    if damaged:
        key, why = next(iter(damaged.items()))
        raise StoreError(f"{store.path}: {len(damaged)} of the {len(keys)} stored runs this batch needs do not decode "
                         f"(e.g. run {key[:12]}: {why}); {recovery_hint(store.path)}")
    if state in _QUICK_CHECKED or known:
        remember_verified(store.path, state, known.union(todo))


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
    check_store_files(src)  # copied below: a FIFO would block the copy, a device would never end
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
    known = set(curves) | _indexed_keys(db)  # the runs the store holds, as far as any index still says
    copied_keys, failed_keys = set(), set()
    unreadable = 0
    with ResultStore(out) as dest:
        db_out = dest._writer()
        db_out.execute("BEGIN IMMEDIATE")
        for item in _read_rows(db, sql, upper):
            if isinstance(item, int):
                unreadable += item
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
                failed_keys.add(item[1] if isinstance(item[1], str) else object())
                continue
            if version == SCHEMA_VERSION:  # verbatim: re-encoding would coarsen the curves again
                dest._insert_row(item[1:], spec_blob, energy)
            else:
                dest._insert(result, spec_json, written_at)
            copied_keys.add(key)
        db_out.execute("COMMIT")
    # Lost runs, counted as runs: the keys an index or the curves table names that were not copied.
    # Only when no index is readable at all does the count fall back to unreadable rowid batches.
    lost = len((known | failed_keys) - copied_keys) if known else len(failed_keys) + unreadable
    return len(copied_keys), lost


def _indexed_keys(db: sqlite3.Connection) -> set:
    """Keys readable from the runs table's primary-key index alone (it lives on its own pages)."""
    try:
        return {k for (k,) in db.execute("SELECT key FROM runs INDEXED BY sqlite_autoindex_runs_1")
                if isinstance(k, str)}
    except sqlite3.DatabaseError:
        return set()
