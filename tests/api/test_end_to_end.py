"""The main job end to end on a reduced study: simulate, tables, MILP + antichain fronts, report."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from tests.support.text_checks import check_report_text

from milpdesign.api.jobs import run_study
from milpdesign.cli import main
from milpdesign.model.catalog import load_catalog
from milpdesign.model.front import read_front
from milpdesign.model.objectives import nondominated_mask
from milpdesign.model.study import load_study

STUDY = "tests/data/mini.toml"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("e2e")
    study = load_study(STUDY)
    summary = run_study(study, load_catalog(), cache_dir=root / "cache", workers=2, reports_dir=root / "reports",
                        progress=False)
    return root, study, summary


def test_report_written_with_figures_and_fronts(report):
    root, study, summary = report
    out = root / "reports" / study.name
    text = (out / "README.md").read_text()
    assert text.startswith(f"# {study.title}")
    assert check_report_text(text) == []  # the mini report printed "nan-nan" before the checker existed
    for png in ("planners.png", "trajectory.png", "front_projections.png", "front_comparison.png", "task_fronts.png"):
        assert (out / png).stat().st_size > 10_000
    assert len(pd.read_csv(out / "design_table.csv")) == 3 * len(study.fleets(load_catalog()))
    payload = json.loads((out / "front.json").read_text())
    assert payload["points"] and all(p["robots"] for p in payload["points"])
    assert summary.result.cross_check and not any(summary.result.cross_check.values())  # MILP == antichain


def test_fronts_are_nondominated_and_agree(report):
    root, study, _ = report
    front = read_front(root / "reports" / study.name / "front.csv")
    values = front.values()
    assert len(values) and nondominated_mask(values).all()
    text = (root / "reports" / study.name / "README.md").read_text()
    assert "identical fronts" in text and "| 0.98 |" in text  # the coverage-threshold re-query table


def test_baselines_dominated_by_or_equal_to_codesign(report):
    root, study, _ = report
    out = root / "reports" / study.name
    co = read_front(out / "front.csv").values()
    for sub in ("fixed_planner_agd", "ground_only"):
        base = read_front(out / sub / "front.csv").values()
        for b in base:  # every baseline point is weakly dominated by some co-design point
            assert np.any(np.all(co <= b + 1e-9 * np.maximum(1, np.abs(b)), axis=1)), b


def test_rerun_skips_every_simulation(report):
    root, study, _ = report
    summary = run_study(study, load_catalog(), cache_dir=root / "cache", workers=1, reports_dir=root / "again",
                        progress=False)
    assert summary.simulation.done == 0 and summary.simulation.skipped == summary.simulation.runs_total


def test_cli_table_requery_and_infeasible_exit(report, capsys):
    root, _study, _ = report
    cache = str(root / "cache")
    assert main(["table", STUDY, "--task", "1", "--coverage", "0.9", "--cache", cache]) == 0
    assert "-> coverage 0.9" in capsys.readouterr().out
    assert main(["table", STUDY, "--task", "9", "--cache", cache]) == 2
    assert "unknown task '9'" in capsys.readouterr().err


def test_cli_query_answers_budgets_and_explains_infeasibility(report, capsys):
    root, study, _ = report
    cache = str(root / "cache")
    front = read_front(root / "reports" / study.name / "front.csv").values()
    slowest_time = float(front[:, 2].max())
    assert main(["query", STUDY, "--task", "1", "--max-time-s", str(slowest_time), "--cache", cache]) == 0
    out = capsys.readouterr().out
    cheapest_cost = float(front[:, 0].min())
    assert f"{cheapest_cost:.2f}"[:-1] in out  # the cheapest front design is the answer
    assert main(["query", STUDY, "--task", "1", "--max-time-s", "1", "--cache", cache]) == 1
    assert "no design meets the task" in capsys.readouterr().err


def test_report_links_the_explorer_and_shows_the_new_figures(report):
    root, study, _ = report
    out = root / "reports" / study.name
    text = (out / "README.md").read_text()
    assert "Interactive explorer: [explore.html](explore.html)" in text
    page = (out / "explore.html").read_text()
    assert '<script src="../plotly.min.js">' in page and (root / "reports" / "plotly.min.js").stat().st_size > 1e6
    for png in ("coverage_vs_budget.png", "detections_t.png"):
        assert f"]({png})" in text and (out / png).stat().st_size > 10_000
    assert "Heterogeneity-aware planners" not in text  # the mini study has only the paper's planners


def test_mrta_stop_sentence_counts_the_requeried_table(report):
    """The sentence on MRTA's coverage stop states the rows a 0.98 re-query of the table finds feasible."""
    from milpdesign.tables.store_access import study_tables

    root, study, summary = report
    assert summary.extras.coverage_stops == {"MRTA": {"S": 0.97}}  # 0.95 required on S, plus 0.02
    table = study_tables(study, load_catalog(), cache_dir=root / "cache", task="1", coverage=0.98)
    mrta = next(iter(table.values())).query("planner == 'MRTA'")
    text = (root / "reports" / study.name / "README.md").read_text()
    assert "MRTA runs are planned to stop at 97% coverage on map S" in text
    assert f"at 0.98, {int(mrta['feasible'].sum())} of {len(mrta)} rows." in text


def test_reachable_coverage_sentence_matches_the_dual_query(report):
    """The least cost budget the report states for the task's coverage within 600 s is where the dual
    query (an independent scan of the stored runs) first reaches that coverage."""
    from milpdesign.decisions.dual_query import NoBudgetDesign, maximize_study

    root, study, summary = report
    reach = summary.extras.reachable
    least = reach.least_cost_usd(600.0, reach.required)
    text = (root / "reports" / study.name / "README.md").read_text()
    assert f"{least:,.0f} USD within 600 s" in text
    catalog, cache = load_catalog(), root / "cache"
    at = maximize_study(study, catalog, measure="coverage", budgets={"max_cost_usd": least, "max_time_s": 600},
                        cache_dir=cache)
    assert at.best.value >= reach.required and at.best.point.cost_usd <= least
    try:
        below = maximize_study(study, catalog, measure="coverage", cache_dir=cache,
                               budgets={"max_cost_usd": least - 0.01, "max_time_s": 600}).best.value
    except NoBudgetDesign:
        below = 0.0
    assert below < reach.required


def test_detection_sentence_agrees_with_the_front(report):
    """The detection figure flies the detection task's knee; its k-th detection is that design's time."""
    root, study, summary = report
    task = study.tasks[1]
    knee = summary.result.fronts[task.name].knee()
    text = (root / "reports" / study.name / "README.md").read_text()
    sentence = (f"The figure flies {knee.fleet_label} with {knee.planner} ({knee.cost_usd:,.0f} USD), "
                f"the knee of the front of {task.name}.")
    assert sentence in text
    assert "is the design's mission time on the front." in text
