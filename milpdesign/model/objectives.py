"""The objectives every solver minimises, their budgets, and the nondominated filter.

One vocabulary for the whole package: an objective is one of ``OBJECTIVES``; its budget is the
``Constraints`` field ``BUDGETS[objective]`` (inclusive upper bound); a front is over 2 or 3
distinct objectives (``check_objectives``).

>>> BUDGETS["time_s"]
'max_time_s'
>>> check_objectives(["time_s", "cost_usd"])
('time_s', 'cost_usd')
>>> nondominated_mask([[1, 2], [2, 1], [2, 2], [1, 2]]).tolist()
[True, True, False, True]
"""
from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

OBJECTIVES = ("cost_usd", "energy_wh", "time_s")
BUDGETS = {"cost_usd": "max_cost_usd", "energy_wh": "max_energy_wh", "time_s": "max_time_s"}
UNITS = {"cost_usd": "USD", "energy_wh": "Wh", "time_s": "s"}


def check_objectives(objectives: Iterable[str]) -> tuple[str, ...]:
    """Validate a front's objective names: 2 or 3 distinct names from ``OBJECTIVES``."""
    objectives = tuple(objectives)
    unknown = [o for o in objectives if o not in OBJECTIVES]
    if unknown or len(set(objectives)) != len(objectives) or len(objectives) not in (2, 3):
        raise ValueError(f"objectives must be 2 or 3 distinct names from {', '.join(OBJECTIVES)}, "
                         f"got {objectives}")
    return objectives


def check_objective_names(names: Iterable[str]) -> None:
    """Every name is a known objective (any number of them, repeats allowed)."""
    for name in names:
        if name not in OBJECTIVES:
            raise ValueError(f"unknown objective {name!r}; expected one of {', '.join(OBJECTIVES)}")


def nondominated_mask(values: ArrayLike) -> np.ndarray:
    """Mask of the rows of ``values`` (n x k, minimised) that no other row dominates.

    Exact duplicates are all kept (callers dedupe). moocore's filter is O(n log n) for k <= 3.
    """
    values = np.asarray(values, dtype=float)
    if len(values) == 0:
        return np.zeros(0, dtype=bool)
    import moocore  # here, not at the top: the CLI's parser reads this module's names, and moocore loads ssl

    return np.asarray(moocore.is_nondominated(values, keep_weakly=True), dtype=bool)
