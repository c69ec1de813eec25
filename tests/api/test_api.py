"""The Python API on a small study: the same values as the command line, cheap import, one cache default."""
from __future__ import annotations

import json
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest

import milpdesign as md
from milpdesign.cli import main
from milpdesign.model.objectives import nondominated_mask
from milpdesign.tables.store_access import cache_path

ROOT = Path(__file__).resolve().parents[2]
SMALL = """
name = "small"
title = "Small API study"
planners = ["MRTA"]

[[maps]]
name = "S"
width_m = 60
height_m = 80

[fleet]
types = ["aerial_m", "aerial_l", "ground"]
max_per_type = { aerial_m = 1, aerial_l = 1, ground = 1 }
max_total = 2

[[tasks]]
name = "cover S"
requirements = [{ map = "S", coverage = 0.9 }]

[[comparisons]]
name = "ground only"
types = ["ground"]

[simulation]
cell_m = 4.0
"""
FRAME_COLUMNS = ["cost_usd", "energy_wh", "time_s", "planner"] + [
    f"{k}_{t}" for t in ("aerial_m", "aerial_l", "ground") for k in ("n", "actuation", "battery", "capacity_wh")]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    root = tmp_path_factory.mktemp("api")
    path = root / "small.toml"
    path.write_text(SMALL)
    study = md.load_study(path)
    summary = md.simulate(study, cache=root / "cache", workers=1, progress=False)
    assert summary.failed == 0 and summary.done == summary.runs_total == 18  # 6 + 12 fleets x 1 planner x 1 map
    return path, root / "cache"


def _run(argv, capsys):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_api_front_equals_the_cli_front(small, capsys):
    path, cache = small
    result = md.solve(md.load_study(path), cache=cache, solver="enumerate")  # the fastest of the three solvers
    frame = result.fronts["cover S"].to_frame()
    assert list(frame.columns) == FRAME_COLUMNS and len(frame) >= 2
    assert nondominated_mask(frame[["cost_usd", "energy_wh", "time_s"]].to_numpy()).all()
    assert set(result.comparisons) == {"ground only"}
    assert (result.comparisons["ground only"].to_frame()["n_aerial_m"] == 0).all()
    code, out, err = _run(["solve", str(path), "--cache", str(cache), "--solver", "enumerate", "--json", "-q"], capsys)
    assert code == 0 and err == ""
    payload = json.loads(out)  # exactly one JSON document
    expected = json.loads(json.dumps(result.to_json(md.load_catalog())))
    for key in ("fronts", "comparisons"):  # everything but wall-clock times (solve_s, solver stats)
        for label, front in payload[key].items():
            assert front.pop("solve_s") > 0 and expected[key][label].pop("solve_s") > 0
            assert front.pop("stats").keys() == expected[key][label].pop("stats").keys()
    assert payload == expected
    points = payload["fronts"]["cover S"]["points"]
    assert [(p["cost_usd"], p["time_s"], p["planner"]) for p in points] == list(
        frame[["cost_usd", "time_s", "planner"]].itertuples(index=False, name=None))
    assert [md.Fleet.parse(p["fleet"]) for p in points] == [p.fleet for p in result.fronts["cover S"].points]


def test_query_json_is_the_value_and_the_front_optimum(small, capsys):
    path, cache = small
    front = md.solve(path, cache=cache, solver="enumerate").fronts["cover S"].to_frame()
    budget = float(front["cost_usd"].median())
    design = md.query(path, "time_s", max_cost_usd=budget, cache=cache)
    assert design.point.time_s == pytest.approx(front[front.cost_usd <= budget].time_s.min(), rel=1e-9)
    code, out, _ = _run(["query", str(path), "--minimize", "time_s", "--max-cost-usd", str(budget), "--cache",
                         str(cache), "--json"], capsys)
    assert code == 0
    assert json.loads(out) == {"study": "small", "designs": [json.loads(json.dumps(design.to_json(md.load_catalog())))]}


def test_missing_results_hint_repeats_the_users_own_options(tmp_path, small, capsys):
    path, _ = small
    data = ROOT / "data" / "catalogs"
    code, _, err = _run(["solve", str(path), "--data", str(data), "--cache", str(tmp_path / "empty")], capsys)
    assert code == 2 and err.count("\n") == 1
    assert f"run `milpdesign simulate {path} --data {data} --cache {tmp_path / 'empty'}` first" in err


def test_verbose_logs_diagnostics_to_stderr_and_study_names_resolve_in_data(small, capsys):
    path, cache = small
    code, out, err = _run(["-v", "solve", str(path), "--cache", str(cache), "--solver", "enumerate"], capsys)
    assert code == 0 and out.startswith("# cover S: ") and f"results store {cache}" in err
    assert md.load_study(path.stem, data=path.parent).path == str(path)


def test_version_is_the_package_metadata(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.strip() == f"milpdesign {version('milpdesign')}"
    assert md.__version__ == version("milpdesign")


def test_cache_default_is_resolved_in_one_place(monkeypatch, tmp_path):
    monkeypatch.delenv("MILPDESIGN_CACHE", raising=False)
    assert cache_path() == Path(".cache") / "milpdesign"
    monkeypatch.setenv("MILPDESIGN_CACHE", str(tmp_path))
    assert cache_path() == tmp_path and cache_path("elsewhere") == Path("elsewhere")


def test_import_is_cheap_and_solving_leaves_matplotlib_alone(small, tmp_path):
    """A fresh interpreter: importing milpdesign loads no pandas/Pyomo/matplotlib; the API's solve
    (found through $MILPDESIGN_CACHE, from another working folder) loads no matplotlib either."""
    path, cache = small
    code = ("import sys, milpdesign\n"
            "heavy = lambda: sorted({m.split('.')[0] for m in sys.modules} & {'matplotlib', 'pyomo', 'pandas'})\n"
            "print(heavy())\n"
            f"front = milpdesign.solve({str(path)!r}, solver='enumerate').fronts['cover S']\n"
            "print(len(front.points), heavy())\n")
    env = {"MILPDESIGN_CACHE": str(cache), "PATH": "", "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                         check=True)
    first, second = out.stdout.splitlines()
    assert first == "[]"
    n, loaded = second.split(" ", 1)
    assert int(n) >= 2 and "matplotlib" not in loaded and "pandas" in loaded


def test_public_names_survive_importing_every_subpackage():
    """Importing a subpackage binds its name in the package namespace, replacing a function of that
    name (``md.tables`` became the module ``milpdesign.tables`` once ``solve`` imported it). After
    importing every module of milpdesign in a fresh interpreter, each name of ``milpdesign.__all__``
    is still the object its defining module holds under that name, never a module."""
    code = """if True:
        import importlib, json, pkgutil, sys, types
        import milpdesign as md
        modules = [m.name for m in pkgutil.walk_packages(md.__path__, "milpdesign.")]
        for name in modules:
            importlib.import_module(name)
        problems = []
        for name in md.__all__:
            value = getattr(md, name)
            if name == "__version__":
                ok = isinstance(value, str)
            else:
                home = sys.modules.get(getattr(value, "__module__", None) or "")
                ok = not isinstance(value, types.ModuleType) and home is not None and getattr(home, name, None) is value
            if not ok:
                problems.append(f"{name}: {value!r}")
        print(json.dumps({"modules": modules, "names": md.__all__, "problems": problems,
                          "shadowing": sorted(set(md.__all__) & {m.split(".")[1] for m in modules})}))
    """
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env={"PATH": "", "PYTHONPATH": str(ROOT)},
                         capture_output=True, text=True, check=True)
    found = json.loads(out.stdout)
    expected_modules = {"milpdesign.tables", "milpdesign.tables.design_table", "milpdesign.api", "milpdesign.cli.main"}
    assert expected_modules <= set(found["modules"])
    assert "design_tables" in found["names"] and len(found["names"]) > 10
    assert found["shadowing"] == [] and found["problems"] == []
