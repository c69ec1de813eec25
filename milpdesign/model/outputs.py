"""Where outputs may go: never onto an input, and report folders replaced whole or not at all.

- :func:`check_outputs` refuses (one-line InputError) an output file that is one of the command's
  inputs (the study file, its GeoJSON files, the catalog CSVs, the results store and its WAL/SHM
  files; compared after resolving symbolic links, and hard links by inode) and an output folder
  that is replaced whole while an input lies inside it.
- :func:`atomic_folder` writes a folder under a temporary sibling name and renames it into
  place, so a crash or Ctrl-C mid-report leaves the previous folder whole, never half of each.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from milpdesign.model.errors import InputError


def _same(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_outputs(inputs: Iterable[tuple[Path, str]], files: Iterable[Path] = (), trees: Iterable[Path] = (),
                  option: str = "--out") -> None:
    """Refuse an output file that is an input, and an output folder (replaced whole) holding one.
    ``inputs``: (path, what it is) pairs; missing paths are ignored."""
    inputs = [(Path(p), what) for p, what in inputs if Path(p).exists()]
    for out in map(Path, files):
        for path, what in inputs:
            if _same(out, path):
                raise InputError(out, f"{option} names an input ({what} {path}); writing there would replace it: "
                                 "choose another file name")
    for tree in map(Path, trees):
        root = tree.resolve()
        for path, what in inputs:
            if path.resolve().is_relative_to(root):
                raise InputError(tree, f"{option}: this folder is replaced whole, and it holds an input ({what} "
                                 f"{path}): choose another folder")


@contextlib.contextmanager
def atomic_folder(final: Path) -> Iterator[Path]:
    """A scratch folder (a copy of ``final`` when it exists) that replaces ``final`` on success.

    The swap is two renames in ``final``'s parent (same file system): ``final`` -> backup,
    scratch -> ``final``; the backup is then removed. On an exception the scratch folder is
    removed and ``final`` is untouched. The scratch folder's name carries the writer's process id
    (``.NAME.tmp-PID-*``); scratch folders of ``final`` left by a writer that no longer runs (killed
    by SIGKILL) are removed first."""
    from simulation.store.leases import process_running  # here: the store package is heavy to import

    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    for stale in final.parent.glob(f".{final.name}.tmp-*"):
        pid = stale.name[len(f".{final.name}.tmp-"):].partition("-")[0]
        if not (pid.isdigit() and process_running(int(pid))):
            shutil.rmtree(stale, ignore_errors=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{final.name}.tmp-{os.getpid()}-", dir=final.parent))
    try:
        os.chmod(scratch, final.stat().st_mode & 0o7777 if final.is_dir() else 0o755)  # mkdtemp makes it 0700
        if final.is_dir():
            shutil.copytree(final, scratch, dirs_exist_ok=True, symlinks=True)
        yield scratch
        backup = None
        if final.exists():
            backup = Path(tempfile.mkdtemp(prefix=f".{final.name}.old-", dir=final.parent))
            backup.rmdir()
            final.rename(backup)
        scratch.rename(final)
        if backup is not None:
            shutil.rmtree(backup, ignore_errors=True)
    finally:
        if scratch.exists():
            shutil.rmtree(scratch, ignore_errors=True)
