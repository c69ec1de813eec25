"""Claim owners, for several writers on one store.

Several writers. Two ``simulate`` on one store share the work through the ``claims`` table: a
process claims a few keys at a time with a lease it renews while alive (see
:func:`simulation.tabulation.tabulate`); a key claimed by a live owner is left to it, a key whose
lease expired (its owner crashed) is taken over. Committing a run drops its claim.

The claims are rows of the store, taken, renewed and released in its transactions
(:meth:`~simulation.store.results.ResultStore.claim` and the methods after it); this module names
their owners (:func:`new_owner`) and tells whether an owner still runs (:func:`owner_alive`,
:func:`process_running`).
"""
from __future__ import annotations

import os
import socket
import uuid


def new_owner() -> str:
    """A claim owner id: ``host:pid:random``."""
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


def owner_alive(owner: str) -> bool:
    """False when ``owner`` is a process of this host that no longer exists (its claims need not
    wait for their lease to expire); True otherwise, including owners on other hosts."""
    host, _, rest = owner.partition(":")
    pid = rest.partition(":")[0]
    return host != socket.gethostname() or not pid.isdigit() or process_running(int(pid))


def process_running(pid: int) -> bool:
    """A process of this id exists on this host (one of another user counts)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True
