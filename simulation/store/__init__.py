"""The results store: one SQLite file, one record per simulated run, keyed by the run's hash.
One module per job, each importing only those listed before it:

- :mod:`~simulation.store.codec`: run records and summaries encoded as stored, and decoded back (schemas 1 to 3).
- :mod:`~simulation.store.files`: the folder's files opened only when regular and inside it (bounded reads).
- :mod:`~simulation.store.leases`: claim owner ids and whether an owner still runs, for several writers on one store.
- :mod:`~simulation.store.results`: :class:`ResultStore`, the SQLite file (open, schema, migration, put, claims, reads).
- :mod:`~simulation.store.integrity`: :func:`check_store` (full check) and :func:`salvage` (readable runs, new store).

The names the rest of the project uses are re-exported here.
"""
from simulation.store.codec import COVERAGE_ONLY_ENERGY_RTOL, SCHEMA_VERSION, RunSummary, pack_arrays, unpack_arrays
from simulation.store.integrity import check_store, salvage
from simulation.store.leases import new_owner
from simulation.store.results import DEFAULT_CACHE_DIR, ResultStore, default_store_path

__all__ = ["COVERAGE_ONLY_ENERGY_RTOL", "DEFAULT_CACHE_DIR", "SCHEMA_VERSION", "ResultStore", "RunSummary",
           "check_store", "default_store_path", "new_owner", "pack_arrays", "salvage", "unpack_arrays"]
