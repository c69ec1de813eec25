"""Study reports without tabulation: a StudyResult of synthetic design tables, and its report."""
from __future__ import annotations

from pathlib import Path

from simulation.store import ResultStore
from simulation.tabulation import tabulate
from tests.support.synthetic import synthetic_design_table

from milpdesign.api.jobs import report_runs
from milpdesign.decisions.study_fronts import (
    CoverageRequery,
    Population,
    ReportExtras,
    StudyResult,
    heterogeneity_comparison,
)
from milpdesign.model.problem import DesignProblem
from milpdesign.report.study_report import detection_task, write_study_report
from milpdesign.solvers import solve
from milpdesign.tables.study_runs import study_run_spec


def synthetic_result(study, catalog, sensitivity=False):
    """A StudyResult from synthetic design tables (no simulation): the report renders real fronts."""
    tables = {t.name: synthetic_design_table(catalog, seed=i, max_per_type=1, planners=study.planners)
              for i, t in enumerate(study.tasks)}
    fronts = {t: solve(DesignProblem(tab, catalog, study.constraints), "antichain") for t, tab in tables.items()}
    first = study.tasks[0].name
    comparisons = {c.name: solve(DesignProblem(tables[first], catalog, c.constraints), "antichain")
                   for c in study.comparisons}
    requery = CoverageRequery(int(tables[first]["feasible"].sum()), fronts[first],
                              tables[first].groupby("planner").size().to_dict(),
                              tables[first].groupby("planner")["feasible"].sum().to_dict())
    result = StudyResult(study, tables, fronts, comparisons, solve_s={k: 0.1 for k in [*fronts, *comparisons]},
                         cross_check={k: [] for k in [*fronts, *comparisons]})
    extras = ReportExtras(Population(1, 1.0, 1.0, 1, 0), {0.95: requery} if sensitivity else {}, {}, None,
                          heterogeneity_comparison(study, catalog, tables[first]), None, None)
    return result, extras


def write_report(synthetic, catalog, out):
    """The report of a synthetic result, with the figures' simulations computed as the job does;
    the one run the report reads from a store (the detection task's knee, if any) is simulated
    into a store beside ``out``."""
    result, extras = synthetic
    study = result.study
    with ResultStore.open(Path(out).parent / "report_runs") as store:
        found = detection_task(study)
        knee = None if found is None else result.fronts[found[0].name].knee()
        if knee is not None:
            tabulate([study_run_spec(study, catalog, knee.planner, knee.fleet, found[1].map)], store, workers=1,
                     progress=False)
        runs = report_runs(result, catalog, out, store)
    return write_study_report(result, extras, runs, catalog, out)
