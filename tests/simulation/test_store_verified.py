"""A store verified once is not checked again while its files are unchanged: the quick check on
opening and the decode of the runs a batch needs are skipped in the remembered state, and a store
changed in any way (a record rewritten behind its back, bytes overwritten with size and mtime put
back, a copy) is checked again and its damage caught. Filled by the analytic ``fake_run``."""
from __future__ import annotations

import os
import shutil
import sqlite3
import time
from pathlib import Path

import pytest

from simulation.errors import StoreError
from simulation.store import ResultStore, results, verified
from simulation.store.integrity import verify_runs
from simulation.tabulation import tabulate
from tests.support.store_fakes import fake_run, tiny_specs

SPECS = tiny_specs(30)
KEYS = [s.key for s in SPECS]


@pytest.fixture
def store_path(tmp_path, monkeypatch) -> Path:
    monkeypatch.setattr(verified, "SETTLE_S", 0.05)
    path = tmp_path / "cache" / "results.sqlite"
    with ResultStore(path) as store:
        tabulate(SPECS, store, workers=1, progress=False, run_fn=fake_run)
    time.sleep(0.1)  # settled
    return path


@pytest.fixture
def checks(monkeypatch) -> list:
    """What each open and verification checked, as a new process would (nothing quick-checked yet):
    "quick_check" per quick check run, and the keys decoded by each verification."""
    seen: list = []
    connect, undecodable = sqlite3.connect, ResultStore.undecodable

    def traced_connect(*args, **kwargs):
        db = connect(*args, **kwargs)
        db.set_trace_callback(lambda sql: seen.append("quick_check") if "quick_check" in sql else None)
        return db

    def counted(self, keys):
        keys = list(keys)
        seen.append(frozenset(keys))
        return undecodable(self, keys)

    monkeypatch.setattr(sqlite3, "connect", traced_connect)
    monkeypatch.setattr(ResultStore, "undecodable", counted)
    return seen


def open_and_verify(path: Path, keys=KEYS) -> None:
    results._QUICK_CHECKED.clear()  # a new process: nothing checked or decoded yet
    results._DECODED.clear()
    with ResultStore(path) as store:
        verify_runs(store, keys)


def test_verified_once_then_skipped_until_a_record_is_damaged_behind_its_back(store_path, checks):
    open_and_verify(store_path)
    assert checks == ["quick_check", frozenset(KEYS)]
    assert store_path.with_name("results.sqlite.verified").is_file()
    checks.clear()
    open_and_verify(store_path)
    assert checks == []  # neither the quick check nor a decode
    open_and_verify(store_path, KEYS[:5])
    assert checks == []  # a smaller batch: every run it needs is verified

    victim = KEYS[7]
    db = sqlite3.connect(store_path)
    db.execute("UPDATE runs SET summary = ? WHERE key = ?", (b"\x00damaged", victim))
    db.commit()
    db.close()
    checks.clear()
    with pytest.raises(StoreError, match=f"1 of the {len(KEYS)} stored runs this batch needs do not decode "
                                         f"\\(e.g. run {victim[:12]}"):
        open_and_verify(store_path)
    assert checks[0] == "quick_check" and frozenset(KEYS) in checks  # checked again, in full


def test_bytes_overwritten_with_size_and_mtime_put_back_are_checked_again(store_path, checks):
    open_and_verify(store_path)
    before = store_path.stat()
    with open(store_path, "r+b") as f:  # every page after the first few: table pages included
        f.seek(4 * 4096)
        f.write(os.urandom(before.st_size - 4 * 4096))
    os.utime(store_path, ns=(before.st_atime_ns, before.st_mtime_ns))
    assert store_path.stat().st_size == before.st_size and store_path.stat().st_mtime_ns == before.st_mtime_ns
    checks.clear()
    with pytest.raises(StoreError, match="damaged store"):
        open_and_verify(store_path)
    assert checks and checks[0] == "quick_check"


def test_a_copy_is_checked_and_an_unsettled_store_not_remembered(store_path, checks, monkeypatch, tmp_path):
    open_and_verify(store_path)
    copy = tmp_path / "copy" / "results.sqlite"
    shutil.copytree(store_path.parent, copy.parent, copy_function=shutil.copy2)  # the record comes along
    checks.clear()
    open_and_verify(copy)
    assert checks == ["quick_check", frozenset(KEYS)]  # another inode: not the state remembered

    monkeypatch.setattr(verified, "SETTLE_S", 3600.0)  # every file changed "just now"
    fresh = tmp_path / "fresh" / "results.sqlite"
    with ResultStore(fresh) as store:
        tabulate(SPECS, store, workers=1, progress=False, run_fn=fake_run)
    checks.clear()
    open_and_verify(fresh)
    open_and_verify(fresh)
    assert checks == ["quick_check", frozenset(KEYS)] * 2
    assert not fresh.with_name("results.sqlite.verified").exists()


def test_a_garbled_record_means_checked_again(store_path, checks):
    open_and_verify(store_path)
    record = store_path.with_name("results.sqlite.verified")
    for garbage in ("not json", '{"state": 3, "runs": []}', '{"runs": [1, 2]}', "[]"):
        record.write_text(garbage)
        checks.clear()
        open_and_verify(store_path)
        assert checks == ["quick_check", frozenset(KEYS)], garbage


def test_a_record_that_links_out_of_the_folder_is_refused_in_one_line(store_path, tmp_path):
    outside = tmp_path / "elsewhere.json"
    outside.write_text("{}")
    record = store_path.with_name("results.sqlite.verified")
    record.symlink_to(outside)
    with pytest.raises(StoreError, match=r"results\.sqlite\.verified: a symbolic link to .*outside the store folder"):
        open_and_verify(store_path)
    assert outside.read_text() == "{}"
