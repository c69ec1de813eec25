"""A warm run (every run stored, the report already written) skips what it provably did before:
figures drawn from the same inputs are neither redrawn nor is matplotlib imported to check them,
the dual query sizes a design once per value, and a study's runs are listed once per process.
Each shortcut is checked against the path it replaces."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from simulation.evaluator import Evaluation
from simulation.store import RunSummary

from milpdesign.decisions.dual_query import DesignRuns, ReachableCoverage, reachable_curve
from milpdesign.model.catalog import load_catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.front import evaluate_design
from milpdesign.model.study import Requirement, load_study
from milpdesign.report import dual_figure, figures
from milpdesign.tables.study_runs import StudyRuns

ROOT = Path(__file__).resolve().parents[2]
CATALOG = load_catalog()


# --- the PNG digest reader ---------------------------------------------------------------------

def _png(path: Path, digest: str | None) -> Path:
    fig, ax = figures.pyplot().subplots(figsize=(1, 1))
    ax.plot([0, 1], [0, 1])
    return figures._save(fig, path, digest)


def test_digest_reader_agrees_with_pil_and_rejects_damaged_files(tmp_path):
    from PIL import Image

    digest = "ab" * 32
    path = _png(tmp_path / "a.png", digest)
    with Image.open(path) as image:
        assert image.text[figures.DIGEST_KEY] == digest  # what the reader replaces
    assert figures.drawn_from(path, digest)
    assert not figures.drawn_from(path, "cd" * 32)
    assert not figures.drawn_from(_png(tmp_path / "none.png", None), digest)
    assert not figures.drawn_from(tmp_path / "missing.png", digest)
    data = path.read_bytes()
    (tmp_path / "short.png").write_bytes(data[:40])
    assert not figures.drawn_from(tmp_path / "short.png", digest)
    at = data.index(digest.encode())  # one flipped byte in the digest chunk fails its CRC
    (tmp_path / "flipped.png").write_bytes(data[:at] + b"x" + data[at + 1:])
    assert not figures.drawn_from(tmp_path / "flipped.png", digest)
    (tmp_path / "text.png").write_text("not a png")
    assert not figures.drawn_from(tmp_path / "text.png", digest)


# --- a warm report in a fresh process ----------------------------------------------------------

STUDY_TOML = """
name = "warm"
title = "Warm report (test)"
planners = ["AGD", "DARP", "MRTA"]

[[maps]]
name = "S"
width_m = 120
height_m = 200

[fleet]
types = ["aerial_m", "aerial_l", "ground"]
max_per_type = { aerial_m = 1, aerial_l = 1, ground = 1 }
max_total = 2

[[tasks]]
name = "coverage 95% on S"
requirements = [{ map = "S", coverage = 0.95 }]

[[comparisons]]
name = "ground only"
types = ["ground"]

[simulation]
cell_m = 4.0
dt_s = 1.0
ds_m = 1.0
seed = 0
"""

REPORT = """
import json, sys
from pathlib import Path
from milpdesign.model.catalog import load_catalog
from milpdesign.model.study import load_study
from tests.support.reports import synthetic_result, write_report

catalog = load_catalog()
study = load_study(sys.argv[1])
write_report(synthetic_result(study, catalog), catalog, Path(sys.argv[2]))
print(json.dumps({m: m in sys.modules for m in ("matplotlib", "PIL")}))
"""


def _report(study_path: Path, out: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in sys.path if p]))
    proc = subprocess.run([sys.executable, "-c", REPORT, str(study_path), str(out)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_report_whose_figures_are_unchanged_never_loads_matplotlib(tmp_path):
    study_path = tmp_path / "warm.toml"
    study_path.write_text(STUDY_TOML)
    out = tmp_path / "reports" / "warm"
    assert _report(study_path, out) == {"matplotlib": True, "PIL": True}  # the first report draws
    figures_before = {p.name: p.read_bytes() for p in out.glob("*.png")}
    assert {"front_projections.png", "front_comparison.png", "planners.png", "trajectory.png"} <= set(figures_before)
    assert _report(study_path, out) == {"matplotlib": False, "PIL": False}
    assert {p.name: p.read_bytes() for p in out.glob("*.png")} == figures_before


# --- the dual query's figure -------------------------------------------------------------------

def _reach(shift: float = 0.0) -> ReachableCoverage:
    return ReachableCoverage("t", ("M",), 0.95, {300.0: (np.array([1000.0, 2000.0 + shift]), np.array([0.5, 0.9])),
                                                  600.0: (np.array([900.0]), np.array([0.97]))})


def test_the_reachable_coverage_figure_is_redrawn_only_when_its_curves_change(tmp_path, monkeypatch):
    path = tmp_path / "coverage_vs_budget.png"
    dual_figure.plot_reachable(_reach(), path)
    before = path.read_bytes()
    monkeypatch.setattr(dual_figure, "pyplot", lambda: pytest.fail("redrew an unchanged figure"))
    dual_figure.plot_reachable(_reach(), path)
    assert path.read_bytes() == before
    monkeypatch.undo()
    dual_figure.plot_reachable(_reach(shift=1e-9), path)  # one cost budget moved by a nano-dollar
    assert path.read_bytes() != before


# --- the dual query's candidates ---------------------------------------------------------------

def _summary(rng, key: str, types: list[str], scale_wh: float) -> RunSummary:
    """A stored run's summary: first-reach times of the 1001 coverage levels (the last ones maybe
    never reached, some repeated: a sweep covering several levels at once) and the energies by then."""
    steps = rng.choice([0.0, 0.5, 1.0, 2.0], size=1001, p=[0.3, 0.2, 0.3, 0.2])
    times = np.cumsum(steps) + rng.uniform(50, 400)
    reached = int(rng.integers(900, 1002))
    times[reached:] = math.inf
    level = {t: np.cumsum(rng.uniform(0, scale_wh / 1000, 1001)).astype(np.float32) for t in types}
    final = {t: float(v[-1]) * 1.01 for t, v in level.items()}
    ev = Evaluation(np.arange(1001) / 1000, times, reached / 1000, np.zeros(0), np.zeros((0, 0)))
    return RunSummary(key, "ok", "", ev, level, final)


def _design_runs(seed: int) -> DesignRuns:
    rng = np.random.default_rng(seed)
    designs = []
    for i in range(60):
        groups = [(t, str(rng.choice(CATALOG.variants(t))), int(rng.integers(1, 4)))
                  for t in CATALOG.robot_types if rng.random() < 0.6] or [("ground", "V1", 1)]
        fleet = Fleet.of(groups)
        # some fleets need more energy than any battery within m_max holds: no candidate
        scale = float(rng.choice([50.0, 400.0, 5000.0]))
        designs.append((str(rng.choice(["AGD", "DARP"])), fleet,
                        [_summary(rng, f"k{i}", [t for t, _, _ in fleet.groups], scale)]))
    return DesignRuns("coverage", "t", [Requirement("M", coverage=0.95)], designs, {})


def _as_tuples(candidates) -> list:
    return [(c.value, c.point.cost_usd, c.point.energy_wh, c.point.time_s, c.point.planner,
             {t: (d.count, d.actuation, d.battery, d.capacity_wh) for t, d in c.point.types.items()})
            for c in candidates]


@pytest.mark.parametrize("seed", range(4))
def test_candidates_remembered_per_value_equal_the_fresh_ones_bit_for_bit(seed):
    runs = _design_runs(seed)
    sized = {}
    budgets = (0.0, 120.0, 300.0, 600.0, 600.0, 1200.0, math.inf)
    for time_s in budgets:
        fresh = runs.candidates(CATALOG, time_s)
        assert _as_tuples(runs.candidates(CATALOG, time_s, sized)) == _as_tuples(fresh)
        curve_fresh, curve_sized = reachable_curve(runs, CATALOG, time_s), reachable_curve(runs, CATALOG, time_s, sized)
        assert [a.tolist() for a in curve_sized] == [a.tolist() for a in curve_fresh]
        for c in fresh:  # the point's sums from the sized robots are evaluate_design's, bit for bit
            again = evaluate_design(CATALOG, c.point.planner, c.point.types, c.point.time_s)
            assert (again.cost_usd, again.energy_wh) == (c.point.cost_usd, c.point.energy_wh)
    assert len(sized) < len(runs.designs) * len(budgets)  # values repeat across budgets: sized once
    assert any(v is None for v in sized.values()) and any(v is not None for v in sized.values())


@pytest.mark.parametrize("seed", range(4))
def test_reachable_curve_skipping_dominated_designs_is_the_running_best_over_every_candidate(seed):
    runs = _design_runs(seed)
    skipped = 0
    for time_s in (0.0, 120.0, 300.0, 600.0, 1200.0, math.inf):
        every = sorted(runs.candidates(CATALOG, time_s), key=lambda c: (c.point.cost_usd, -c.value))
        costs, values, best = [], [], -math.inf
        for c in every:  # the definition: a step wherever the best value so far rises
            if c.value > best:
                best = c.value
                costs.append(c.point.cost_usd)
                values.append(c.value)
        sized = {}
        curve = reachable_curve(runs, CATALOG, time_s, sized)
        assert curve[0].tolist() == costs and curve[1].tolist() == values
        skipped += len(runs.values(time_s)) - len(sized)
    floors = runs.floors_usd(CATALOG)
    for i, value in runs.values(math.inf):  # a floor never exceeds the cost, in floating point too
        c = runs.candidate(CATALOG, i, value, {})
        assert c is None or floors[i] <= c.point.cost_usd
    assert skipped > 0


# --- a study's runs ----------------------------------------------------------------------------

def test_study_runs_list_every_fleet_planner_and_map_and_filter_by_map():
    study = load_study(ROOT / "tests" / "data" / "mini.toml")
    runs = StudyRuns.build(study, CATALOG)
    assert len(runs.nominal) == len(study.fleets(CATALOG)) * len(study.planners) * len(study.task_maps())
    assert len({s.key for *_, s in runs.nominal}) == len(runs.nominal)  # no run twice
    other = StudyRuns.build(load_study(ROOT / "tests" / "data" / "mini.toml"), CATALOG)  # an equal study
    assert [(f, p, m, s.key) for f, p, m, s in other.nominal] == [(f, p, m, s.key) for f, p, m, s in runs.nominal]
    assert [m for *_, m, _ in runs.on_maps(["S"])] == ["S"] * (len(runs.nominal) // 2)
    assert runs.specs() == [s for *_, s in runs.nominal]  # no sampled missions


def test_a_warm_main_job_builds_the_runs_once_and_opens_the_store_once(tmp_path, monkeypatch):
    """One value per job: the study's runs are built once and the store opened once, then passed down."""
    import milpdesign.api.jobs as jobs
    import milpdesign.tables.store_access as store_access
    import milpdesign.tables.study_runs as study_runs_module

    study = load_study(ROOT / "tests" / "data" / "mini.toml")
    cache, reports = tmp_path / "cache", tmp_path / "reports"
    jobs.run_study(study, CATALOG, cache_dir=cache, workers=1, reports_dir=reports, progress=False)
    builds, opens = [], []
    real_build, real_open = study_runs_module.StudyRuns.build.__func__, store_access.ResultStore.open.__func__
    monkeypatch.setattr(study_runs_module.StudyRuns, "build",
                        classmethod(lambda cls, *a: builds.append(1) or real_build(cls, *a)))
    monkeypatch.setattr(store_access.ResultStore, "open",
                        classmethod(lambda cls, *a, **k: opens.append(1) or real_open(cls, *a, **k)))
    outcome = jobs.run_study(study, CATALOG, cache_dir=cache, workers=1, reports_dir=reports, progress=False)
    assert outcome.simulation.done == 0 and (len(builds), len(opens)) == (1, 1)
