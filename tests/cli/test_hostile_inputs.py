"""Hostile inputs: the schema on every path (rectangle, polygon, GeoJSON, catalog), the
geometry budget, files that are not regular or too big, GeoJSON outside the study's folder,
outputs naming inputs, a store deleted mid-run, hostile names in reports and CSVs, and a property
test generating study files from the schema.

Every bad case runs ``milpdesign.cli.main`` in-process with a command that fails before any
simulation and must give exit 2, one line on stderr naming the file (or option) and the field.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tests.support.cli_errors import STUDY, assert_one_line_error, edit, run_cli

from milpdesign.model.limits import MAX_VERTICES_PER_POLYGON
from milpdesign.model.maps import draw_targets
from milpdesign.model.schema import SCHEMAS, limits_markdown
from milpdesign.model.text import csv_cell, csv_safe_frame, md, unique_slugs

REPO = Path(__file__).resolve().parents[2]
SQUARE = "[[0, 0], [100, 0], [100, 100], [0, 100]]"
POLY = STUDY.replace('width_m = 100\nheight_m = 200\nn_targets = 3\ntarget_seed = 1',
                     f'boundary = {SQUARE}\nn_targets = 3\ntarget_seed = 1')


def table_cli(tmp_path, capsys, text: str, *extra) -> tuple[int, str, Path]:
    path = tmp_path / "s.toml"
    path.write_text(text)
    code, err = run_cli(["table", path, "--cache", tmp_path / "store", *extra], capsys)
    return code, err, path


# --- 1. one schema: types, ranges, integers, names, on rectangles and polygons alike -------------

RECT_CASES = [
    (("n_targets = 3", "n_targets = 3.0"), "field 'n_targets'", "integer"),
    (("target_seed = 1", "target_seed = 1.0"), "field 'target_seed'", "integer"),
    (("max_total = 3", "max_total = 3.0"), "field 'max_total'", "integer"),
    (("aerial_m = 2,", "aerial_m = 2.0,"), "field 'aerial_m'", "integer"),
    (("cell_m = 2.0", "cell_m = 2.0\nseed = 1.5"), "field 'seed'", "integer"),
    (("cell_m = 2.0", "cell_m = 5e-324"), "field 'cell_m'", "[0.01, 100] m"),
    (("coverage = 0.9", "coverage = 5e-324"), "field 'coverage'", "subnormal"),
    (("coverage = 0.9", "coverage = nan"), "field 'coverage'", "(0, 1]"),
    (("coverage = 0.9", "coverage = inf"), "field 'coverage'", "(0, 1]"),
    (("width_m = 100", "width_m = 1e308"), "field 'width_m'", "[1, 100000]"),
    (("width_m = 100", "width_m = 0.5"), "field 'width_m'", "[1, 100000]"),
    (('name = "M"', 'name = "M\\n# heading"'), "field 'name'", "not a valid name"),
    (('name = "M"', 'name = "<img src=x>"'), "field 'name'", "not a valid name"),
    (('name = "M"', 'name = "' + "m" * 70 + '"'), "field 'name'", "not a valid name"),
    (('name = "cover"', 'name = "cover\\u0000"'), "field 'name'", "control character"),
    (('name = "cover"', 'name = "a\\nb"'), "field 'name'", "control character"),
    (('name = "cover"', 'name = "' + "x" * 201 + '"'), "field 'name'", "limit of 200"),
    (('name = "AGD only"', 'name = "   "'), "field 'name'", "must not be empty"),
    (('name = "t"', 'name = "t"\ntitle = "T\\u202e"'), "field 'title'", "control character"),
    (('name = "t"', 'name = "t"\ntitle = ""'), "field 'title'", "must not be empty"),
    (('name = "t"', 'name = "t"\ntitle = 5'), "field 'title'", "must be a string"),
    (('name = "t"', 'name = "x/../y"'), "field 'name'", "report folder"),
    (('name = "t"', 'name = "' + "a" * 65 + '"'), "field 'name'", "report folder"),
    (("max_total = 3", 'max_total = 3\nfixed_actuation = { ground = "V 1" }'), "field 'ground'", "not a valid name"),
    (("max_total = 3", 'max_total = 3\nfixed_actuation = { ground = 1 }'), "field 'ground'", "must be a string"),
    (("max_total = 3", 'max_total = 3\nfixed_actuation = 5'), "field 'fixed_actuation'", "must be a table"),
    (("ground = 1 }", 'ground = 1, "bad type" = 1 }'), "field 'bad type'", "not a valid name"),
    (("max_total = 3", "max_total = 3\nhomogeneous = 1"), "field 'homogeneous'", "true or false"),
    (("max_total = 3", 'max_total = 3\ntypes = "ground"'), "field 'types'", "must be an array"),
    (("max_total = 3", 'max_total = 3\nfixed_planner = 3'), "field 'fixed_planner'", "must be a string"),
    (('planners = ["AGD", "DARP"]', 'planners = "AGD"'), "field 'planners'", "must be an array"),
    (('planners = ["AGD", "DARP"]', 'planners = [1]'), "field 'planners[0]'", "must be a string"),
    (("[simulation]", "[simulation]\nextra = 1"), "field 'extra'", "unknown key"),
    (("[simulation]\ncell_m = 2.0\n", "", 'name = "t"', 'name = "t"\nsimulation = 3'), "field 'simulation'",
     "must be a table"),
    (('[[tasks]]\nname = "cover"\nrequirements = [{ map = "M", coverage = 0.9 }]\n', "", 'name = "t"',
      'name = "t"\ntasks = 5'), "field 'tasks'", "array of tables"),
    (("requirements = [{ map = \"M\", coverage = 0.9 }]", "requirements = 5"), "field 'requirements'",
     "array of tables"),
    (("requirements = [{ map = \"M\", coverage = 0.9 }]", "requirements = [5]"), "field 'requirements[0]'",
     "must be a table"),
    (("coverage = 0.9 }", "coverage = 0.9, map2 = 1 }"), "field 'map2'", "unknown key"),
    (('map = "M"', "map = 5"), "field 'map'", "must be a string"),
    (("coverage = 0.9 }", 'coverage = 0.9, detect_k = 1.0, detect_delta = 0.5 }'), "field 'detect_k'", "integer"),
    (("n_targets = 3", "n_targets = 1001"), "field 'n_targets'", "[0, 1000]"),
    (("target_seed = 1", "target_seed = -1"), "field 'target_seed'", "target_seed"),
    (("n_targets = 3\ntarget_seed = 1", "targets = 5"), "field 'targets'", "must be an array"),
    (("n_targets = 3\ntarget_seed = 1", "targets = [[1, 2, 3]]"), "field 'targets[0]'", "[x_m, y_m]"),
    (("n_targets = 3\ntarget_seed = 1", 'targets = [["a", 1]]'), "field 'targets[0]'", "finite numbers"),
    (("n_targets = 3\ntarget_seed = 1", "targets = [[1, nan]]"), "field 'targets[0]'", "finite numbers"),
]


@pytest.mark.parametrize("pairs, field, words", RECT_CASES)
def test_rectangle_study_schema(tmp_path, capsys, pairs, field, words):
    code, err, path = table_cli(tmp_path, capsys, edit(STUDY, *pairs))
    assert_one_line_error(code, err, str(path), field, words)


POLY_CASES = [
    (f"boundary = {SQUARE}", "boundary = 5", "field 'boundary'", "must be an array"),
    (f"boundary = {SQUARE}", 'boundary = "square"', "field 'boundary'", "must be an array"),
    (f"boundary = {SQUARE}", "boundary = [[0, 0], [1, 1]]", "field 'boundary'", "at least 3 points"),
    (f"boundary = {SQUARE}", "boundary = [[0, 0], [100, 0], 5]", "field 'boundary[2]'", "[x_m, y_m]"),
    (f"boundary = {SQUARE}", "boundary = [[0, 0], [100, 0], [100, inf]]", "field 'boundary[2]'", "finite"),
    (f"boundary = {SQUARE}", "boundary = [[0, 0], [1e9, 0], [0, 100]]", "field 'boundary[1]'", "coordinate"),
    (f"boundary = {SQUARE}", "boundary = [[-5, 0], [100, 0], [0, 100]]", "field 'boundary[0]'", "coordinate"),
    (f"boundary = {SQUARE}", "boundary = [[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]]", "field 'boundary'",
     "width"),
    (f"boundary = {SQUARE}", "boundary = [[1000, 1000], [1000.5, 1000], [1000.5, 1000.5]]", "field 'boundary'",
     "width"),
    (f"boundary = {SQUARE}", "boundary = [[0, 0], [100, 0], [100, 0.5], [0, 0.5]]", "field 'boundary'", "height"),
    (f"boundary = {SQUARE}", f"boundary = {SQUARE}\nholes = 5", "field 'holes'", "must be an array"),
    (f"boundary = {SQUARE}", f"boundary = {SQUARE}\nholes = [5]", "field 'holes[0]'", "must be an array"),
    (f"boundary = {SQUARE}", f"boundary = {SQUARE}\nholes = [[[1, 1], [2, 2]]]", "field 'holes[0]'", "3 points"),
    (f"boundary = {SQUARE}", f"boundary = {SQUARE}\nstarts = 5", "field 'starts'", "must be an array"),
    (f"boundary = {SQUARE}", f"boundary = {SQUARE}\nstarts = [[1, true]]", "field 'starts[0]'", "finite"),
    (f"boundary = {SQUARE}", f"boundary = {SQUARE}\nno_go = 5", "field 'no_go'", "array of tables"),
    (f"boundary = {SQUARE}", f"boundary = {SQUARE}\nno_go = [5]", "field 'no_go[0]'", "must be a table"),
    (f"boundary = {SQUARE}", f'boundary = {SQUARE}\nno_go = [{{ polygon = 5, blocks = ["ground"] }}]',
     "field 'polygon'", "must be an array"),
    (f"boundary = {SQUARE}", f'boundary = {SQUARE}\nno_go = [{{ polygon = {SQUARE} }}]', "field 'blocks'",
     "needs blocks"),
    (f"boundary = {SQUARE}", f'boundary = {SQUARE}\nno_go = [{{ polygon = {SQUARE}, blocks = 5 }}]',
     "field 'blocks'", "must be an array"),
    (f"boundary = {SQUARE}", f'boundary = {SQUARE}\nno_go = [{{ polygon = {SQUARE}, blocks = [] }}]',
     "field 'blocks'", "non-empty"),
    (f"boundary = {SQUARE}", f'boundary = {SQUARE}\nno_go = [{{ polygon = {SQUARE}, blocks = [1] }}]',
     "field 'blocks[0]'", "must be a string"),
    (f"boundary = {SQUARE}", f'boundary = {SQUARE}\nno_go = [{{ polygon = {SQUARE}, blocks = ["ground", "ground"] }}]',
     "field 'blocks[1]'", "listed twice"),
    (f"boundary = {SQUARE}", f'boundary = {SQUARE}\nno_go = [{{ polygon = {SQUARE}, blocks = ["ground"], x = 1 }}]',
     "field 'x'", "unknown key"),
    (f"boundary = {SQUARE}", f"boundary = {SQUARE}\ngeojson = 5", "field 'geojson'", "must be a string"),
    (f"boundary = {SQUARE}", 'geojson = ""', "field 'geojson'", "empty path"),
    ("n_targets = 3", "n_targets = 3.0", "field 'n_targets'", "integer"),
    ("n_targets = 3", "n_targets = 5000", "field 'n_targets'", "[0, 1000]"),
    ("n_targets = 3\ntarget_seed = 1", "targets = [[200, 200]]", "field 'targets[0]'", "coordinate"
     if False else "outside the free area"),
    ("n_targets = 3\ntarget_seed = 1", "targets = [" + ", ".join(["[50, 50]"] * 1001) + "]", "field 'targets'",
     "limit of 1000"),
]


@pytest.mark.parametrize("old, new, field, words", POLY_CASES)
def test_polygon_study_schema(tmp_path, capsys, old, new, field, words):
    code, err, path = table_cli(tmp_path, capsys, edit(POLY, old, new))
    assert_one_line_error(code, err, str(path), field, words)


# --- 2. geometry budget: size limits, lifted by --force; draws that cannot loop -----------------

def _circle(n: int, r: float = 40.0, c: float = 50.0) -> str:
    import math
    return "[" + ", ".join(f"[{c + r * math.cos(2 * math.pi * k / n):.6f}, {c + r * math.sin(2 * math.pi * k / n):.6f}]"
                           for k in range(n)) + "]"


BUDGET_CASES = [
    (f"boundary = {_circle(MAX_VERTICES_PER_POLYGON + 1)}", "field 'boundary'", "vertices"),
    (f"boundary = {SQUARE}\nholes = [" + ", ".join(
        f"[[{1 + (k % 12) * 8}, {1 + (k // 12) * 8}], [{5 + (k % 12) * 8}, {1 + (k // 12) * 8}], "
        f"[{5 + (k % 12) * 8}, {5 + (k // 12) * 8}]]" for k in range(101)) + "]", "field 'holes'", "holes"),
    (f"boundary = {SQUARE}\nstarts = [" + ", ".join(["[50, 50]"] * 101) + "]", "field 'starts'", "starts"),
]


@pytest.mark.parametrize("body, field, words", BUDGET_CASES)
def test_geometry_budget_refused_then_forced(tmp_path, capsys, body, field, words):
    text = edit(POLY, f"boundary = {SQUARE}", body)
    code, err, path = table_cli(tmp_path, capsys, text)
    assert_one_line_error(code, err, str(path), field, words, "--force")
    code, err, _ = table_cli(tmp_path, capsys, text, "--force")
    assert "above the limit" not in err  # --force goes on (to the next step: the store is empty)


def test_target_draws_in_a_sliver_are_bounded_and_inside():
    from shapely.geometry import Polygon
    sliver = Polygon([(0, 0), (100_000, 100_000), (100_000, 100_000.5)])  # 1e-5 of its bounding box
    start = time.perf_counter()
    points = draw_targets(sliver, 1000, seed=3)
    assert time.perf_counter() - start < 2.0 and points.shape == (1000, 2)
    assert all(sliver.buffer(1e-6).covers(__import__("shapely").Point(p)) for p in points[:200])


def test_target_draws_keep_the_rejection_draws_of_stored_maps():
    # the bounding-box draws come first: a square gives exactly numpy's uniform draws (as before)
    import numpy as np
    from shapely.geometry import box
    points = draw_targets(box(0, 0, 10, 10), 5, seed=7)
    assert np.allclose(points, np.random.default_rng(7).uniform((0, 0), (10, 10), size=(16, 2))[:5])


# --- 3. files: regular, bounded, UTF-8; GeoJSON inside the study folder --------------------------

GEOJSON = {"type": "Polygon", "coordinates": [[[0, 0], [100, 0], [100, 100], [0, 100], [0, 0]]]}


def _geo_study(tmp_path: Path, ref: str) -> str:
    return edit(POLY, f"boundary = {SQUARE}\nn_targets = 3\ntarget_seed = 1", f'geojson = "{ref}"')


@pytest.mark.parametrize("ref, words", [
    ("/etc/hostname", "outside the study file's folder"),
    ("../outside.geojson", "outside the study file's folder"),
    ("link.geojson", "outside the study file's folder"),
    ("pipe.geojson", "not a regular file"),
    ("/dev/zero", "outside"),
    ("sub", "is a folder"),
    ("big.geojson", "limit"),
    ("latin1.geojson", "not UTF-8"),
    ("deep.geojson", "not valid JSON"),
    ("features.geojson", "features must be an array"),
    ("feature5.geojson", "must be an object"),
    ("props.geojson", "properties must be an object"),
    ("nogeom.geojson", "no geometry object"),
    ("nancoords.geojson", "finite numbers"),
    ("strcoords.geojson", "finite numbers"),
    ("tiny.geojson", "width"),
])
def test_geojson_files(tmp_path, capsys, ref, words):
    (tmp_path.parent / "outside.geojson").write_text(json.dumps(GEOJSON))
    os.symlink(tmp_path.parent / "outside.geojson", tmp_path / "link.geojson")
    os.mkfifo(tmp_path / "pipe.geojson")
    (tmp_path / "sub").mkdir()
    with open(tmp_path / "big.geojson", "wb") as f:
        f.truncate(33 * 2**20)
    (tmp_path / "latin1.geojson").write_bytes(b'{"type": "Polygon", "name": "\xe9"}')
    (tmp_path / "deep.geojson").write_text("[" * 100_000 + "]" * 100_000)
    (tmp_path / "features.geojson").write_text('{"type": "FeatureCollection", "features": 5}')
    (tmp_path / "feature5.geojson").write_text('{"type": "FeatureCollection", "features": [5]}')
    (tmp_path / "props.geojson").write_text(json.dumps({"type": "Feature", "properties": 5, "geometry": GEOJSON}))
    (tmp_path / "nogeom.geojson").write_text('{"type": "Feature", "properties": {}}')
    (tmp_path / "nancoords.geojson").write_text('{"type": "Polygon", "coordinates": [[[0, 0], [NaN, 0], [1, 1]]]}')
    (tmp_path / "strcoords.geojson").write_text('{"type": "Polygon", "coordinates": [[["a", 0], [1, 0], [1, 1]]]}')
    (tmp_path / "tiny.geojson").write_text(json.dumps(
        {"type": "Polygon", "coordinates": [[[500, 500], [500.5, 500], [500.5, 500.5], [500, 500]]]}))
    code, err, path = table_cli(tmp_path, capsys, _geo_study(tmp_path, ref))
    assert_one_line_error(code, err, str(path), "field 'geojson'", words)


def test_geojson_dir_option_allows_a_named_folder(tmp_path, capsys):
    shared = tmp_path / "shared"
    shared.mkdir()
    (shared / "area.geojson").write_text(json.dumps(GEOJSON))
    study_dir = tmp_path / "study"
    study_dir.mkdir()
    code, err, path = table_cli(study_dir, capsys, _geo_study(study_dir, "../shared/area.geojson"))
    assert_one_line_error(code, err, "outside")
    code, err = run_cli(["table", path, "--cache", tmp_path / "store", "--geojson-dir", shared], capsys)
    assert "outside" not in err and "simulate" in err  # parsed; only the store is empty


@pytest.mark.parametrize("kind", ["fifo", "dir", "big", "devnull"])
def test_study_file_must_be_a_bounded_regular_file(tmp_path, capsys, kind):
    path = tmp_path / "s.toml"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "dir":
        path.mkdir()
    elif kind == "big":
        path.write_text("# " + "x" * (4 * 2**20 + 10))
    else:
        path = Path("/dev/null")
    code, err = run_cli(["table", path, "--cache", tmp_path / "store"], capsys)
    assert_one_line_error(code, err, str(path))


@pytest.mark.parametrize("cell, words", [
    ("V 1", "bad name"), ("V1+V2", "bad name"), ("=HYPERLINK(1)", "bad name"), ("-V", "bad name"),
    ("V" * 41, "bad name"),
])
def test_catalog_names_round_trip_through_labels(tmp_path, capsys, cell, words):
    folder = tmp_path / "catalog"
    shutil.copytree(REPO / "data" / "catalogs", folder)
    text = (folder / "actuation.csv").read_text().replace("aerial_m,V1,", f"aerial_m,{cell},", 1)
    (folder / "actuation.csv").write_text(text)
    code, err = run_cli(["catalog", "--data", folder], capsys)
    assert_one_line_error(code, err, "actuation.csv", "row 2", "field 'variant'", words)


@pytest.mark.parametrize("option", ["--cache", "--data", "--geojson-dir"])
def test_empty_path_options_are_refused(tmp_path, capsys, option):
    code, err = run_cli(["table", "cs1", option, ""], capsys)
    assert_one_line_error(code, err, option, "empty path")


@pytest.mark.parametrize("address", ["tcp://host:99999", "tcp://host:port", "ftp://host:1", "tcp://", " ",
                                     "tcp://h:1/path"])
def test_scheduler_address_checked_before_dask(capsys, address):
    code, err = run_cli(["simulate", "cs1", "--scheduler", address], capsys)
    assert_one_line_error(code, err, "--scheduler")


# --- outputs never replace inputs ---------------------------------------------------------------

def _study_copy(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(STUDY)
    return path


@pytest.mark.parametrize("command", [
    lambda s, c: ["table", s, "--cache", c, "--out", s],
    lambda s, c: ["table", s, "--cache", c, "--out", c / "results.sqlite"],
    lambda s, c: ["explore", s, "--cache", c, "--out", s],
    lambda s, c: ["explore", s, "--cache", c, "--plotly-js", c / "results.sqlite"],
    lambda s, c: ["trajectory", s, "--planner", "AGD", "--csv", s],
    lambda s, c: ["plot-plan", s, "--out", s.with_name("actuation.png")] if False else
    ["table", s, "--cache", c, "--out", s.parent / "hard.toml"],
    lambda s, c: ["run", s, "--cache", c, "--reports", s.parent.parent],
])
def test_outputs_never_name_an_input(tmp_path, capsys, command):
    study = _study_copy(tmp_path / "work" if (tmp_path / "work").mkdir() is None else tmp_path)
    os.link(study, study.parent / "hard.toml")
    cache = tmp_path / "store"
    cache.mkdir()
    (cache / "results.sqlite").write_bytes(b"")
    (study.parent.parent / "t").mkdir(exist_ok=True)
    shutil.move(str(study), study.parent.parent / "t" / "s.toml") if "run" in command(study, cache) else None
    if "run" in command(study, cache):
        study = study.parent.parent / "t" / "s.toml"
    before = study.read_bytes()
    code, err = run_cli(command(study, cache), capsys)
    assert code == 2 and "input" in err and len(err.strip().splitlines()) == 1, err
    assert study.read_bytes() == before and (cache / "results.sqlite").read_bytes() == b""


def test_atomic_folder_keeps_the_old_report_on_failure(tmp_path):
    from milpdesign.model.outputs import atomic_folder
    final = tmp_path / "report"
    final.mkdir()
    (final / "README.md").write_text("old")
    with pytest.raises(RuntimeError), atomic_folder(final) as scratch:
        (scratch / "README.md").write_text("half")
        raise RuntimeError("interrupted")
    assert (final / "README.md").read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["report"]
    with atomic_folder(final) as scratch:
        (scratch / "README.md").write_text("new")
    assert (final / "README.md").read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["report"]
    assert oct(final.stat().st_mode & 0o777) != oct(0o700)


# --- 4. the store vanishes mid-run --------------------------------------------------------------

def test_deleting_the_store_mid_run_exits_non_zero_with_one_line(tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-m", "milpdesign", "-q", "simulate", str(REPO / "tests/data/mini.toml"),
                             "--workers", "1", "--cache", str(cache)], env=env, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    store = cache / "results.sqlite"
    deadline = time.monotonic() + 60
    while not store.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.5)
    for suffix in ("", "-wal", "-shm"):
        Path(str(store) + suffix).unlink(missing_ok=True)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, (out, err)
    assert "deleted or replaced" in err and len(err.strip().splitlines()) == 1, err
    assert "simulated now" not in out


def test_simulate_reports_undecodable_records(tmp_path, capsys):
    import sqlite3

    from milpdesign.cli import main
    mini = REPO / "tests/data/mini.toml"
    study = tmp_path / "m.toml"
    study.write_text(mini.read_text().replace('planners = ["AGD", "DARP", "MRTA"]', 'planners = ["AGD"]')
                     .replace("max_total = 2", "max_total = 1"))
    assert main(["-q", "simulate", str(study), "--workers", "1", "--cache", str(tmp_path / "c")]) == 0
    db = sqlite3.connect(tmp_path / "c" / "results.sqlite")
    db.execute("UPDATE runs SET summary = x'00' WHERE rowid = 1")
    db.commit()
    db.close()
    from simulation.store import results
    results._DECODED.clear()
    capsys.readouterr()
    code, err = run_cli(["-q", "simulate", study, "--workers", "1", "--cache", tmp_path / "c"], capsys)
    assert_one_line_error(code, err, "do not decode", "salvage")


# --- 5. escaping: Markdown and CSV ---------------------------------------------------------------

HOSTILE = ["<img src=x onerror=alert(1)>", "# Heading", "[link](javascript:alert(1))", "*bold* _it_ `code`",
           "a | b", "&amp; <script>", "![i](x.png)"]


@pytest.mark.parametrize("text", HOSTILE)
def test_markdown_escape_renders_as_text(text):
    import markdown_it
    html = markdown_it.MarkdownIt("commonmark").enable(["table", "strikethrough"]).render(md(text))
    assert "<img" not in html and "<script" not in html and "<a " not in html and "<h1" not in html
    assert "<em>" not in html and "<code>" not in html and "<table" not in html


@pytest.mark.parametrize("cell, safe", [("=HYPERLINK(1)", "'=HYPERLINK(1)"), ("+1+1", "'+1+1"), ("-2+3", "'-2+3"),
                                        ("@SUM(A1)", "'@SUM(A1)"), ("\tx", "'\tx"), ("\rx", "'\rx"),
                                        ("-3.5", "-3.5"), ("plain", "plain"), (5, 5)])
def test_csv_cells_are_neutralised(cell, safe):
    assert csv_cell(cell) == safe
    import pandas as pd
    assert csv_safe_frame(pd.DataFrame({"c": [cell]}))["c"][0] == safe


def test_colliding_slugs_get_distinct_folders():
    assert unique_slugs(["a b", "a_b", "A-B", "!!!", ""]) == {"a b": "a_b", "a_b": "a_b_2", "A-B": "a_b_3",
                                                             "!!!": "item", "": "item_2"}


def test_hostile_names_in_the_report(tmp_path):
    """A full report of a tiny study whose title, task and comparison names are hostile (and two
    comparison names share a slug): the README renders them as text, each front has its folder."""
    import markdown_it

    from milpdesign.api.jobs import run_study
    from milpdesign.model.catalog import load_catalog
    from milpdesign.model.study import load_study
    text = """name = "hostile"
title = "<img src=x onerror=alert(1)> # not a heading"
planners = ["AGD"]
[[maps]]
name = "M"
width_m = 60
height_m = 60
[fleet]
types = ["aerial_m"]
max_per_type = { aerial_m = 1 }
[[tasks]]
name = "<script>alert(1)</script>"
requirements = [{ map = "M", coverage = 0.5 }]
[[tasks]]
name = "[x](javascript:1)"
requirements = [{ map = "M", coverage = 0.6 }]
[[comparisons]]
name = "a b"
fixed_planner = "AGD"
[[comparisons]]
name = "a_b"
fixed_planner = "AGD"
[simulation]
cell_m = 4.0
"""
    (tmp_path / "h.toml").write_text(text)
    outcome = run_study(load_study(tmp_path / "h.toml"), load_catalog(), cache_dir=tmp_path / "c", workers=1,
                        reports_dir=tmp_path / "reports", progress=False)
    readme = outcome.report.read_text()
    html = markdown_it.MarkdownIt("commonmark").enable(["table", "strikethrough"]).render(readme)
    assert "<img src=x" not in html and "<script>" not in html and 'href="javascript' not in html
    assert html.count("<h1>") == 1
    assert (tmp_path / "reports/hostile/a_b/front.csv").exists() and (tmp_path / "reports/hostile/a_b_2").exists()
    assert "`a_b_2/front.csv`" in readme


# --- docs/limits.md is the schema's -------------------------------------------------------------

def test_docs_limits_is_generated_from_the_schema():
    assert (REPO / "docs" / "limits.md").read_text() == limits_markdown(), \
        "regenerate: python -c 'from milpdesign.model.schema import limits_markdown as g; " \
        "open(\"docs/limits.md\", \"w\").write(g())'"
    for schema in SCHEMAS.values():
        for name in schema.keys():  # noqa: SIM118 (a TableSchema's fields, not a dict)
            assert f"`{name}`" in limits_markdown()


# --- 6. property test: random study files from the schema ---------------------------------------

VALUES = st.one_of(st.integers(-5, 2000), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                   st.text(max_size=12), st.lists(st.integers(-2, 200), max_size=4),
                   st.lists(st.lists(st.floats(-10, 300), min_size=2, max_size=2), max_size=6),
                   st.dictionaries(st.sampled_from(["aerial_m", "ground", "x y", "polygon", "blocks"]),
                                   st.integers(-1, 5), max_size=3))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v > 0 else "-inf") if v in (float("inf"), float("-inf")) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return str(v)


TABLE_LINES = {"study": 'planners = ["AGD", "DARP"]', "maps": "height_m = 200", "fleet": "max_total = 3",
               "tasks": "[[tasks]]", "simulation": "cell_m = 2.0", "comparisons": 'fixed_planner = "AGD"'}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=st.lists(st.tuples(st.sampled_from(sorted(TABLE_LINES)), st.data()), min_size=0, max_size=3))
def test_random_study_files_give_one_line_or_load(tmp_path_factory, changes):
    import contextlib
    import io

    from milpdesign.cli import main
    text = STUDY
    for table, data in changes:
        fields = [f.name for f in SCHEMAS[table].fields if f.kind not in ("table", "tables")] or ["name"]
        key = data.draw(st.sampled_from([*fields, "unknown_key"]))
        value = data.draw(VALUES)
        anchor = TABLE_LINES[table]
        if table == "tasks":
            text = text.replace("[[tasks]]\n", f"[[tasks]]\n{key} = {_toml_value(value)}\n", 1)
        elif f"\n{key} = " in text and table != "comparisons":
            continue  # a duplicate key is a TOML error: covered, and it would hide the value's check
        else:
            text = text.replace(anchor, f"{anchor}\n{key} = {_toml_value(value)}", 1)
    folder = tmp_path_factory.mktemp("prop")
    path = folder / "s.toml"
    path.write_text(text)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(["-q", "table", str(path), "--cache", str(folder / "store")])
        except SystemExit as exc:
            code = exc.code
    message = err.getvalue()
    assert "Traceback" not in message
    assert code == 2 and len(message.strip().splitlines()) == 1 and message.startswith("error: "), message
    # a valid study reaches the store query: "run `milpdesign simulate ...` first"; else it names the file
    assert str(path) in message
