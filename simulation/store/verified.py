"""The state a results store was last verified in: a record beside the store file
(``results.sqlite.verified``) holding the files' state when ``PRAGMA quick_check`` passed and the
runs that decoded then, so that a store unchanged since is not checked again
(:mod:`simulation.store.integrity`, :class:`~simulation.store.results.ResultStore`)."""
from __future__ import annotations

import json
import os
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

from simulation.store.files import read_bounded

VERIFIED_SUFFIX = ".verified"  # beside the store file: the state it was last verified in, and the runs verified
# A file changed this recently could change again within its timestamps' granularity unseen: such a
# state is not remembered as verified (it is checked again next time).
SETTLE_S = 1.0
_VERIFIED_MAX_BYTES = 1 << 27  # ~2 million run keys; a larger record is ignored (the store is checked)


def store_state(path: Path) -> tuple | None:
    """What the file system says of the store file and its WAL: (resolved path, then device, inode,
    size, mtime_ns and ctime_ns of the file and of its WAL, None for an absent or empty WAL), or None
    when there is no store file. Any write changes it, SQLite's or one behind its back (a copy has
    another inode; ctime cannot be set back). O(1)."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    try:
        wal = os.stat(path.with_name(path.name + "-wal"))
        wal_state = (wal.st_dev, wal.st_ino, wal.st_size, wal.st_mtime_ns, wal.st_ctime_ns) if wal.st_size else None
    except OSError:
        wal_state = None
    return (str(path.resolve()), (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns), wal_state)


def _as_state(value) -> tuple | None:
    """A state read back from JSON (lists) as :func:`store_state` returns it."""
    if not (isinstance(value, list) and len(value) == 3 and isinstance(value[0], str)):
        return None
    return (value[0], *(tuple(part) if isinstance(part, list) else part for part in value[1:]))


def verified_runs(path: Path, state: tuple | None) -> frozenset | None:
    """The keys verified to decode when the store at ``path`` was last verified (``PRAGMA
    quick_check`` passed too), if that was in ``state``; None when it was not (or nothing is
    remembered). O(runs remembered)."""
    if state is None:
        return None
    data = read_bounded(path.with_name(path.name + VERIFIED_SUFFIX), _VERIFIED_MAX_BYTES, path.parent)
    if data is None or len(data) > _VERIFIED_MAX_BYTES:
        return None
    try:
        record = json.loads(data)
        if _as_state(record["state"]) != state or not all(isinstance(k, str) for k in record["runs"]):
            return None
        return frozenset(record["runs"])
    except (ValueError, TypeError, KeyError):
        return None


def remember_verified(path: Path, state: tuple, keys: Iterable[str]) -> bool:
    """Record beside the store that in ``state`` it passed ``PRAGMA quick_check`` and the runs
    ``keys`` decode; only when the store is still in ``state`` and that state settled (no file
    changed within ``SETTLE_S``). Written whole or not at all (a temporary file renamed); a folder
    that is not writable keeps nothing. True when recorded."""
    newest_ns = max(part[4] for part in state[1:] if part is not None)
    if store_state(path) != state or time.time_ns() - newest_ns < SETTLE_S * 1e9:
        return False
    target = path.with_name(path.name + VERIFIED_SUFFIX)
    try:  # a fresh file (O_EXCL: never a link planted there), renamed over the record
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=target.name + ".", suffix=".tmp")
    except OSError:
        return False
    try:
        with open(fd, "w") as f:
            json.dump({"state": state, "runs": sorted(keys)}, f)
        os.replace(tmp, target)
    except OSError:
        Path(tmp).unlink(missing_ok=True)
        return False
    return True
