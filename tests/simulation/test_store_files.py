"""The results-store folder's files (results.sqlite and its -wal, -shm, -journal files,
solved.json) are opened only when each is a regular file inside the folder: a FIFO, a device, a
folder or a link out of the folder is one line naming the file and the reason (exit 2), never a
hang, an endless read or a file elsewhere read or written."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from simulation.errors import StoreError
from simulation.store import ResultStore, salvage
from simulation.store.files import check_store_files, checked_file, read_bounded
from simulation.tabulation import tabulate
from tests.support.deadline import deadline
from tests.support.store_fakes import fake_run

from milpdesign.cli import main
from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import study_runs

MINI = str(Path(__file__).resolve().parents[1] / "data" / "mini.toml")



@pytest.fixture(scope="module")
def good_store(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("good")
    with ResultStore.open(folder) as store:
        tabulate([s for *_, s in study_runs(load_study(MINI), load_catalog())], store, workers=1, progress=False,
                 run_fn=fake_run)
    return folder


def plant(path: Path, kind: str, outside: Path) -> None:
    """Put a ``kind`` of non-regular file (or a link) at ``path``."""
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    elif kind == "link to /dev/zero":
        path.symlink_to("/dev/zero")
    elif kind == "link out of the folder":
        outside.write_bytes(b"SQLite format 3\x00" + b"\x00" * 100)
        path.symlink_to(outside)
    elif kind == "dangling link":
        path.symlink_to(path.parent / "gone" / "x")
    else:
        raise AssertionError(kind)


KINDS = ["fifo", "link to /dev/zero", "link out of the folder", "dangling link"]
REASONS = {"fifo": "a FIFO, not a regular file", "link to /dev/zero": "a symbolic link to /dev/zero, outside",
           "link out of the folder": "outside the store folder", "dangling link": "which does not exist",
           "folder": "a folder, not a regular file"}


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", ["results.sqlite", "results.sqlite-wal", "results.sqlite-shm", "solved.json"])
def test_the_cli_names_the_file_and_the_reason(name, kind, good_store, tmp_path, capsys):
    folder = tmp_path / "cache"
    shutil.copytree(good_store, folder)
    target = folder / name
    if target.exists():
        target.unlink()
    plant(target, kind, tmp_path / "elsewhere")
    with deadline():
        code = main(["-q", "solve", MINI, "--task", "1", "--cache", str(folder)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith(f"error: {target}: ") and REASONS[kind] in err, err
    if kind == "link out of the folder":
        assert (tmp_path / "elsewhere").read_bytes().startswith(b"SQLite format 3")  # never written


@pytest.mark.parametrize("kind", KINDS)
def test_a_missing_store_is_not_created_through_a_link(kind, tmp_path):
    folder = tmp_path / "cache"
    folder.mkdir()
    plant(folder / "results.sqlite", kind, tmp_path / "elsewhere")
    with deadline(), pytest.raises(StoreError, match=REASONS[kind]), ResultStore.open(folder) as store:
        store.put(fake_run(study_runs(load_study(MINI), load_catalog())[0][-1]))
    assert not (tmp_path / "gone").exists()


def test_salvage_refuses_a_fifo_instead_of_blocking(tmp_path):
    plant(tmp_path / "results.sqlite", "fifo", tmp_path)
    with deadline(), pytest.raises(StoreError, match="a FIFO, not a regular file"):
        salvage(tmp_path / "results.sqlite", tmp_path / "out" / "results.sqlite")


def test_links_inside_the_folder_are_followed(good_store, tmp_path, capsys):
    folder = tmp_path / "cache"
    shutil.copytree(good_store, folder)
    os.replace(folder / "results.sqlite", folder / "runs.db")
    (folder / "results.sqlite").symlink_to("runs.db")
    check_store_files(folder / "results.sqlite")
    assert main(["-q", "solve", MINI, "--task", "1", "--cache", str(folder)]) == 0
    assert "nondominated designs" in capsys.readouterr().out
    linked = tmp_path / "linked"
    linked.symlink_to(folder)  # the --cache folder itself may be a link
    assert checked_file(linked / "runs.db") is not None


def test_reads_are_bounded(tmp_path):
    path = tmp_path / "f"
    path.write_bytes(b"x" * 1000)
    assert read_bounded(path, 10) == b"x" * 11  # one byte more than the limit: "larger than"
    assert read_bounded(path, 5000) == b"x" * 1000
    assert read_bounded(tmp_path / "missing", 10) is None
    with deadline(), pytest.raises(StoreError, match="outside the store folder"):
        (tmp_path / "zero").symlink_to("/dev/zero")
        read_bounded(tmp_path / "zero", 10)
