"""Optional backends (cross-check solvers, Dask) imported on demand, with the extra that installs them.

>>> require("math", "crosscheck").sqrt(4.0)
2.0
"""
from __future__ import annotations

import importlib


class MissingBackendError(ImportError):
    """An optional backend was asked for but its package is not installed (message: one line)."""


def require(module: str, extra: str):
    """``import module``, or MissingBackendError naming the pip extra that provides it."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name != module.split(".")[0]:
            raise  # the backend is installed but one of its own imports is broken: show that
        raise MissingBackendError(f"{module} is not installed: it is an optional backend; "
                                  f"install it with: pip install 'milpdesign[{extra}]'") from None
