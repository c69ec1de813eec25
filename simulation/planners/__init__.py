"""Planner registry: a planner is a module exposing ``plan(fleet, world, starts, seed) -> Plan``.

A planner that stops at a coverage target instead of covering everything (listed in
``TARGETED_PLANNERS``) also takes ``coverage_target=``: the largest coverage any task of the study
requires on that map plus the planner's margin in ``COVERAGE_MARGINS`` (:func:`coverage_target`);
the run spec carries it, so it is part of that planner's run keys only.

Adding a planner is adding one module and one line below. Modules are imported on first use
so that a planner's heavy dependencies are only paid for when it runs.
"""
from __future__ import annotations

import importlib
from collections.abc import Callable

PLANNER_MODULES = {
    "AGD": "simulation.planners.agd",
    "DARP": "simulation.planners.darp",
    "MRTA": "simulation.planners.mrta",
    "AGD-W": "simulation.planners.agd_weighted",
    "DARP-W": "simulation.planners.darp_weighted",
}
# Version of a planner's algorithm, folded into its run keys (``simulation.run.RunSpec``) so that a
# changed algorithm is re-simulated instead of read from a stale store; the paper's planners have none
# (their keys stay as they are).
PLANNER_VERSIONS = {"DARP-W": 9, "AGD-W": 9}
# Version of a planner's polygon-map code path, folded into its run keys on polygon maps only, so
# a change there re-simulates those runs and leaves the rectangle keys (cs1-hetero) as they are.
# 1: the kind-aware division of issue 23 (simulation.planners.weighted_polygon).
POLYGON_PLANNER_VERSIONS = {"DARP-W": 1, "AGD-W": 1}
# MRTA 2: the ergodic steps in simulation.kernels.ergodic (fixed summation order, own cosines): the same bits
# on every CPU; trajectories differ from version 1 (numpy/BLAS) in the last bits, amplified by the feedback.
PLANNER_VERSIONS["MRTA"] = 2
# DARP-W and AGD-W plan every sub-fleet of a fleet with at most this many (counts per spec + 1,
# multiplied); here, not in the planner module, so the report quotes it without loading the planners.
LATTICE_NODES = 64
PAPER_PLANNERS = ("AGD", "DARP", "MRTA")  # the paper's adaptations; the others are heterogeneity-aware (issue 14)
# Planners that stop at (MRTA) or plan for (DARP-W, AGD-W: balance and free disposal scored by the
# time to the target) a coverage target, with the margin added to the task's required coverage.
# MRTA's subregion raster is conservative: at a 0.97 target the evaluator measured 0.971-0.996 final
# coverage on all 696 Case Study I-IV runs, so 0.01 already suffices; 0.02 keeps the paper's 0.97 for
# the case studies' 95 % tasks (identical trajectories). DARP-W and AGD-W still cover everything;
# their score is the evaluator's own raster time, so they need no margin.
COVERAGE_MARGINS = {"MRTA": 0.02, "DARP-W": 0.0, "AGD-W": 0.0}
TARGETED_PLANNERS = frozenset(COVERAGE_MARGINS)
COVERAGE_MARGIN = COVERAGE_MARGINS["MRTA"]


def coverage_target(planner: str, required_coverage: float | None) -> float | None:
    """The coverage target a run of ``planner`` stops at, for a map whose tasks require at most
    ``required_coverage`` (None: no coverage requirement there, the planner keeps its default);
    None for planners that always cover the whole map.

    >>> coverage_target("MRTA", 0.95), coverage_target("MRTA", 0.99), coverage_target("AGD", 0.95)
    (0.97, 1.0, None)
    >>> coverage_target("AGD-W", 0.95)
    0.95
    """
    if planner not in TARGETED_PLANNERS or required_coverage is None:
        return None
    return min(1.0, round(required_coverage + COVERAGE_MARGINS[planner], 9))


def get_planner(name: str) -> Callable:
    """Return the ``plan`` function of the planner called ``name`` (AGD, DARP or MRTA)."""
    try:
        module = PLANNER_MODULES[name]
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; known: {', '.join(PLANNER_MODULES)}") from None
    return importlib.import_module(module).plan


def check_plan_inputs(planner: str, fleet, world, starts) -> None:
    """The input contract every planner shares: a non-empty fleet of moving, sensing robots,
    one start per robot inside a map with positive sides. Raises ValueError naming the problem."""
    if len(fleet) == 0:
        raise ValueError(f"{planner} needs a non-empty fleet")
    if len(starts) != len(fleet):
        raise ValueError(f"{planner}: got {len(starts)} starts for {len(fleet)} robots")
    if not (world.width_m > 0 and world.height_m > 0):
        raise ValueError(f"{planner}: map {world.name!r} must have positive width and height")
    for j, (x, y) in enumerate(starts):
        if not (0.0 <= x <= world.width_m and 0.0 <= y <= world.height_m):
            raise ValueError(f"{planner}: start {j} ({x}, {y}) lies outside map {world.name!r}")
    for j, r in enumerate(fleet):
        if not (r.v_max_mps > 0 and r.sensing_radius_m > 0):
            raise ValueError(f"{planner}: robot {j} ({r.label}) needs positive v_max_mps and sensing_radius_m")
