"""Design tables from the results store: per (planner, fleet), the least mission time meeting a
task and the energy each robot type needs for it (paper Section 5, the design table of the
co-design problem; columns: :func:`milpdesign.model.problem.design_table_columns`).

Runs: :class:`milpdesign.tables.study_runs.StudyRuns`, simulated once into the store by the
tabulation (:func:`simulation.tabulation.tabulate`); a table is then a pure query of the store,
so changing a threshold re-queries with no new simulation.

Columns (one row per planner x fleet, planners in study order, fleets in ``Study.fleets`` order)::

    planner              planner name
    n_<type>             robots of that type (0..)
    actuation_<type>     their actuation variant, "" when n_<type> = 0
    feasible             every requirement of the task is reachable by the full trajectories
    time_s               max over requirements r of tau_r (inf when infeasible), where
                         tau_r = max(time to coverage c_r, time to detect k_r targets with
                         confidence delta_r) on r's map (a missing part counts 0)
    energy_wh_<type>     max over the type's robots and over requirements r of the energy the
                         robot draws up to tau_r (0 when n_<type> = 0)
    reason               why a row is infeasible, "; "-joined over requirements ("" when feasible):
                         "coverage 0.95 not reached on M1 (final 0.931)",
                         "only 2 of 3 required targets detected on M2 (delta 0.95)",
                         "run failed on M1: <error line>"

A task with ``launch_and_return`` reads the runs flown with the study's launch and return legs
(``StudyRuns.legs``, :class:`simulation.run.Legs`): every robot climbs, flies its whole plan,
returns to its start and descends, so tau_r is the time the last robot lands (the requirement met
by then) and a robot's energy is its whole flight's.

Multi-requirement rule (Case Study IV, Task 3): each requirement is a separate deployment of the
same hardware that ends when that requirement is met (the robots stop at tau_r, or earlier when
their trajectory ends), so a robot's battery must hold the largest of its deployments' energies,
and the mission time is the largest tau_r. Energies are per robot, not per fleet: the resource
model sizes one battery per robot type, so the type's hungriest robot sets it.

Infeasible rows keep finite energies where the runs succeeded (a requirement that is never met is
charged its whole trajectory, energy at tau = inf); rows with a failed run have NaN energies
(there is nothing to measure). Solvers use only feasible rows.

Example
-------
>>> from milpdesign.model.catalog import load_catalog
>>> from milpdesign.model.study import load_study
>>> from simulation.store import ResultStore
>>> study, catalog = load_study("cs1"), load_catalog()
>>> table = build_design_table(study, study.tasks[0], catalog, ResultStore.open())  # doctest: +SKIP
"""
from __future__ import annotations

import math

import pandas as pd

from simulation.run import RunResult

from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import MissingResultsError
from milpdesign.model.fleet import Fleet
from milpdesign.model.problem import design_table_columns
from milpdesign.model.study import Requirement, Study, Task
from milpdesign.tables.study_runs import StudyRuns


def check_stored(results: dict, runs, task: Task, store) -> None:
    """MissingResultsError when ``results`` (key -> stored value) lacks a run of ``runs``."""
    missing = sum(s.key not in results for *_, s in runs)
    if missing:
        raise MissingResultsError(f"{missing} of {len(runs)} runs for task {task.name!r} are not in the store "
                                  f"{getattr(store, 'path', '')}")


def requirement_time_s(result: RunResult, requirement: Requirement) -> tuple[float, str]:
    """(tau_r, reason): the least time at which ``result`` meets ``requirement``, or
    (inf, why not). O(targets x time grid) for detection, O(1) for coverage."""
    where = requirement.map
    if not result.ok:
        return math.inf, f"run failed on {where}: {result.error}"
    ev = result.evaluation
    assert ev is not None  # a run that succeeded is evaluated
    tau_s, reasons = 0.0, []
    if requirement.coverage is not None:
        t_cov = ev.time_to_coverage_s(requirement.coverage)
        if math.isinf(t_cov):
            reasons.append(f"coverage {requirement.coverage:g} not reached on {where} "
                           f"(final {math.floor(ev.final_coverage * 1000) / 1000:.3f})")
        tau_s = max(tau_s, t_cov)
    if requirement.detect_k is not None:
        k, delta = requirement.detect_k, requirement.detect_delta
        assert delta is not None  # a detection requirement has its confidence (model.study validates)
        t_det = ev.time_to_detect_s(k, delta)
        if math.isinf(t_det):
            n_found = int(ev.detected_counts(delta)[-1]) if len(ev.exposure_t_s) and len(ev.exposure) else 0
            reasons.append(f"only {n_found} of {k} required targets detected on {where} (delta {delta:g})")
        tau_s = max(tau_s, t_det)
    return tau_s, "; ".join(reasons)


def energy_by_type_at(run, tau_s: float, curves: dict) -> dict:
    """Per robot type, the largest energy one of its robots draws up to ``tau_s``.

    ``run`` is a stored run's :class:`~simulation.store.RunSummary` (or a full RunResult): its
    level energies answer when ``tau_s`` is a coverage level's time, 0 or inf; otherwise the run's
    energy curves answer, from ``curves`` (key -> RunResult, read from the store). O(robots)."""
    by_type = run.energy_by_type_at(tau_s) if hasattr(run, "energy_by_type_at") else None
    if by_type is not None:
        return by_type
    energy: dict[str, float] = {}
    for robot in curves.get(run.key, run).robots:
        energy[robot.robot_type] = max(energy.get(robot.robot_type, 0.0), robot.energy_at_wh(tau_s))
    return energy


def curves_needed(runs_at: list, store) -> dict:
    """key -> full RunResult of the runs among ``runs_at`` ((run, tau_s) pairs) whose energies at
    ``tau_s`` the summary does not hold: one store read."""
    need = sorted({run.key for run, tau_s in runs_at
                   if hasattr(run, "energy_by_type_at") and run.ok and run.energy_by_type_at(tau_s) is None})
    return store.get_many(need) if need else {}


def build_design_table(study: Study, task: Task, catalog: Catalog, store, *,
                       fleets: list[Fleet] | None = None, runs: StudyRuns | list | None = None) -> pd.DataFrame:
    """The design table of ``task`` from the runs in ``store`` (see the module docstring).

    ``runs``: the job's :class:`~milpdesign.tables.study_runs.StudyRuns` (its nominal runs are
    read), or a list of (fleet, planner, map, spec) (one sampled mission's runs give that
    mission's table, milpdesign.tables.risk_table); None builds the study's runs. ``fleets``
    restricts the rows to those fleets (default: all of ``Study.fleets``). Raises
    MissingResultsError when a needed run is not in the store. Reads the runs' lean summaries
    (:meth:`simulation.store.ResultStore.summaries`: coverage and exposure curves, per-type
    energies at every coverage level) and decodes energy curves only for runs whose mission time
    is not a coverage level's time (a detection requirement that finishes last); a store without
    summaries (any object with ``get_many``) is read in full. O(runs + rows x requirements).
    """
    maps = {r.map for r in task.requirements}
    unknown = sorted(maps - set(study.maps))
    if unknown:
        raise ValueError(f"task {task.name!r} uses map(s) {', '.join(unknown)} not defined in study {study.name}")
    wanted = None if fleets is None else set(fleets)
    if runs is None:
        runs = StudyRuns.build(study, catalog)
    legs = task.launch_and_return
    listed = (runs.legs_on_maps(maps) if legs else runs.on_maps(maps)) if isinstance(runs, StudyRuns) else runs
    runs = [(f, p, m, s) for f, p, m, s in listed if (wanted is None or f in wanted) and m in maps]
    if wanted is not None and len({f for f, *_ in runs}) < len(wanted):
        raise ValueError(f"{len(wanted) - len({f for f, *_ in runs})} requested fleet(s) are not in study {study.name}")
    keys = [s.key for *_, s in runs]
    lean = hasattr(store, "summaries") and not legs  # a mission with legs ends when its last robot lands
    detection = any(r.detect_k is not None for r in task.requirements)
    results = store.summaries(keys, exposure=detection) if lean else store.get_many(keys)
    check_stored(results, runs, task, store)
    by_cell = {(f, p, m): results[s.key] for f, p, m, s in runs}
    taus = {}
    for planner, fleet in dict.fromkeys((p, f) for f, p, _, _ in runs):
        for requirement in task.requirements:
            result = by_cell[(fleet, planner, requirement.map)]
            tau_s, reason = requirement_time_s(result, requirement)
            if legs and not reason:  # the whole flight, launch to landing
                tau_s = max(tau_s, max(r.duration_s for r in result.robots))
            taus[(planner, fleet, requirement)] = (tau_s, reason)
    curves = curves_needed([(by_cell[(f, p, r.map)], tau_s) for (p, f, r), (tau_s, _) in taus.items()], store)
    rows = []
    types = catalog.robot_types
    for planner, fleet in dict.fromkeys((p, f) for f, p, _, _ in runs):
        counts = {t: 0 for t in types}
        variants = {t: "" for t in types}
        for t, v, n in fleet.groups:
            counts[t], variants[t] = n, v
        energy = {t: 0.0 for t in types}
        time_s, reasons = 0.0, []
        for requirement in task.requirements:
            result = by_cell[(fleet, planner, requirement.map)]
            tau_s, reason = taus[(planner, fleet, requirement)]
            if reason:
                reasons.append(reason)
            time_s = max(time_s, tau_s)
            if not result.ok:
                for t in counts:
                    if counts[t]:
                        energy[t] = math.nan
                continue
            for t, e in energy_by_type_at(result, tau_s, curves).items():
                energy[t] = max(energy[t], e)
        row = {"planner": planner}
        for t in types:
            row[f"n_{t}"] = counts[t]
            row[f"actuation_{t}"] = variants[t]
        row["feasible"] = not reasons
        row["time_s"] = time_s if not reasons else math.inf
        for t in types:
            row[f"energy_wh_{t}"] = energy[t]
        row["reason"] = "; ".join(reasons)
        rows.append(row)
    table = pd.DataFrame(rows, columns=design_table_columns(types))
    return table.astype({"feasible": bool, "time_s": float, **{f"n_{t}": int for t in types},
                         **{f"energy_wh_{t}": float for t in types}})
