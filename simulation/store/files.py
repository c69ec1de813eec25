"""The files of a results-store folder (``results.sqlite`` and its ``-wal``, ``-shm`` and
``-journal`` files, ``solved.json``) are opened only when each is a regular file inside the folder.

A symbolic link is followed only when it resolves inside the folder. A FIFO, a device, a socket,
a folder or a link leading out of the folder is refused with a one-line
:class:`~simulation.errors.StoreError` that names the file and the reason: a FIFO would block the
open or the read forever, a device such as ``/dev/zero`` would read without end, and a link out of
the folder would let the store read or overwrite a file elsewhere.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path

from simulation.errors import StoreError

_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a folder"))


def _refused(path: Path, reason: str) -> StoreError:
    return StoreError(f"{path}: {reason}; the results store opens only regular files inside its folder: "
                      f"remove it or pass another --cache folder")


def checked_file(path: Path | str, folder: Path | str | None = None) -> os.stat_result | None:
    """The status of the regular file at ``path`` (links resolved), or None when nothing is there.

    StoreError when the file is not a regular file inside ``folder`` (default: its own folder)
    after resolving symbolic links (a dangling link included: writing would create its target)."""
    path = Path(path)
    try:
        os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):  # nothing there (or a file where a folder should be)
        return None
    except OSError as exc:
        raise StoreError(f"{path}: cannot read ({exc.strerror})") from None
    real = os.path.realpath(path)
    inside = os.path.realpath(folder if folder is not None else path.parent)
    if os.path.commonpath([real, inside]) != inside:
        raise _refused(path, f"a symbolic link to {real}, outside the store folder {inside}")
    try:
        status = os.stat(real)
    except FileNotFoundError:
        raise _refused(path, f"a symbolic link to {real}, which does not exist") from None
    except OSError as exc:
        raise StoreError(f"{path}: cannot read ({exc.strerror})") from None
    if not stat.S_ISREG(status.st_mode):
        kind = next((name for test, name in _KINDS if test(status.st_mode)), "not a regular file")
        raise _refused(path, f"{kind}, not a regular file")
    return status


def read_bounded(path: Path | str, limit: int, folder: Path | str | None = None) -> bytes | None:
    """At most ``limit + 1`` bytes of the regular file at ``path`` (more than ``limit`` read: the
    file is larger than the limit), or None when nothing is there; StoreError as
    :func:`checked_file` says. The file is opened without blocking and re-checked after opening
    (same device and inode, still regular), so a file swapped meanwhile is refused too."""
    expected = checked_file(path, folder)
    if expected is None:
        return None
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except (FileNotFoundError, NotADirectoryError):  # removed meanwhile
        return None
    except OSError as exc:
        raise StoreError(f"{path}: cannot read ({exc.strerror})") from None
    with open(fd, "rb") as f:
        opened = os.fstat(fd)
        if (opened.st_dev, opened.st_ino) != (expected.st_dev, expected.st_ino) or not stat.S_ISREG(opened.st_mode):
            raise _refused(Path(path), "replaced while being opened")
        return f.read(limit + 1)


def check_store_files(store_path: Path | str) -> None:
    """:func:`checked_file` for the SQLite store file and the files SQLite keeps beside it."""
    store_path = Path(store_path)
    for suffix in ("", "-wal", "-shm", "-journal"):
        checked_file(store_path.with_name(store_path.name + suffix), store_path.parent)
