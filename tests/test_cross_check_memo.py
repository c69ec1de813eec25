"""The remembered cross-check: a verdict is reused only for the same problem, objectives, solvers
and solver code, and a warm solve_study does not run the cross-check solver again."""
from __future__ import annotations

import dataclasses

import pytest

from tests.synthetic import synthetic_design_table

from milpdesign.decisions import cross_check_memo, study_fronts
from milpdesign.model.catalog import load_catalog
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import DesignProblem

CATALOG = load_catalog()


def _problem(seed: int = 1) -> DesignProblem:
    return DesignProblem(synthetic_design_table(CATALOG, seed=seed, max_per_type=2), CATALOG)


def test_key_changes_with_every_input_and_only_then():
    problem = _problem()
    key = cross_check_memo.problem_key(problem, OBJECTIVES, "milp", "antichain")
    assert key == cross_check_memo.problem_key(_problem(), OBJECTIVES, "milp", "antichain")
    table = problem.table.copy()
    table.iloc[0, table.columns.get_loc("time_s")] *= 1.0 + 1e-12  # one time, in its last bits
    changed = [DesignProblem(table, CATALOG),
               dataclasses.replace(problem, constraints=dataclasses.replace(problem.constraints, max_total=3))]
    keys = {cross_check_memo.problem_key(p, OBJECTIVES, "milp", "antichain") for p in changed}
    keys |= {cross_check_memo.problem_key(problem, OBJECTIVES[:2], "milp", "antichain"),
             cross_check_memo.problem_key(problem, OBJECTIVES, "antichain", "milp")}
    assert key not in keys and len(keys) == 4


def test_recall_returns_what_was_remembered_and_misses_otherwise(tmp_path):
    assert cross_check_memo.recall(tmp_path, "k") is None
    cross_check_memo.remember(tmp_path, "k", [])
    cross_check_memo.remember(tmp_path, "j", ["point 0: (1, 2, 3) vs (1, 2, 4)"])
    assert cross_check_memo.recall(tmp_path, "k") == []
    assert cross_check_memo.recall(tmp_path, "j") == ["point 0: (1, 2, 3) vs (1, 2, 4)"]
    (tmp_path / cross_check_memo.FILE_NAME).write_text("not json")
    assert cross_check_memo.recall(tmp_path, "k") is None


def test_solver_code_change_invalidates(monkeypatch):
    problem = _problem()
    key = cross_check_memo.problem_key(problem, OBJECTIVES, "milp", "antichain")
    monkeypatch.setattr(cross_check_memo, "solver_code_digest", lambda: "another version")
    assert cross_check_memo.problem_key(problem, OBJECTIVES, "milp", "antichain") != key


@pytest.mark.parametrize("solver", ["milp", "antichain"])
def test_warm_solve_study_skips_the_cross_check_solver(tmp_path, monkeypatch, solver):
    table = synthetic_design_table(CATALOG, seed=2, max_per_type=2)
    monkeypatch.setattr(study_fronts, "tables_at_risk", lambda *a, **k: ({"task": table}, {}))
    monkeypatch.setattr(study_fronts, "select_tasks", lambda study, task: [None])
    study = type("S", (), {"constraints": DesignProblem(table, CATALOG).constraints, "tasks": [object()],
                           "comparisons": []})()
    calls = []
    real = study_fronts.solve
    monkeypatch.setattr(study_fronts, "solve", lambda p, s, o: calls.append(s) or real(p, s, o))
    first = study_fronts.solve_study(study, CATALOG, cache_dir=tmp_path, solver=solver, cross_check=True)
    assert len(calls) == 2 and first.cross_check == {"task": []}
    second = study_fronts.solve_study(study, CATALOG, cache_dir=tmp_path, solver=solver, cross_check=True)
    assert calls == [solver, calls[1], solver] and second.cross_check == first.cross_check
