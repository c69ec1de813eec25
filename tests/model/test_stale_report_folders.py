"""A report writer killed by SIGKILL leaves its temporary folder (``reports/.NAME.tmp-PID-*``); the
next writer of that report removes such folders of writers that no longer run, and only those."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from milpdesign.model.outputs import atomic_folder

REPO = Path(__file__).resolve().parents[2]
KILLED_WRITER = """
import os, sys
from pathlib import Path
from milpdesign.model.outputs import atomic_folder
with atomic_folder(Path(sys.argv[1])) as scratch:
    (scratch / "README.md").write_text("half a report")
    os.kill(os.getpid(), 9)
"""


def _temporary(parent: Path, name: str) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{name}.tmp-"))


def test_the_next_report_removes_what_a_killed_writer_left(tmp_path):
    final = tmp_path / "reports" / "quick"
    proc = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(final)], check=False, capture_output=True,
                          text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == -9, proc.stderr
    left = _temporary(final.parent, "quick")
    assert len(left) == 1 and not final.exists()
    with atomic_folder(final) as scratch:
        (scratch / "README.md").write_text("whole")
        assert _temporary(final.parent, "quick") == [scratch.name]  # the stale one is gone already
    assert _temporary(final.parent, "quick") == [] and (final / "README.md").read_text() == "whole"


def test_folders_of_running_writers_and_of_other_reports_are_kept(tmp_path):
    finished = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], check=True, capture_output=True,
                              text=True)
    dead_pid = int(finished.stdout)
    parent = tmp_path / "reports"
    for name in (f".cs1.tmp-{dead_pid}-a1b2", ".cs1.tmp-q8zz0x1",  # a finished writer's; an older release's
                 f".cs1.tmp-{os.getpid()}-live", ".cs1.tmp-1-init",  # this process's; a process that runs (init)
                 f".cs1-robust.tmp-{dead_pid}-x", f".cs2.tmp-{dead_pid}-y"):  # other reports' are theirs to clean
        (parent / name).mkdir(parents=True)
    with atomic_folder(parent / "cs1") as scratch:
        (scratch / "README.md").write_text("x")
    kept = sorted(p.name for p in parent.iterdir())
    assert kept == sorted(["cs1", f".cs1.tmp-{os.getpid()}-live", ".cs1.tmp-1-init", f".cs1-robust.tmp-{dead_pid}-x",
                           f".cs2.tmp-{dead_pid}-y"])
