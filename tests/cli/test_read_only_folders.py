"""Read-only folders, as a user who cannot write them: a read-only store answers (the memo is read,
never written, and a damaged memo is a warning, not an error), a read-only working folder without
a store is one line naming what is missing and creates nothing, a read-only output folder is
refused in one line. Run as ``nobody`` (setpriv) when the tests run as root, as the current user
otherwise; skipped, with the reason, where no interpreter can run as that user."""
from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from simulation.store import ResultStore
from simulation.tabulation import tabulate
from tests.support.other_user import interpreter_as
from tests.support.store_fakes import fake_run

from milpdesign.cli import main
from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import study_runs

REPO = Path(__file__).resolve().parents[2]
MINI = str(REPO / "tests" / "data" / "mini.toml")


@pytest.fixture(scope="module")
def folders():
    """A world-readable, read-only tree (store with a memo, working folder, output folder), the
    command line that runs milpdesign as a user who cannot write it, and the fronts (JSON) that
    ``solve --json`` printed for the owner before the tree was made read-only."""
    if os.geteuid() == 0:
        setpriv = shutil.which("setpriv")
        if setpriv is None:
            pytest.skip("running as root without setpriv: cannot act as another user")
        prefix = [setpriv, "--reuid=nobody", "--regid=nogroup", "--clear-groups"]
    else:
        prefix = []  # not root: permission bits apply to this user already
    root = Path(tempfile.mkdtemp(prefix="milpdesign-ro-"))
    try:
        store = root / "store"
        with ResultStore.open(store) as s:
            tabulate([x for *_, x in study_runs(load_study(MINI), load_catalog())], s, workers=1, progress=False,
                     run_fn=fake_run)
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            assert main(["-q", "solve", MINI, "--task", "1", "--json", "--cache", str(store)]) == 0  # remembers them
        as_owner = json.loads(printed.getvalue())
        (root / "cwd").mkdir()
        (root / "out").mkdir()
        for path in [root, *root.rglob("*")]:
            path.chmod(0o555 if path.is_dir() else 0o444)
        yield root, [*interpreter_as(prefix, root / "cwd"), "-m", "milpdesign"], as_owner
    finally:
        for path in [root, *root.rglob("*")]:
            path.chmod(0o755 if path.is_dir() else 0o644)
        shutil.rmtree(root)


def _run(command, args, cwd):
    env = {k: v for k, v in os.environ.items() if k != "MILPDESIGN_CACHE"}
    return subprocess.run([*command, *args], cwd=cwd, capture_output=True, text=True, timeout=300, env=env,
                          check=False)


def _listing(root: Path) -> list:
    return sorted((str(p.relative_to(root)), p.stat().st_size, p.stat().st_mtime_ns) for p in root.rglob("*"))


def test_a_read_only_store_answers_and_is_left_as_it_was(folders):
    root, command, as_owner = folders
    before = _listing(root)
    done = _run(command, ["-q", "solve", MINI, "--task", "1", "--json", "--cache", str(root / "store")], root / "cwd")
    assert done.returncode == 0 and done.stderr == "", done.stderr
    points = {k: f["points"] for k, f in json.loads(done.stdout)["fronts"].items()}
    assert points == {k: f["points"] for k, f in as_owner["fronts"].items()}
    assert _listing(root) == before  # nothing written: no journal, no memo, no lease


def test_a_damaged_memo_in_a_read_only_store_is_a_warning(folders, tmp_path):
    root, command, _ = folders
    store = tmp_path / "store"
    shutil.copytree(root / "store", store)
    (store / "solved.json").chmod(0o644)
    (store / "solved.json").write_text(json.dumps({"format": "milpdesign solved fronts 2", "entries": {"x": 1}})
                                       .replace("1", "[" * 100_000))
    shared = Path(tempfile.mkdtemp(prefix="milpdesign-ro-memo-"))
    try:
        shutil.copytree(store, shared / "store")
        for path in [shared, *shared.rglob("*")]:
            path.chmod(0o555 if path.is_dir() else 0o444)
        done = _run(command, ["-q", "solve", MINI, "--task", "1", "--cache", str(shared / "store")], root / "cwd")
    finally:
        for path in [shared, *shared.rglob("*")]:
            path.chmod(0o755 if path.is_dir() else 0o644)
        shutil.rmtree(shared)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 0 and len(lines) == 1 and "solved.json: ignored" in lines[0], done.stderr
    assert "Traceback" not in done.stderr and "nondominated designs" in done.stdout


def test_a_read_only_working_folder_without_a_store_is_one_line(folders):
    root, command, _ = folders
    done = _run(command, ["solve", MINI, "--task", "1"], root / "cwd")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.strip().startswith("error: ") and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "not in the store .cache/milpdesign/results.sqlite" in done.stderr
    assert list((root / "cwd").iterdir()) == []


@pytest.mark.parametrize("args", [["table", MINI, "--out", "{out}/table.csv"], ["run", MINI, "--reports", "{out}"]])
def test_a_read_only_output_folder_is_refused_in_one_line(folders, args):
    root, command, _ = folders
    args = [a.format(out=root / "out") for a in args]
    done = _run(command, [*args, "--cache", str(root / "store")], root / "cwd")
    assert done.returncode == 2 and "Traceback" not in done.stderr and "not writable" in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and list((root / "out").iterdir()) == []
