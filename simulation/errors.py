"""Problems with the environment a run batch needs (the results store, a Dask scheduler).

Kept import-free so the command line can catch them without loading numpy or SQLite code.
"""
from __future__ import annotations


class SetupError(RuntimeError):
    """Something the user must fix before work can go on; the message is one line and says how.
    The CLI prints it as ``error: <message>`` and exits with status 2."""


class StoreError(SetupError):
    """The results store is missing, damaged, of another schema, or not writable."""
