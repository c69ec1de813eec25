"""The dual query (most coverage / targets within cost and time budgets) against the primal MILP.

Duality gives an independent check: the dual's value v is the largest threshold whose primal query
(a design table at coverage v, least cost under the same budgets, solved by the MILP) is feasible,
and that primal's least cost is the dual design's cost. The tests scan the thresholds around v with
the MILP on a small simulated study.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from simulation.store import ResultStore

from milpdesign.cli import main
from milpdesign.decisions.dual_query import NoBudgetDesign, best_design, load_design_runs, reachable_curve
from milpdesign.model.catalog import load_catalog
from milpdesign.model.problem import DesignProblem
from milpdesign.model.study import Requirement, Task, load_study
from milpdesign.solvers.milp_model import DesignMILP
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.store_access import simulate_study

STUDY = "tests/data/mini.toml"
CATALOG = load_catalog()


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    cache = tmp_path_factory.mktemp("dual") / "cache"
    study = load_study(STUDY)
    simulate_study(study, CATALOG, cache_dir=cache, workers=2, progress=False)
    with ResultStore.open(cache) as s:
        yield study, s, cache


def primal_least_cost(study, store, requirement, budgets):
    """Least cost of a design meeting ``requirement`` within ``budgets`` (the MILP), or None."""
    table = build_design_table(study, Task("primal", (requirement,)), CATALOG, store)
    point = DesignMILP(DesignProblem(table, CATALOG, study.constraints.with_budgets(**budgets))).minimize("cost_usd")
    return None if point is None else point.cost_usd


def _budget_grid(runs, n=4):
    """Time and cost budgets spread over the designs' own ranges (some too tight for any design)."""
    times = sorted(float(np.max(t[np.isfinite(t)])) for _, _, results in runs.designs for r in results[:1]
                   for t in [np.asarray(r.evaluation.coverage_times_s)])  # when each run covers its most
    costs = [c.point.cost_usd for c in runs.candidates(CATALOG, math.inf)]
    t_grid = np.quantile(times, np.linspace(0.1, 0.9, n))
    c_grid = np.quantile(costs, np.linspace(0.0, 0.8, n)) * 1.001
    return [(float(c), float(t)) for c in c_grid for t in t_grid]


def test_most_coverage_is_the_primal_feasibility_boundary(store):
    study, s, _ = store
    task = study.tasks[0]
    runs = load_design_runs(study, CATALOG, s, "coverage", task)
    cmap = task.requirements[0].map
    answered = 0
    energies = sorted(c.point.energy_wh for c in runs.candidates(CATALOG, math.inf))
    for i, (cost, time_s) in enumerate(_budget_grid(runs)):
        budgets = {"max_cost_usd": cost, "max_time_s": time_s}
        if i % 3 == 1:  # every third case also bounds the energy (at the designs' median)
            budgets["max_energy_wh"] = energies[len(energies) // 2]
        try:
            answer = best_design(runs, CATALOG, **budgets)
        except NoBudgetDesign:
            assert primal_least_cost(study, s, Requirement(cmap, coverage=0.001), budgets) is None
            continue
        answered += 1
        v = answer.best.value
        assert answer.best.point.cost_usd <= cost and answer.best.point.time_s <= time_s
        assert answer.best.point.energy_wh <= budgets.get("max_energy_wh", math.inf)
        least = primal_least_cost(study, s, Requirement(cmap, coverage=v), budgets)
        assert least == pytest.approx(answer.best.point.cost_usd, rel=1e-6)
        if v < 1:
            assert primal_least_cost(study, s, Requirement(cmap, coverage=round(v + 0.001, 3)), budgets) is None
    assert answered >= 4


def test_most_targets_is_the_primal_feasibility_boundary(store):
    study, s, _ = store
    task = study.tasks[1]  # detect 2 of 3 on T (delta 0.9)
    runs = load_design_runs(study, CATALOG, s, "targets", task)
    delta, tmap = task.requirements[0].detect_delta, task.requirements[0].map
    values = set()
    for cost, time_s in _budget_grid(runs):
        budgets = {"max_cost_usd": cost, "max_time_s": time_s}
        try:
            answer = best_design(runs, CATALOG, **budgets)
        except NoBudgetDesign:
            continue
        k = int(answer.best.value)
        values.add(k)
        if k:
            least = primal_least_cost(study, s, Requirement(tmap, detect_k=k, detect_delta=delta), budgets)
            assert least == pytest.approx(answer.best.point.cost_usd, rel=1e-6)
        if k < 3:
            assert primal_least_cost(study, s, Requirement(tmap, detect_k=k + 1, detect_delta=delta), budgets) is None
    assert len(values) >= 2  # the grid reaches different answers


def test_reachable_curve_is_the_running_best(store):
    study, s, _ = store
    runs = load_design_runs(study, CATALOG, s, "coverage")
    for time_s in (30.0, 120.0):
        costs, values = reachable_curve(runs, CATALOG, time_s)
        assert len(costs) >= 2 and np.all(np.diff(costs) > 0) and np.all(np.diff(values) > 0)
        for c, v in zip(costs, values):  # each step is the dual answer at that cost budget
            assert best_design(runs, CATALOG, max_cost_usd=c, max_time_s=time_s).best.value == v
        with pytest.raises(NoBudgetDesign, match="below the least cost"):
            best_design(runs, CATALOG, max_cost_usd=costs[0] * 0.999, max_time_s=time_s)


def test_cli_maximize(store, capsys):
    study, s, cache = store
    runs = load_design_runs(study, CATALOG, s, "coverage")
    expected = best_design(runs, CATALOG, max_cost_usd=5000, max_time_s=60)
    args = ["query", STUDY, "--maximize", "coverage", "--max-cost-usd", "5000", "--max-time-s", "60",
            "--cache", str(cache)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert f"coverage: {expected.best.value:.3f}" in out and f"cost_usd: {expected.best.point.cost_usd:.2f}" in out
    assert main(["query", STUDY, "--maximize", "coverage", "--max-cost-usd", "1", "--max-time-s", "60",
                 "--cache", str(cache)]) == 1
    assert capsys.readouterr().err.startswith("no design meets the budgets: ")
    assert main(["query", STUDY, "--maximize", "coverage", "--max-time-s", "60", "--cache", str(cache)]) == 2
    assert "--max-cost-usd" in capsys.readouterr().err
    assert main(["query", STUDY, "--task", "1", "--maximize", "targets", "--max-cost-usd", "5000",
                 "--max-time-s", "60", "--cache", str(cache)]) == 2
    assert "no detection requirement" in capsys.readouterr().err
    assert main(["query", STUDY, "--task", "2", "--maximize", "targets", "--max-cost-usd", "5000",
                 "--max-time-s", "600", "--cache", str(cache)]) == 0
    assert "targets: " in capsys.readouterr().out


def test_coverage_budget_figure(store, tmp_path):
    from milpdesign.decisions.dual_query import reachable_coverage
    from milpdesign.report.dual_figure import plot_reachable
    study, s, _ = store
    png = plot_reachable(reachable_coverage(study, CATALOG, s, time_budgets_s=(30, 120)), tmp_path / "reach.png")
    assert png == tmp_path / "reach.png" and png.stat().st_size > 10_000
    assert Path(png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_coverage_reached_by_a_time_is_the_last_level_at_or_before_it():
    """_value_at's binary search over the (non-decreasing) level times against the definition:
    the last level whose time is <= the budget, with repeated times, unreached (inf) levels, a
    budget exactly on a level time and one before every level."""
    from types import SimpleNamespace

    from milpdesign.decisions.dual_query import _value_at

    times = np.array([0.0, 0.0, 5.0, 5.0, 5.0, 9.5, 12.0, math.inf, math.inf])
    run = SimpleNamespace(evaluation=SimpleNamespace(coverage_times_s=times))
    for budget in (-1.0, 0.0, 4.9, 5.0, 9.5, 11.0, 12.0, 1e9, math.inf):
        last = np.flatnonzero(times <= budget)
        want = int(last[-1]) / (len(times) - 1) if len(last) else 0.0
        assert _value_at(run, "coverage", None, budget) == want, budget
