"""The jobs: a study end to end (simulate, solve, cross-check, write the report) and the
regeneration of every bundled study's report. The one place where the computation meets the
report writers.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

from simulation.tabulation import TabulationSummary

from milpdesign.decisions.study_fronts import StudyResult, solve_fronts
from milpdesign.model.catalog import Catalog
from milpdesign.model.study import Study, load_study
from milpdesign.tables.store_access import simulate_study

log = logging.getLogger(__name__)

ALL_STUDIES = ("cs1", "cs1-hetero", "cs1-logistics", "cs1-robust", "cs2", "cs3", "cs4", "harbour", "harbour-hetero",
               "great-lawn")


@dataclass
class RunOutcome:
    """What the main job did: the simulation summary, the fronts and where the report is."""

    simulation: TabulationSummary
    result: StudyResult
    report: Path  # the study's README.md
    wall_s: float


def run_study(study: Study, catalog: Catalog, *, cache_dir=None, workers=None, scheduler=None, retry_failed=False,
              reports_dir: Path | str = "reports", progress=True) -> RunOutcome:
    """The main job: simulate, solve every front (MILP, cross-checked by the antichain solver), write the report."""
    from milpdesign.report.study_report import write_study_report

    wall0 = time.perf_counter()
    sim = simulate_study(study, catalog, cache_dir=cache_dir, workers=workers, scheduler=scheduler,
                         retry_failed=retry_failed, progress=progress)
    result = solve_fronts(study, catalog, cache_dir=cache_dir, simulation=sim, progress=progress)
    readme = write_study_report(result, catalog, Path(reports_dir) / study.name)
    return RunOutcome(sim, result, Path(readme), time.perf_counter() - wall0)


def report_studies(which: str, catalog: Catalog, *, cache_dir=None, reports_dir: Path | str = "reports",
                   workers=None, progress=True) -> tuple[list[RunOutcome], Path | None]:
    """Regenerate the reports of one study or of every bundled study (ALL_STUDIES); with "all" also
    reports/index.md (its path)."""
    names = ALL_STUDIES if which == "all" else (which,)
    outcomes = [run_study(load_study(n), catalog, cache_dir=cache_dir, workers=workers, reports_dir=reports_dir,
                          progress=progress) for n in names]
    index = None
    if which == "all":
        from milpdesign.report.index import write_index
        from milpdesign.report.phase_report import write_phase_report
        log.info("phase diagrams: %s", write_phase_report(catalog, reports_dir, cache_dir=cache_dir, workers=workers,
                                                          progress=progress))
        index = Path(write_index(reports_dir))
    return outcomes, index
