"""A store that checks itself: damaged, foreign, read-only and missing stores give one line naming
the path (exit 2, no traceback); ``store check`` and ``store salvage`` (every intact record
copied, then only the lost runs are simulated again); read-only commands never create a store.

The store is filled by the analytic ``fake_run`` for the mini study (tests/data/mini.toml)."""
from __future__ import annotations

import os
import shutil
import sqlite3
from pathlib import Path

import pytest

from simulation.errors import StoreError
from simulation.store import SCHEMA_VERSION, ResultStore, salvage
from simulation.tabulation import tabulate
from tests.support.store_fakes import comparable, fake_run

from milpdesign.cli import main
from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import study_runs

MINI = str(Path(__file__).resolve().parents[1] / "data" / "mini.toml")


def mini_specs():
    return [s for *_, s in study_runs(load_study(MINI), load_catalog())]


@pytest.fixture(scope="module")
def good_store(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("good")
    with ResultStore.open(folder) as store:
        tabulate(mini_specs(), store, workers=1, progress=False, run_fn=fake_run)
    assert not (folder / "results.sqlite-wal").exists()  # checkpointed on close: one self-contained file
    return folder


def copy_store(good: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "cache"
    shutil.copytree(good, folder)
    return folder


def run_cli(argv, capsys) -> tuple[int, str]:
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.err


def assert_one_line_error(code: int, err: str, path) -> None:
    assert code == 2
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(path) in lines[0], err


def truncate_half(path: Path) -> None:
    with open(path, "r+b") as f:
        f.truncate(path.stat().st_size // 2)


def garbage_in_the_middle(path: Path) -> None:
    size = path.stat().st_size
    with open(path, "r+b") as f:
        f.seek(size // 2)
        f.write(os.urandom(8192))


def set_schema(path: Path, version: str) -> None:
    db = sqlite3.connect(path)
    db.execute("UPDATE store_info SET value = ? WHERE name = 'schema_version'", (version,))
    db.commit()
    db.close()


@pytest.mark.parametrize("damage, message", [
    (truncate_half, "damaged store"),
    (garbage_in_the_middle, "damaged store"),
    (lambda p: p.write_bytes(b"this is not a database" * 100), "not a results store"),
    (lambda p: set_schema(p, "99"), "unsupported store schema '99'"),
])
@pytest.mark.parametrize("command", [["table", MINI], ["simulate", MINI, "--workers", "1"], ["store", "check"]])
def test_bad_store_is_one_line(good_store, tmp_path, capsys, damage, message, command):
    folder = copy_store(good_store, tmp_path)
    damage(folder / "results.sqlite")
    code, err = run_cli([*command, "--cache", str(folder)], capsys)
    assert_one_line_error(code, err, folder / "results.sqlite")
    assert message in err
    if message == "damaged store":
        assert "milpdesign store salvage" in err  # tells how to recover


def test_store_check_reports_a_good_store(good_store, capsys):
    code = main(["store", "check", "--cache", str(good_store)])
    out = capsys.readouterr().out
    n = len(set(s.key for s in mini_specs()))
    assert code == 0 and f"ok: schema {SCHEMA_VERSION}, {n} runs ({n} ok, 0 failed)" in out


@pytest.mark.parametrize("damage", [truncate_half, garbage_in_the_middle])
def test_salvage_copies_every_intact_record_and_simulate_reruns_the_rest(good_store, tmp_path, capsys, damage):
    folder = copy_store(good_store, tmp_path)
    damage(folder / "results.sqlite")
    out = tmp_path / "rescued"
    code = main(["store", "salvage", "--cache", str(folder), "--out", str(out)])
    printed = capsys.readouterr().out
    specs = {s.key: s for s in mini_specs()}
    with ResultStore.open(out) as rescued:
        copied = len(rescued)
        assert f"salvaged {copied} runs into {out}" in printed
        assert 0 < copied < len(specs)  # half the file is gone or garbled, the rest survives
        assert code == 1  # records were lost
        for key, result in rescued.get_many(list(rescued.statuses())).items():
            assert comparable(result) == comparable(fake_run(specs[key]))  # intact, bit for bit
        summary = tabulate(list(specs.values()), rescued, workers=1, progress=False, run_fn=fake_run)
        assert summary.skipped == copied and summary.done == len(specs) - copied
    assert main(["store", "check", "--cache", str(out)]) == 0


def test_salvage_of_a_good_store_loses_nothing(good_store, tmp_path):
    copied, lost = salvage(good_store / "results.sqlite", tmp_path / "copy" / "results.sqlite")
    assert (copied, lost) == (len(set(s.key for s in mini_specs())), 0)
    with pytest.raises(StoreError, match="already exists"):
        salvage(good_store / "results.sqlite", tmp_path / "copy" / "results.sqlite")


@pytest.mark.parametrize("command", [["table", MINI], ["solve", MINI, "--solver", "enumerate"],
                                     ["query", MINI, "--task", "1"]])
def test_read_only_commands_never_create_a_store(tmp_path, capsys, command):
    folder = tmp_path / "nowhere" / "cache"
    code, err = run_cli([*command, "--cache", str(folder)], capsys)
    assert code == 2 and "Traceback" not in err and "not in the store" in err
    assert not (tmp_path / "nowhere").exists()


def test_cache_naming_a_regular_file(tmp_path, capsys):
    file = tmp_path / "plain.txt"
    file.write_text("x")
    for command in (["table", MINI], ["simulate", MINI, "--workers", "1"], ["store", "check"]):
        code, err = run_cli([*command, "--cache", str(file)], capsys)
        assert_one_line_error(code, err, file)
        assert "regular file" in err
    assert file.read_text() == "x"


def test_readonly_store_serves_reads_and_refuses_writes(good_store, tmp_path):
    folder = copy_store(good_store, tmp_path)
    before = sorted(p.name for p in folder.iterdir())
    with ResultStore.open(folder, readonly=True) as store:
        keys = list(store.statuses())
        assert len(store.get_many(keys)) == len(keys) and len(store.summaries(keys)) == len(keys)
        with pytest.raises(StoreError, match="read-only"):
            store.put(fake_run(mini_specs()[0]))
    assert sorted(p.name for p in folder.iterdir()) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder(good_store, tmp_path, capsys):
    folder = copy_store(good_store, tmp_path)
    os.chmod(folder / "results.sqlite", 0o444)
    os.chmod(folder, 0o555)
    try:
        assert main(["table", MINI, "--task", "1", "--cache", str(folder)]) == 0
        capsys.readouterr()
        with ResultStore.open(folder) as store, pytest.raises(StoreError, match="read-only"):
            store.put(fake_run(mini_specs()[0]))
    finally:
        os.chmod(folder, 0o755)


def test_opening_a_store_another_process_is_writing_is_not_damage(tmp_path):
    """A writer's open transaction (another simulate) must not make the store read as damaged."""
    import sqlite3

    from simulation.store import ResultStore
    path = tmp_path / "r.sqlite"
    with ResultStore(path) as store:
        store._writer()  # create the schema (WAL mode)
    writer = sqlite3.connect(path, isolation_level=None)
    writer.execute("BEGIN IMMEDIATE")
    try:
        with ResultStore(path, timeout_s=0.5) as peek:  # no exclusive lock needed to open
            assert len(peek) == 0 and peek.integrity_ok()
    finally:
        writer.execute("ROLLBACK")
        writer.close()
