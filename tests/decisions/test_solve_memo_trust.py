"""A solve memo that cannot lie: a remembered front or verdict is used only when its entry is
intact (checksum), bound to its key and problem, decoded strictly, and every point is an
admissible design of the current design table that recomputes to the same cost, energy and time,
with nothing admissible left undominated. Anything else is a miss with one warning and the
problem is solved again: never a traceback, a hang or a wrong answer, even for entries changed
and resealed with a matching checksum."""
from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from simulation.errors import StoreError
from simulation.store import ResultStore
from simulation.tabulation import tabulate
from tests.support.deadline import deadline
from tests.support.store_fakes import fake_run
from tests.support.synthetic import synthetic_design_table

from milpdesign import solvers
from milpdesign.cli import main
from milpdesign.decisions import solve_memo
from milpdesign.model.catalog import load_catalog
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.problem import Constraints, DesignProblem
from milpdesign.model.side_constraints import SideConstraints
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import study_runs

CATALOG = load_catalog()
PROBLEM = DesignProblem(synthetic_design_table(CATALOG, seed=11, max_per_type=2), CATALOG)
TRUTH = solvers.solve(PROBLEM, "milp")
MINI = str(Path(__file__).resolve().parents[1] / "data" / "mini.toml")



@pytest.fixture
def counted(monkeypatch):
    """Solver calls, answered with the exact front (TRUTH) for PROBLEM."""
    calls = []
    real = solvers.solve

    def solve(problem, solver, objectives=OBJECTIVES):
        calls.append(solver)
        return TRUTH if problem is PROBLEM and solver == "milp" else real(problem, solver, objectives)
    monkeypatch.setattr(solvers, "solve", solve)
    return calls


def remembered(folder: Path) -> Path:
    """A folder whose memo holds PROBLEM's front, solved once."""
    solve_memo._LOADED.clear()
    solve_memo.solve(folder, PROBLEM, "milp", OBJECTIVES)
    return folder / solve_memo.FILE_NAME


def rewrite(path: Path, change_text=None, change_content=None) -> None:
    """Change every entry of the memo: its text (checksum left stale) or its content (resealed)."""
    top = json.loads(path.read_text())
    for key, (checksum, text) in top["entries"].items():
        if change_text is not None:
            top["entries"][key] = [checksum, change_text(text)]
        else:
            entry = json.loads(text)
            content = change_content(entry["content"])
            sealed_text = json.dumps({**entry, "content": content}, separators=(",", ":"))
            top["entries"][key] = [solve_memo.hashlib.sha256(sealed_text.encode()).hexdigest(), sealed_text]
    path.write_text(json.dumps(top))
    solve_memo._LOADED.clear()


def solve_again(folder: Path, caplog) -> tuple:
    caplog.clear()
    with deadline(), caplog.at_level(logging.WARNING, logger="milpdesign"):
        front, _ = solve_memo.solve(folder, PROBLEM, "milp", OBJECTIVES)
    warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    return front, warnings


def points(mutate):
    def change(content):
        content["points"] = mutate(content["points"])
        return content
    return change


def each_point(mutate):
    def change(ps):
        for p in ps:
            mutate(p)
        return ps
    return points(change)


RESEALED = {
    "every cost divided by 10": each_point(lambda p: p.__setitem__(0, p[0] / 10)),
    "one cost one bit lower": each_point(lambda p: p.__setitem__(0, p[0] - abs(p[0]) * 2 ** -52)),
    "every energy halved": each_point(lambda p: p.__setitem__(1, p[1] / 2)),
    "every time minus one second": each_point(lambda p: p.__setitem__(2, p[2] - 1)),
    "points cut to one": points(lambda ps: ps[:1]),
    "points cut to none": points(lambda ps: []),
    "the last point dropped": points(lambda ps: ps[:-1]),
    "a dominated point added": points(lambda ps: [*ps, [ps[0][0] + 1, *ps[0][1:]]]),
    "a count of 1e999": each_point(lambda p: p[4][0].__setitem__(1, 1e999)),
    "a count of 5 (no such design)": each_point(lambda p: p[4][0].__setitem__(1, 5)),
    "a count of 2.0": each_point(lambda p: p[4][0].__setitem__(1, 2.0)),
    "a count of true": each_point(lambda p: p[4][0].__setitem__(1, True)),
    "a negative count": each_point(lambda p: p[4][0].__setitem__(1, -1)),
    "another battery": each_point(lambda p: [d.__setitem__(3, "LiPo" if d[3] != "LiPo" else "NiMH")
                                             for d in p[4] if d[1]]),
    "an unknown battery": each_point(lambda p: [d.__setitem__(3, "unobtainium") for d in p[4] if d[1]]),
    "another planner": each_point(lambda p: p.__setitem__(3, "AGD" if p[3] != "AGD" else "DARP")),
    "a robot type dropped": each_point(lambda p: p.__setitem__(4, p[4][1:])),
    "an actuation for an absent type": each_point(lambda p: [d.__setitem__(2, "V1") for d in p[4] if not d[1]]),
    "a capacity for an absent type": each_point(lambda p: [d.__setitem__(4, 1.0) for d in p[4] if not d[1]]),
    "types renamed": each_point(lambda p: [d.__setitem__(0, d[0] + "x") for d in p[4]]),
    "objectives a string": lambda c: {**c, "objectives": "cost_usd"},
    "objectives of another front": lambda c: {**c, "objectives": ["cost_usd", "time_s"]},
    "stats a list": lambda c: {**c, "stats": []},
    "a negative solve time": lambda c: {**c, "solve_s": -1.0},
    "a field missing": lambda c: {k: v for k, v in c.items() if k != "solver"},
    "not a front": lambda c: [c],
}


@pytest.mark.parametrize("case", list(RESEALED))
def test_a_changed_and_resealed_front_is_a_miss_with_one_warning(case, tmp_path, counted, caplog):
    rewrite(remembered(tmp_path), change_content=RESEALED[case])
    front, warnings = solve_again(tmp_path, caplog)
    assert front.points == TRUTH.points
    assert counted == ["milp", "milp"]  # solved again
    assert len(warnings) == 1 and "not used" in warnings[0] and solve_memo.FILE_NAME in warnings[0], warnings


def test_an_intact_entry_is_used_without_a_warning(tmp_path, counted, caplog):
    remembered(tmp_path)
    solve_memo._LOADED.clear()
    front, warnings = solve_again(tmp_path, caplog)
    assert front.points == TRUTH.points and counted == ["milp"] and warnings == []


SIDE = {"none": SideConstraints(), "one battery technology (coupled)": SideConstraints(same_battery_technology=True),
        "fleet mass (coupled)": SideConstraints(max_fleet_mass_kg=12.0),
        "per-battery limit": SideConstraints(max_battery_wh={"LiPo": 100.0}),
        "count limits": SideConstraints(min_robots={"ground": 1}, max_robot_types=2)}


@pytest.mark.parametrize("solver, objectives", [("milp", OBJECTIVES), ("antichain", OBJECTIVES),
                                                ("enumerate", OBJECTIVES), ("milp", ("cost_usd", "time_s"))])
@pytest.mark.parametrize("side", list(SIDE))
def test_an_intact_front_is_a_hit_for_every_solver_and_constraint(side, solver, objectives, tmp_path, monkeypatch,
                                                                  caplog):
    """No false misses: what a solver answered passes every check, under budgets and side constraints."""
    if solver == "antichain" and (SIDE[side].limits_batteries or SIDE[side].coupled):
        pytest.skip("the antichain solver does not take per-battery or coupled side constraints")
    table = synthetic_design_table(CATALOG, seed=13, max_per_type=2)
    problem = DesignProblem(table, CATALOG, Constraints(max_cost_usd=9000.0, side=SIDE[side]))
    solve_memo._LOADED.clear()
    first, _ = solve_memo.solve(tmp_path, problem, solver, objectives)
    monkeypatch.setattr(solvers, "solve", lambda *a: pytest.fail("solved again"))
    solve_memo._LOADED.clear()
    with caplog.at_level(logging.WARNING, logger="milpdesign"):
        again, _ = solve_memo.solve(tmp_path, problem, solver, objectives)
    assert again.points == first.points and len(first.points) > 1 and caplog.text == ""


RAW_TEXT = {
    "a cost divided by 10 (checksum stale)": lambda t: t.replace("[", "[0.1,", 3),
    "NaN for a number": lambda t: t.replace('"solve_s":', '"solve_s":NaN,"x":', 1),
    "a string cut short": lambda t: t[:len(t) // 2],
}


@pytest.mark.parametrize("case", list(RAW_TEXT))
def test_edited_entry_text_is_a_miss(case, tmp_path, counted, caplog):
    rewrite(remembered(tmp_path), change_text=RAW_TEXT[case])
    front, warnings = solve_again(tmp_path, caplog)
    assert front.points == TRUTH.points and counted == ["milp", "milp"] and len(warnings) == 1


SEALED_TEXT = {  # resealed texts a well-behaved writer never produces
    "NaN": lambda t: t.replace('"solve_s":', '"solve_s":NaN,"y":', 1),
    "Infinity": lambda t: t.replace('"solve_s":', '"solve_s":-Infinity,"y":', 1),
    "1e999": lambda t: t.replace('"solve_s":', '"solve_s":1e999,"y":', 1),
    "a 5000-digit integer": lambda t: t.replace('"solve_s":', '"solve_s":' + "9" * 5000 + ',"y":', 1),
    "200,000 nested brackets": lambda t: t.replace('"solve_s":', '"solve_s":' + "[" * 200_000 + "]" * 200_000
                                                   + ',"y":', 1),
    "another problem's digest": lambda t: t.replace('"digest":"', '"digest":"0', 1),
    "another kind": lambda t: t.replace('"kind":"front"', '"kind":"cross-check"', 1),
}


@pytest.mark.parametrize("case", list(SEALED_TEXT))
def test_resealed_entries_that_do_not_decode_strictly_are_misses(case, tmp_path, counted, caplog):
    path = remembered(tmp_path)
    top = json.loads(path.read_text())
    for key, (_, text) in top["entries"].items():
        text = SEALED_TEXT[case](text)
        top["entries"][key] = [solve_memo.hashlib.sha256(text.encode()).hexdigest(), text]
    path.write_text(json.dumps(top))
    solve_memo._LOADED.clear()
    front, warnings = solve_again(tmp_path, caplog)
    assert front.points == TRUTH.points and counted == ["milp", "milp"] and len(warnings) == 1, warnings


def test_an_entry_moved_under_another_key_is_a_miss(tmp_path, counted, caplog):
    path = remembered(tmp_path)
    top = json.loads(path.read_text())
    ((_, entry),) = top["entries"].items()
    other = solve_memo.front_key(solve_memo.problem_digest(PROBLEM), OBJECTIVES, "antichain")
    path.write_text(json.dumps({**top, "entries": {other: entry}}))
    solve_memo._LOADED.clear()
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="milpdesign"):
        front, _ = solve_memo.solve(tmp_path, PROBLEM, "antichain", OBJECTIVES)
    assert "written for another key" in caplog.text and counted == ["milp", "antichain"]
    assert [p.objectives() for p in front.points] == [p.objectives() for p in TRUTH.points]


def test_a_front_of_another_design_table_is_a_miss(tmp_path, counted, caplog):
    """An entry sealed for this key whose points are another table's front (every field well
    formed): its points are not this table's designs."""
    other = DesignProblem(synthetic_design_table(CATALOG, seed=12, max_per_type=2), CATALOG)
    digest = solve_memo.problem_digest(PROBLEM)
    content = solve_memo._front_entry(solvers.solve(other, "milp"), 0.5)
    solve_memo._remember(tmp_path, solve_memo.front_key(digest, OBJECTIVES, "milp"), "front", digest, content)
    solve_memo._LOADED.clear()
    front, warnings = solve_again(tmp_path, caplog)
    assert front.points == TRUTH.points and len(warnings) == 1
    assert any(why in warnings[0] for why in ("recomputes to other values", "no admissible design-table row",
                                              "with the remembered batteries")), warnings


def test_a_changed_cross_check_verdict_is_a_miss(tmp_path, counted, caplog):
    solve_memo.cross_check(tmp_path, PROBLEM, TRUTH, "milp", "enumerate", OBJECTIVES)
    path = tmp_path / solve_memo.FILE_NAME
    rewrite(path, change_text=lambda t: t.replace("[]", '["point 0: (1, 2, 3) vs (1, 2, 4)"]'))
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="milpdesign"):
        verdict = solve_memo.cross_check(tmp_path, PROBLEM, TRUTH, "milp", "enumerate", OBJECTIVES)
    assert verdict == [] and counted == ["enumerate", "enumerate"] and "checksum" in caplog.text
    rewrite(path, change_content=lambda c: ["x" * (solve_memo.MAX_DIFFERENCE_CHARS + 1)])
    assert solve_memo.cross_check(tmp_path, PROBLEM, TRUTH, "milp", "enumerate", OBJECTIVES) == []
    assert counted == ["enumerate"] * 3


# --- the file --------------------------------------------------------------------------------------

FILES = {
    "not JSON": b"not json",
    "200,000 nested brackets": b"[" * 200_000 + b"]" * 200_000,
    "a JSON list": b"[1, 2]",
    "an older flat memo": json.dumps({"k": {"points": []}}).encode(),
    "another format": json.dumps({"format": "something else", "entries": {}}).encode(),
    "not UTF-8": b'{"format": "\xff"}',
    "empty": b"",
}


@pytest.mark.parametrize("case", list(FILES))
def test_a_damaged_or_foreign_file_is_a_miss_with_one_warning(case, tmp_path, counted, caplog):
    (tmp_path / solve_memo.FILE_NAME).write_bytes(FILES[case])
    solve_memo._LOADED.clear()
    front, warnings = solve_again(tmp_path, caplog)
    assert front.points == TRUTH.points and counted == ["milp"] and len(warnings) == 1, warnings
    assert json.loads((tmp_path / solve_memo.FILE_NAME).read_text())["format"] == solve_memo.FORMAT  # rewritten


def test_a_file_over_the_limit_is_not_read_whole(tmp_path, counted, caplog, monkeypatch):
    path = remembered(tmp_path)
    monkeypatch.setattr(solve_memo, "MAX_BYTES", path.stat().st_size - 1)
    solve_memo._LOADED.clear()
    front, warnings = solve_again(tmp_path, caplog)
    assert front.points == TRUTH.points and counted == ["milp", "milp"]
    assert len(warnings) == 1 and "larger than" in warnings[0]


@pytest.mark.parametrize("make", ["fifo", "/dev/zero", "link out", "folder", "dangling link"])
def test_a_memo_that_is_not_a_regular_file_inside_the_folder_is_refused(make, tmp_path, counted):
    path = tmp_path / solve_memo.FILE_NAME
    if make == "fifo":
        os.mkfifo(path)
    elif make == "folder":
        path.mkdir()
    elif make == "dangling link":
        path.symlink_to(tmp_path / "nowhere" / "x")
    else:
        outside = tmp_path.parent / f"{tmp_path.name}-outside.json"
        outside.write_text("{}")
        path.symlink_to("/dev/zero" if make == "/dev/zero" else outside)
    solve_memo._LOADED.clear()
    with deadline(), pytest.raises(StoreError, match=f"{path}: .*(not a regular file|outside the store folder|"
                                                       "does not exist)") as error:
        solve_memo.solve(tmp_path, PROBLEM, "milp", OBJECTIVES)
    assert "\n" not in str(error.value) and counted == []


def test_a_link_inside_the_folder_is_followed(tmp_path, counted):
    remembered(tmp_path / "real")
    os.replace(tmp_path / "real" / solve_memo.FILE_NAME, tmp_path / "memo.json")
    (tmp_path / solve_memo.FILE_NAME).symlink_to("memo.json")
    solve_memo._LOADED.clear()
    front, _ = solve_memo.solve(tmp_path, PROBLEM, "milp", OBJECTIVES)
    assert front.points == TRUTH.points and counted == ["milp"]  # the remembered one


def test_a_leftover_temporary_name_is_never_written_through(tmp_path, counted):
    """The temporary file is created new (O_EXCL): a link planted under a predictable name is
    not followed."""
    victim = tmp_path.parent / f"{tmp_path.name}-victim"
    victim.write_text("keep")
    (tmp_path / f"{solve_memo.FILE_NAME}.{os.getpid()}.tmp").symlink_to(victim)
    remembered(tmp_path)
    assert victim.read_text() == "keep"
    assert json.loads((tmp_path / solve_memo.FILE_NAME).read_text())["format"] == solve_memo.FORMAT


# --- fuzz: corrupted entries never give a traceback, a hang or a wrong answer ----------------------

def _paths(value, where=()):
    """Every (path, value) inside a JSON value."""
    yield where, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, (*where, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, (*where, i))


def _replaced(value, where, new):
    if not where:
        return new
    head, *rest = where
    if isinstance(value, dict):
        return {**value, head: _replaced(value[head], rest, new)}
    return [*value[:head], _replaced(value[head], rest, new), *value[head + 1:]]


JSON_VALUES = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False)
                           | st.text(max_size=8),
                           lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                                                         max_size=3), max_leaves=6)


@pytest.fixture(scope="module")
def sealed_entry(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")
    solve_memo._LOADED.clear()
    solve_memo.solve(folder, PROBLEM, "milp", OBJECTIVES)
    top = json.loads((folder / solve_memo.FILE_NAME).read_text())
    (key, (_, text)), = top["entries"].items()
    return key, json.loads(text)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzz_corrupted_entries(data, sealed_entry, tmp_path_factory, monkeypatch):
    key, entry = sealed_entry
    spots = list(_paths(entry["content"]))
    where, _ = data.draw(st.sampled_from(spots), label="where")
    content = _replaced(entry["content"], where, data.draw(JSON_VALUES, label="new value"))
    text = json.dumps({**entry, "content": content}, separators=(",", ":"))
    if data.draw(st.booleans(), label="edit the text too"):  # bytes flipped, cut or repeated
        i = data.draw(st.integers(0, len(text) - 1), label="at")
        text = text[:i] + data.draw(st.sampled_from(["", "[", "]", "{", '"', "1e999", "-", "NaN", text[i:i + 40]]),
                                    label="insert") + text[i + data.draw(st.integers(0, 3), label="cut"):]
    checksum = solve_memo.hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()
    if data.draw(st.booleans(), label="stale checksum"):
        checksum = "0" * 64
    folder = tmp_path_factory.mktemp("case")
    (folder / solve_memo.FILE_NAME).write_text(json.dumps({"format": solve_memo.FORMAT,
                                                          "entries": {key: [checksum, text]}}))
    calls = []
    monkeypatch.setattr(solvers, "solve", lambda p, s, o=OBJECTIVES: calls.append(s) or TRUTH)
    solve_memo._LOADED.clear()
    with deadline(30):
        front, _ = solve_memo.solve(folder, PROBLEM, "milp", OBJECTIVES)
    assert front.points == TRUTH.points  # remembered (every check passed) or solved again: the exact front


# --- end to end: the CLI's solve on a store --------------------------------------------------------

@pytest.fixture(scope="module")
def mini_store(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("mini")
    with ResultStore.open(folder) as store:
        tabulate([s for *_, s in study_runs(load_study(MINI), CATALOG)], store, workers=1, progress=False,
                 run_fn=fake_run)
    return folder


def test_solve_json_never_answers_from_a_changed_memo(mini_store, tmp_path, capsys):
    import shutil

    folder = tmp_path / "cache"
    shutil.copytree(mini_store, folder)
    solve_memo._LOADED.clear()
    assert main(["-q", "solve", MINI, "--task", "1", "--json", "--cache", str(folder)]) == 0
    cold = json.loads(capsys.readouterr().out)
    rewrite(folder / solve_memo.FILE_NAME, change_content=each_point(lambda p: p.__setitem__(0, p[0] / 10)))
    assert main(["solve", MINI, "--task", "1", "--json", "--cache", str(folder)]) == 0
    captured = capsys.readouterr()
    warm = json.loads(captured.out)
    def strip(fronts):
        return {k: f["points"] for k, f in fronts.items()}
    assert strip(warm["fronts"]) == strip(cold["fronts"]) and strip(warm["comparisons"]) == strip(cold["comparisons"])
    warnings = [line for line in captured.err.splitlines() if "not used" in line]
    assert len(warnings) == len(cold["fronts"]) + len(cold["comparisons"]) and "Traceback" not in captured.err
