"""Report text invariants: the checker itself, a regenerated report, the committed reports, and a
`milpdesign run` on a catalog without ground V2."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

from tests.support.fronts import pt
from tests.support.reports import synthetic_result, write_report
from tests.support.synthetic import synthetic_design_table
from tests.support.text_checks import check_report_text

from milpdesign.cli import main
from milpdesign.decisions import analysis as an
from milpdesign.model.catalog import load_catalog
from milpdesign.model.front import Front
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.study import load_study
from milpdesign.report.study_report import LIST_LIMIT, SCREENSHOT, _section_tasks

ROOT = Path(__file__).resolve().parents[2]
# Sentences of the reports committed before the report was split into analysis and rendering.
OLD_CS2 = (
    "## Co-design against constrained design spaces\n"
    "\n"
    "fixed planner (AGD), fixed robots (aerial_l V1, aerial_m V2, ground V2) admit only designs of the co-design "
    "space.\n"
    "\n"
    "- fixed planner (AGD): 75 points; 39 are also co-design optimal and 36 are strictly dominated by co-design "
    "designs.\n"
    "\n"
    "Why (fixed planner (AGD)): at cruise, aerial_m and aerial_l and ground robots sweep a hectare for 1.9-8.3 Wh "
    "against nan-nan Wh for the others.\n"
)
OLD_CS4 = (
    "## Task uncertainty\n"
    "\n"
    "9 designs are Pareto-optimal only under Task 3: Task 1 and Task 2 by one fleet (under no other task): "
    "designs that pay off only when one fleet must serve every deployment.\n"
    "\n"
    "| design | planner |\n"
    "|---|---|\n"
    + "".join(f"| only under the last task {i} | AGD |\n" for i in range(1, 9))
    + "\n"
    "On the fronts themselves, 7 fleets appear under both tasks with different planners: "
    "1 aerial_m V1 (DARP -> MRTA); 3 aerial_m V1 (DARP -> AGD); 3 aerial_m V2 (DARP -> AGD); "
    "2 ground V1 (DARP -> AGD); 2 ground V2 (DARP -> AGD); 3 ground V1 (DARP -> AGD).\n"
)


def test_checker_finds_every_problem_of_the_old_reports():
    cs2 = check_report_text(OLD_CS2)
    assert sum("'nan'" in p for p in cs2) == 1
    assert sum("lower case" in p for p in cs2) == 2  # the intro sentence and the list item
    cs4 = check_report_text(OLD_CS4)
    assert any("states 9 designs but the table after it lists 8" in p for p in cs4)
    assert any("states 7 fleets but lists 6" in p for p in cs4)


@pytest.mark.parametrize("bad, what", [
    ("## A\n\n64 designs; 1 are strictly dominated.\n", "plural verb after 1"),
    ("## A\n\nThere is 1 designs here.\n", "plural noun after 1"),
    ("## A\n\nWe found 2 design.\n", "singular noun"),
    ("## A\n\nOf them 3 is dominated.\n", "singular verb"),
    ("## A\n\nThe list:\n\n## B\n\nText.\n", "nothing is listed"),
    ("## A\n\n## B\n\nText.\n", "section without content"),
    ("## A\n\nThe figures () are here.\n", "empty parentheses"),
    ("## A\n\nSweeps for NaN Wh.\n", "'nan'"),
    ("## A\n\nOn the fronts, 3 fleets differ (the first 2 of 4): a; b.\n", "first 2 of 4"),
    ("## A\n\n3 designs are listed:\n\n- one\n- two\n", "lists 2"),
])
def test_checker_flags(bad, what):
    assert any(what in p for p in check_report_text(bad)), check_report_text(bad)


@pytest.mark.parametrize("good", [
    "## A\n\n1 design is optimal and 0 are dominated; 2 designs are.\n",
    "## A\n\nOn the fronts, 9 fleets differ (the first 8 of 9): " + "; ".join("abcdefgh") + ".\n",
    "## A\n\n9 designs are special. By cost, the first 2 of 9 designs:\n\n| x |\n|---|\n| 1 |\n| 2 |\n",
    "## A\n\n- `front.csv`: a file.\n- aerial_m robots come first.\n- 3 aerial_l V1 is a fleet? Task 2 is hard.\n",
    "## A\n\nOf 1026 planner x fleet combinations, 1026 reach the task (Task 1: a; b); 64 designs are optimal.\n",
    "## A\n\nIndicators after normalising to [0, 1] (reference (1, 1, 1), higher is better; lower):\n\n| a |\n|---|\n",
])
def test_checker_accepts(good):
    assert check_report_text(good) == []


def test_regenerated_report_satisfies_the_invariants(tmp_path):
    catalog = load_catalog()
    study = load_study("tests/data/mini.toml")
    result, extras = synthetic = synthetic_result(study, catalog, sensitivity=True)
    out = tmp_path / study.name
    text = write_report(synthetic, catalog, out).read_text()
    assert check_report_text(text) == []
    assert extras.heterogeneity is None and "Heterogeneity-aware planners" not in text  # paper planners only
    assert "MRTA runs are planned to stop" not in text  # no re-queried threshold above MRTA's stop
    first = study.tasks[0].name
    s = an.tradeoff_summary(result.fronts[first], result.tables[first], study, catalog)
    assert s.space_rows < s.table_rows  # the synthetic table holds 3-robot fleets outside the limits
    assert f"Of {s.space_rows} planner x fleet combinations in the co-design space, {s.feasible_rows} reach" in text
    assert f"{s.table_rows} rows" in text and f"reads the {s.space_rows} inside the co-design limits" in text
    example = an.example_design(result.fronts[first])
    assert f"The {example.planner} plan executed" in text and (out / "trajectory.png").stat().st_size > 10_000
    assert "Interactive explorer: [explore.html](explore.html)" in text and SCREENSHOT not in text
    assert '<script src="../plotly.min.js">' in (out / "explore.html").read_text()
    assert (tmp_path / "plotly.min.js").stat().st_size > 1_000_000  # written once, beside the study folders
    assert "## Detections on map T" in text and (out / "detections_t.png").stat().st_size > 10_000


def test_report_keeps_the_explorer_screenshot_and_shows_it(tmp_path):
    """The PNG cleanup removes the report's old figures, not the committed screenshot, which the README shows."""
    catalog = load_catalog()
    study = load_study("tests/data/mini.toml")
    out = tmp_path / study.name
    out.mkdir()
    shot, stale = out / SCREENSHOT, out / "old_figure.png"
    shot.write_bytes(b"\x89PNG screenshot")
    stale.write_bytes(b"\x89PNG stale")
    text = write_report(synthetic_result(study, catalog), catalog, out).read_text()
    assert shot.read_bytes() == b"\x89PNG screenshot" and not stale.exists()
    assert f"]({SCREENSHOT})" in text and check_report_text(text) == []


def test_heterogeneity_section_only_with_new_planners(tmp_path):
    """A study with a planner beyond the paper's three gets the heterogeneity section, with its counts."""
    catalog = load_catalog()
    source = (ROOT / "tests" / "data" / "mini.toml").read_text()
    assert 'planners = ["AGD", "DARP", "MRTA"]' in source
    (tmp_path / "mini.toml").write_text(source.replace('planners = ["AGD", "DARP", "MRTA"]',
                                                       'planners = ["AGD", "DARP", "MRTA", "DARP-W"]'))
    study = load_study(tmp_path / "mini.toml")
    result, extras = synthetic = synthetic_result(study, catalog)
    assert extras.heterogeneity.new_planners == ("DARP-W",)
    text = write_report(synthetic, catalog, tmp_path / "reports" / study.name).read_text()
    assert "## Heterogeneity-aware planners (DARP-W) against the paper's (AGD, DARP, MRTA)" in text
    assert check_report_text(text) == []
    table = result.tables[study.tasks[0].name]
    robots = table[[c for c in table.columns if c.startswith("n_")]].sum(axis=1)
    darp_w = next(s for s in extras.heterogeneity.slower if s["planner"] == "DARP-W")
    assert darp_w["rows"] == int(((table["planner"] == "DARP-W") & (robots >= 2)).sum())  # rows with a sub-fleet
    assert f"| DARP-W | {darp_w['slower']} / {darp_w['rows']} |" in text


def test_cut_lists_say_how_many_they_list(tmp_path):
    """More fleets switching planner between the tasks than a sentence lists: it says how many it lists."""
    catalog = load_catalog()
    study = load_study("tests/data/mini.toml")
    n = LIST_LIMIT + 1
    one = [pt(100 + i, 1, 20 - i, "DARP", aerial_m=(i + 1, "V1")) for i in range(n)]
    two = [pt(100 + i, 1, 20 - i, "AGD", aerial_m=(i + 1, "V1")) for i in range(n)]
    fronts = dict(zip((t.name for t in study.tasks), (Front(OBJECTIVES, one), Front(OBJECTIVES, two),
                                                       Front(OBJECTIVES, [pt(1, 1, 1, ground=(1, "V1"))]))))
    tables = {t.name: synthetic_design_table(catalog, seed=i, max_per_type=1) for i, t in enumerate(study.tasks)}
    text = "## Task uncertainty\n\n" + "\n".join(_section_tasks(SimpleNamespace(study=study, fronts=fronts,
                                                                              tables=tables), tmp_path)[2:])
    assert (f"{n} fleets appear under both tasks with different planners (the first {LIST_LIMIT} of {n} fleets)"
            in text)
    assert check_report_text(text) == []


# skips a report folder being written (.name.tmp-*)
COMMITTED_READMES = sorted(p for p in (ROOT / "reports").glob("*/README.md") if not p.parent.name.startswith("."))


@pytest.mark.parametrize("readme", COMMITTED_READMES, ids=lambda p: p.parent.name)
def test_committed_reports_satisfy_the_invariants(readme):
    assert check_report_text(readme.read_text()) == []


TINY = """name = "tiny"
title = "Tiny study"
planners = ["AGD", "DARP"]

[[maps]]
name = "S"
width_m = 80
height_m = 120

[fleet]
types = ["aerial_m", "ground"]
max_per_type = { aerial_m = 1, ground = 1 }
max_total = 2

[[tasks]]
name = "coverage 90% on S"
requirements = [{ map = "S", coverage = 0.9 }]

[simulation]
cell_m = 4.0
seed = 0
"""


def test_run_with_a_catalog_without_ground_v2(tmp_path, capsys):
    """The example fleet comes from the study's own front: no KeyError for a catalog lacking ground V2."""
    data = tmp_path / "catalog"
    data.mkdir()
    source = ROOT / "data" / "catalogs"
    for name in ("battery.csv", "sensing.csv"):
        (data / name).write_text((source / name).read_text())
    rows = (source / "actuation.csv").read_text().splitlines()
    (data / "actuation.csv").write_text("\n".join(r for r in rows if not r.startswith("ground,V2")) + "\n")
    (tmp_path / "tiny.toml").write_text(TINY)
    assert main(["run", str(tmp_path / "tiny.toml"), "--data", str(data), "--cache", str(tmp_path / "cache"),
                 "--reports", str(tmp_path / "reports"), "--workers", "1"]) == 0
    text = (tmp_path / "reports" / "tiny" / "README.md").read_text()
    assert check_report_text(text) == []
    assert "ground V2" not in text and "ground V1" in text  # the front's example mixes aerial_m and ground V1


def test_unchanged_figures_are_not_redrawn_and_changed_ones_are(tmp_path, monkeypatch):
    """A second report from the same result re-plans nothing and rewrites none of the expensive
    figures (each PNG carries the digest of its inputs); a figure of other inputs is redrawn."""
    import milpdesign.decisions.examples as examples
    from milpdesign.report.figures import plot_front_projections

    catalog = load_catalog()
    study = load_study("tests/data/mini.toml")
    synthetic = synthetic_result(study, catalog)
    result = synthetic[0]
    out = tmp_path / study.name
    write_report(synthetic, catalog, out)
    kept = ("planners.png", "trajectory.png", "front_projections.png")
    before = {name: ((out / name).stat().st_mtime_ns, (out / name).read_bytes()) for name in kept}
    monkeypatch.setattr(examples, "plan_examples", lambda example: pytest.fail("re-planned an unchanged example"))
    write_report(synthetic, catalog, out)
    assert {name: ((out / name).stat().st_mtime_ns, (out / name).read_bytes()) for name in kept} == before
    front = result.fronts[study.tasks[0].name]
    path = out / "front_projections.png"
    plot_front_projections({"fewer": Front(front.objectives, front.points[:2])}, path)
    assert path.read_bytes() != before["front_projections.png"][1]
