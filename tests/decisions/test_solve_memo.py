"""Remembered fronts and cross-checks: an entry is reused only for the same problem, objectives,
solvers and solver code, gives back the very front that was solved, and a warm solve_study runs
no solver at all."""
from __future__ import annotations

import dataclasses
import json

import pytest

from tests.support.synthetic import synthetic_design_table

from milpdesign.decisions import solve_memo, study_fronts
from milpdesign.model.catalog import load_catalog
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import DesignProblem
from milpdesign.solvers import solve

CATALOG = load_catalog()


def _problem(seed: int = 1) -> DesignProblem:
    return DesignProblem(synthetic_design_table(CATALOG, seed=seed, max_per_type=2), CATALOG)


def test_keys_change_with_every_input_and_only_then():
    problem = _problem()
    digest = solve_memo.problem_digest(problem)
    key = solve_memo.front_key(digest, OBJECTIVES, "milp")
    assert key == solve_memo.front_key(solve_memo.problem_digest(_problem()), OBJECTIVES, "milp")
    table = problem.table.copy()
    table.iloc[0, table.columns.get_loc("time_s")] *= 1.0 + 1e-12  # one time, in its last bits
    changed = [DesignProblem(table, CATALOG),
               dataclasses.replace(problem, constraints=dataclasses.replace(problem.constraints, max_total=3))]
    keys = {solve_memo.front_key(solve_memo.problem_digest(p), OBJECTIVES, "milp") for p in changed}
    keys |= {solve_memo.front_key(digest, OBJECTIVES[:2], "milp"),
             solve_memo.front_key(digest, OBJECTIVES, "antichain"),
             solve_memo.cross_check_key(digest, OBJECTIVES, "milp", "antichain"),
             solve_memo.cross_check_key(digest, OBJECTIVES, "milp", "enumerate")}
    assert key not in keys and len(keys) == 6


def test_solver_code_or_library_change_invalidates(monkeypatch):
    digest = solve_memo.problem_digest(_problem())
    key = solve_memo.front_key(digest, OBJECTIVES, "milp")
    monkeypatch.setattr(solve_memo, "solver_code_digest", lambda: "another version")
    assert solve_memo.front_key(digest, OBJECTIVES, "milp") != key
    assert "highspy" in solve_memo.LIBRARIES


def test_a_remembered_front_is_the_solved_one_bit_for_bit(tmp_path):
    problem = _problem(3)
    solved, solve_s = solve_memo.solve(tmp_path, problem, "milp", OBJECTIVES)
    again, again_s = solve_memo.solve(tmp_path, problem, "milp", OBJECTIVES)
    assert again_s == solve_s > 0 and again.solver == solved.solver and again.stats == solved.stats
    assert again.points == solved.points and len(solved.points) > 3
    assert again.to_frame(CATALOG.robot_types).equals(solved.to_frame(CATALOG.robot_types))


def test_entry_round_trip_keeps_last_bit_values(tmp_path):
    problem = _problem(6)
    front = solve(problem, "milp")
    digest = solve_memo.problem_digest(problem)
    key = solve_memo.front_key(digest, OBJECTIVES, "milp")
    solve_memo._remember(tmp_path, key, "front", digest, solve_memo._front_entry(front, 0.1 + 0.2))
    solve_memo._LOADED.clear()
    back, solve_s = solve_memo._recall(tmp_path, key, "front", digest,
                                       lambda content: solve_memo._front(content, problem, OBJECTIVES))
    assert back.points == front.points and solve_s == 0.1 + 0.2 and back.stats == front.stats
    assert list(back.stats) == list(front.stats)  # in the solver's order


def test_unreadable_or_foreign_files_are_misses(tmp_path):
    problem = _problem(4)
    digest = solve_memo.problem_digest(problem)
    key = solve_memo.front_key(digest, OBJECTIVES, "milp")
    (tmp_path / solve_memo.FILE_NAME).write_text("not json")
    front, _ = solve_memo.solve(tmp_path, problem, "milp", OBJECTIVES)  # solved: the file was unreadable
    assert key in json.loads((tmp_path / solve_memo.FILE_NAME).read_text())["entries"]
    (tmp_path / solve_memo.FILE_NAME).write_text(json.dumps({key: {"points": "foreign"}}))
    solve_memo._LOADED.clear()
    assert solve_memo._entries(tmp_path) == {}
    again, _ = solve_memo.solve(tmp_path, problem, "milp", OBJECTIVES)
    assert again.points == front.points


def _keys(folder) -> list:
    return list(json.loads((folder / solve_memo.FILE_NAME).read_text())["entries"])


def test_the_file_keeps_the_newest_entries(tmp_path, monkeypatch):
    monkeypatch.setattr(solve_memo, "MAX_ENTRIES", 3)
    for i in range(5):
        solve_memo._remember(tmp_path, f"k{i}", "cross-check", "d", [])
    assert _keys(tmp_path) == ["k2", "k3", "k4"]
    solve_memo._remember(tmp_path, "k2", "cross-check", "d", ["again"])  # re-remembered: now the newest
    assert _keys(tmp_path) == ["k3", "k4", "k2"]
    monkeypatch.setattr(solve_memo, "MAX_ENTRIES", 100)
    monkeypatch.setattr(solve_memo, "MAX_BYTES", 4000)
    for i in range(40):
        solve_memo._remember(tmp_path, f"big{i}", "cross-check", "d", ["x" * 100])
    kept = _keys(tmp_path)
    assert (tmp_path / solve_memo.FILE_NAME).stat().st_size <= 4000 and 1 < len(kept) < 40 and "big39" in kept
    assert kept == [f"big{i}" for i in range(40 - len(kept), 40)]  # the newest, in order


def test_an_unwritable_folder_remembers_nothing(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    front, _ = solve_memo.solve(blocker / "store", _problem(5), "milp", OBJECTIVES)  # a folder under a file
    assert front.points and not (blocker / "store").exists()


@pytest.mark.parametrize("solver", ["milp", "antichain"])
def test_warm_solve_study_runs_no_solver(tmp_path, monkeypatch, solver):
    table = synthetic_design_table(CATALOG, seed=2, max_per_type=2)
    monkeypatch.setattr(study_fronts, "tables_at_risk", lambda *a, **k: ({"task": table}, {}))
    monkeypatch.setattr(study_fronts, "select_tasks", lambda study, task: [None])
    study = type("S", (), {"constraints": DesignProblem(table, CATALOG).constraints, "tasks": [object()],
                           "comparisons": []})()
    from milpdesign import solvers
    calls = []
    real = solvers.solve
    monkeypatch.setattr(solvers, "solve", lambda p, s, o: calls.append(s) or real(p, s, o))
    first = study_fronts.solve_study(study, CATALOG, cache_dir=tmp_path, solver=solver, cross_check=True)
    assert len(calls) == 2 and calls[0] == solver and first.cross_check == {"task": []}
    second = study_fronts.solve_study(study, CATALOG, cache_dir=tmp_path, solver=solver, cross_check=True)
    assert len(calls) == 2 and second.cross_check == first.cross_check
    assert second.fronts["task"].points == first.fronts["task"].points
    assert second.solve_s == first.solve_s
