"""milpdesign: exact Pareto fronts of cost, energy and mission time for heterogeneous robot fleets.

The public API (see README, "Python API") is loaded on first use, so ``import milpdesign`` stays
cheap: it imports neither pandas, Pyomo nor matplotlib.

>>> import milpdesign
>>> milpdesign.Fleet.parse("2 ground V1").label
'2 ground V1'
"""
from __future__ import annotations

import importlib

# public name -> module that defines it (imported on first attribute access)
_LAZY = {
    "load_study": "api", "load_catalog": "api", "simulate": "api", "design_tables": "api", "solve": "api",
    "query": "api", "maximize": "api", "mission": "api", "write_model": "api", "explore": "api",
    "plot_planners": "api", "plot_trajectory": "api", "Fleet": "model.fleet", "Front": "model.front",
    "FrontPoint": "model.front",
    "Study": "model.study", "Catalog": "model.catalog", "StudyResult": "decisions.study_fronts",
    "Design": "decisions.study_fronts", "ReportExtras": "decisions.study_fronts",
    "InputError": "model.errors", "MissingResultsError": "model.errors", "NoDesignError": "model.errors",
    "solve_lazy": "api",
}
__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name == "__version__":  # read on first use: a warm run never imports importlib.metadata
        from importlib.metadata import PackageNotFoundError, version

        try:
            globals()[name] = version("milpdesign")
        except PackageNotFoundError:  # a source tree on sys.path, never installed
            globals()[name] = "0+unknown"
        return globals()[name]
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'milpdesign' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY) | {"__version__"})
