"""The study file's ``[uncertainty]`` table and a task's ``risk`` level (robust co-design).

::

    [uncertainty]
    scenarios = 32            # sampled missions per run (0, the default: the deterministic run only)
    seed = 0
    start_jitter_m = 25       # starts / depots displaced uniformly within this radius (the planner knows them)
    speed_factor = { aerial = [0.75, 1.0], ground = [0.9, 1.0] }   # per robot, uniform (wind, terrain)
    power_factor = { aerial = [1.0, 1.3] }                          # energy draw at the same speed
    dropout_per_hour = { aerial = 0.2, ground = 0.05 }              # a robot stops at a random time
    resample_targets = true   # maps with targets: new placements per scenario
    replan = true             # after a dropout the survivors re-plan the uncovered remainder (default false)

    [[tasks]]
    name = "coverage 95%"
    risk = 0.9                # meet the task in at least 90 % of the scenarios (default: the nominal run)
    tolerate_failures = 1     # and still meet it when any one robot fails (default 0)

Ranges: scenarios integer [0, 1000]; seed integer >= 0; start_jitter_m [0, 10000] m; factors
``[low, high]`` with 0 < low <= high <= 10, keyed by robot kind (aerial, ground); dropout rates
[0, 1000] per hour; risk (0, 1]; tolerate_failures integer [0, 8] (the failure cases and how a
design is judged over them: :mod:`milpdesign.tables.fault_table`). With scenarios = 0 (the
default) the sampling keys and a risk level would have no effect, and are refused
(:data:`SAMPLING_KEYS`, :func:`check_risk_sampled`). What each value does to a run:
:mod:`simulation.scenarios`; how the survivors re-plan: :mod:`simulation.planners.replan`.
"""
from __future__ import annotations

import math

from simulation.scenarios import UncertaintyModel

from milpdesign.model.errors import InputError
from milpdesign.model.validation import Range, Table

SCENARIOS = Range(0, 1000, integer=True)
SEED = Range(0, 2**63 - 1, integer=True)
JITTER = Range(0, 10_000, "m")
FACTOR = Range(0, 10, low_open=True)
DROPOUT = Range(0, 1000, "per hour")
RISK = Range(0, 1, low_open=True)
TOLERATE = Range(0, 8, integer=True)  # robots a task must survive losing (milpdesign.tables.fault_table)
CONFIDENCE = 0.95  # of the success-rate intervals and of the sample-size warning


# What shapes the sampled missions: refused beside scenarios = 0, which samples none.
SAMPLING_KEYS = ("seed", "start_jitter_m", "speed_factor", "power_factor", "dropout_per_hour", "resample_targets",
                 "replan")


def _ranges(d: dict, field: str) -> dict:
    return {kind: (float(lo), float(hi)) for kind, (lo, hi) in d.get(field, {}).items()}


def parse_uncertainty(t: Table) -> UncertaintyModel:
    """The ``[uncertainty]`` table as a :class:`simulation.scenarios.UncertaintyModel`. The study
    schema (:mod:`milpdesign.model.schema`, which declares the table with the ranges above) has
    checked every key, kind, range and ``low <= high`` before this reads it."""
    d = t.data
    if not d.get("scenarios", 0):
        idle = next((k for k in SAMPLING_KEYS if k in d), None)
        if idle is not None:
            t.fail(idle, f"scenarios = 0 samples no missions, so {idle} has no effect: set scenarios >= 1 "
                   f"or remove {idle}")
    return UncertaintyModel(scenarios=d.get("scenarios", 0), seed=d.get("seed", 0),
                            start_jitter_m=float(d.get("start_jitter_m", 0.0)),
                            speed_factor=_ranges(d, "speed_factor"), power_factor=_ranges(d, "power_factor"),
                            dropout_per_hour={k: float(r) for k, r in d.get("dropout_per_hour", {}).items()},
                            resample_targets=bool(d.get("resample_targets", False)),
                            replan=bool(d.get("replan", False)))


def check_risk_sampled(scenarios: int, what: str, path: object, field: str | None = None,
                       key: str | None = None) -> None:
    """Refuse (InputError naming ``path``, ``key``, ``field``) a risk level, ``what``, on a study that
    samples no missions: a risk is a fraction of the sampled missions, and answering with the
    nominal front instead would answer another question. Every caller (the study's ``risk``,
    ``--risk``, ``phase --vary risk``) refuses alike."""
    if scenarios == 0:
        raise InputError(path, f"{what} is a fraction of the sampled missions, but the study samples none "
                         "([uncertainty] scenarios = 0): sample missions, e.g. [uncertainty] scenarios = 32",
                         key=key, field=field)


def min_scenarios(risk: float, confidence: float = CONFIDENCE) -> float:
    """The fewest scenarios N for which meeting the task in all N shows a success probability of at
    least ``risk`` with ``confidence`` (zero-failure demonstration: risk^N <= 1 - confidence);
    fewer scenarios cannot tell a ``risk``-reliable design from a worse one. q = 0.9: 29,
    q = 0.99: 299; an integer, or inf for q = 1 (no number of scenarios shows certainty).

    >>> min_scenarios(0.9), min_scenarios(0.99), min_scenarios(1.0)
    (29, 299, inf)
    """
    if risk >= 1.0:
        return math.inf
    return math.ceil(math.log(1.0 - confidence) / math.log(risk))
