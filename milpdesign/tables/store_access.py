"""Store access: where the results store is, opening it, simulating a study into it, and reading
a study's design tables back (per task, optionally at another coverage threshold).

The layer between the physics (``simulation``) and every consumer of design tables: solvers,
decisions, reports and the API come through here for the store.
"""
from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import pandas as pd

from simulation.store import DEFAULT_CACHE_DIR, ResultStore
from simulation.tabulation import TabulationSummary, tabulate

from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.study import Study, Task
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.fault_table import fault_specs, mission_specs
from milpdesign.tables.study_runs import StudyRuns

log = logging.getLogger(__name__)


def cache_path(cache_dir=None) -> Path:
    """The results store folder: ``cache_dir`` if given, else ``$MILPDESIGN_CACHE``, else
    ``./.cache/milpdesign`` relative to the working folder. The one place the default is resolved
    (CLI and API both come through here)."""
    if cache_dir is not None:
        return Path(cache_dir)
    return Path(os.environ.get("MILPDESIGN_CACHE") or DEFAULT_CACHE_DIR)


def open_store(cache_dir=None) -> ResultStore:
    path = cache_path(cache_dir)
    log.debug("results store %s", path)
    return ResultStore.open(path)


@contextmanager
def store_for(store: ResultStore | None, cache_dir=None) -> Iterator[ResultStore]:
    """The job's open ``store``, or, for a call outside a job, the one at ``cache_dir`` opened
    for the call and closed after it."""
    if store is not None:
        yield store
        return
    with open_store(cache_dir) as opened:
        yield opened


def simulate_study(study: Study, catalog: Catalog, *, cache_dir=None, workers=None, scheduler=None,
                   retry_failed=False, progress=True, runs: StudyRuns | None = None, store: ResultStore | None = None
                   ) -> TabulationSummary:
    """Every planner x fleet x map the study needs (and its sampled missions, when the study has
    ``[uncertainty] scenarios``, and those once more without replanning when they replan),
    simulated once into the results store; then the failure cases
    of tasks with ``tolerate_failures`` (milpdesign.tables.fault_table: their failure times come
    from the nominal runs). A job passes its ``runs`` and open ``store``; without them they are
    built and opened here."""
    runs = runs or StudyRuns.build(study, catalog)
    options = dict(workers=workers, scheduler=scheduler, retry_failed=retry_failed, progress=progress)
    with store_for(store, cache_dir) as opened:
        summary = tabulate(mission_specs(runs), opened, **options)  # each nominal run followed by its missions
        faults = fault_specs(study, catalog, opened, runs)
        return _combined(summary, tabulate(faults, opened, **options)) if faults else summary


def _combined(a: TabulationSummary, b: TabulationSummary) -> TabulationSummary:
    """Two tabulations reported as one: counts and seconds added, errors and stage times merged."""
    out = replace(a, errors={e: a.errors.get(e, []) + b.errors.get(e, []) for e in {**a.errors, **b.errors}},
                  stage_s={s: a.stage_s.get(s, 0.0) + b.stage_s.get(s, 0.0) for s in {**a.stage_s, **b.stage_s}})
    for name in ("runs_total", "done", "skipped", "skipped_failed", "by_others", "failed", "cpu_s", "run_s", "wall_s"):
        setattr(out, name, getattr(a, name) + getattr(b, name))
    return out


def select_task(study: Study, task: str | None) -> Task:
    """The named (or 1-based index) task of ``study``; its first task when ``task`` is None."""
    return select_tasks(study, task)[0]


def select_tasks(study: Study, task: str | None) -> list[Task]:
    """The named (or 1-based index) task of ``study`` as a one-item list; every task when ``task`` is None."""
    if task is None:
        return list(study.tasks)
    for i, t in enumerate(study.tasks, start=1):
        if str(task) in (t.name, str(i)):
            return [t]
    raise InputError(study.path, f"unknown task {task!r}; tasks: " + ", ".join(
        f"{i} ({t.name})" for i, t in enumerate(study.tasks, start=1)), field="tasks")


def with_coverage(task: Task, coverage: float | None) -> Task:
    if coverage is None:
        return task
    if not 0 < coverage <= 1:
        raise InputError("--coverage", f"must be in (0, 1], got {coverage}")
    reqs = tuple(replace(r, coverage=coverage) if r.coverage is not None else r for r in task.requirements)
    return replace(task, name=f"{task.name} -> coverage {coverage:g}", requirements=reqs)


def study_tables(study: Study, catalog: Catalog, *, cache_dir=None, task=None, coverage=None
                 ) -> dict[str, pd.DataFrame]:
    """Design table per task, read from the store (no simulation)."""
    runs = StudyRuns.build(study, catalog)
    with open_store(cache_dir) as store:
        return {t.name: build_design_table(study, t, catalog, store, runs=runs)
                for t in (with_coverage(t, coverage) for t in select_tasks(study, task))}
