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

from milpdesign.decisions.examples import ReportRuns
from milpdesign.decisions.study_fronts import ReportExtras, StudyResult, report_extras, solve_study
from milpdesign.model.catalog import Catalog
from milpdesign.model.study import Study, load_study
from milpdesign.tables.store_access import open_store, simulate_study
from milpdesign.tables.study_runs import StudyRuns

log = logging.getLogger(__name__)

ALL_STUDIES = ("cs1", "cs1-hetero", "cs1-logistics", "cs1-robust", "cs1-faults", "cs2", "cs3", "cs4", "harbour",
               "harbour-hetero", "great-lawn")


@dataclass(frozen=True)
class RunOutcome:
    """What the main job did: the simulation summary, the fronts, the report's extras and where the report is."""

    simulation: TabulationSummary
    result: StudyResult
    extras: ReportExtras
    report: Path  # the study's README.md
    wall_s: float


def run_study(study: Study, catalog: Catalog, *, cache_dir=None, workers=None, scheduler=None, retry_failed=False,
              reports_dir: Path | str = "reports", progress=True) -> RunOutcome:
    """The main job: simulate, solve every front (MILP, cross-checked by the antichain solver),
    compute the report's extras, write the report. The study's runs are built once and the
    results store opened once; every stage gets them."""
    from milpdesign.report.study_report import write_study_report

    wall0 = time.perf_counter()
    runs = StudyRuns.build(study, catalog)
    with open_store(cache_dir) as store:
        sim = simulate_study(study, catalog, workers=workers, scheduler=scheduler, retry_failed=retry_failed,
                             progress=progress, runs=runs, store=store)
        result = solve_study(study, catalog, solver="milp", cross_check=True, progress=progress, runs=runs,
                             store=store)
        extras = report_extras(result, runs, store, sim)
        out_dir = Path(reports_dir) / study.name
        figure_runs = report_runs(result, catalog, out_dir, store)
    readme = write_study_report(result, extras, figure_runs, catalog, out_dir)
    return RunOutcome(sim, result, extras, Path(readme), time.perf_counter() - wall0)


def report_runs(result: StudyResult, catalog: Catalog, out_dir: Path, store) -> ReportRuns:
    """The simulations the report's figures draw: the worked example (planned only when its
    figures in ``out_dir`` were drawn from other runs), the first detection task's knee on its
    map (detection times read from its run in ``store``, flown again only when its figure in
    ``out_dir`` was drawn from another run), and the knee's missions when the example map is
    georeferenced."""
    from milpdesign.decisions.analysis import example_design, example_map
    from milpdesign.decisions.examples import example_runs, plan_examples, simulate_detections, stored_detections
    from milpdesign.decisions.mission import plan_mission
    from milpdesign.report.detection_figure import detections_current
    from milpdesign.report.examples import examples_current
    from milpdesign.report.study_report import detection_task

    study = result.study
    main = result.fronts[study.tasks[0].name]
    design = example_design(main)
    example = example_runs(study, catalog, design.planner, design.fleet)
    plans = None if examples_current(example, out_dir) else plan_examples(example)
    detections = simulated = None
    found = detection_task(study)
    if found is not None:
        task, requirement = found
        knee = result.fronts[task.name].knee()
        if knee is not None:
            detections = stored_detections(study, catalog, knee.planner, knee.fleet, requirement.map,
                                           requirement.detect_delta, store)
            if not detections_current(detections, knee.planner, knee.fleet, out_dir):
                simulated = simulate_detections(study, catalog, knee.planner, knee.fleet, requirement.map,
                                                requirement.detect_delta)
    mission = None
    knee = main.knee()
    if study.maps[example_map(study)].origin is not None and knee is not None:
        mission = plan_mission(study, catalog, knee.planner, knee.fleet, example_map(study))
    return ReportRuns(example, plans, detections, simulated, mission)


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
        diagrams = phase_diagrams(catalog, cache_dir=cache_dir, workers=workers, progress=progress)
        log.info("phase diagrams: %s", write_phase_report(diagrams, reports_dir))
        index = Path(write_index(reports_dir))
    return outcomes, index


def phase_diagrams(catalog: Catalog, *, cache_dir=None, workers=None, progress=True) -> dict:
    """The phase report's diagrams (``report.phase_report.DIAGRAMS``), simulating what the store
    lacks: folder -> PhaseDiagram."""
    from milpdesign.decisions.phase import Axis, phase
    from milpdesign.report.phase_report import DIAGRAMS
    from milpdesign.tables.store_access import select_task

    out = {}
    for folder, _, study_name, task_name, specs, budgets in DIAGRAMS:
        study = load_study(study_name)
        out[folder] = phase(study, catalog, axes=[Axis.parse(s) for s in specs], task=select_task(study, task_name),
                            budgets=budgets, cache_dir=cache_dir, workers=workers, progress=progress)
    return out
