"""Bad inputs through the command line: catalogs, study files and arguments.

Each case builds a bad copy of ``data/catalogs`` or of a study file in ``tmp_path`` and runs
``milpdesign.cli.main`` in-process (a few as a subprocess) with a command that fails at load or
validation time (no simulation). Every case must exit with status 2, print exactly one line to
stderr, no traceback, and name the file (or argument) and the field.
"""
from __future__ import annotations

import dataclasses
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.cli_errors import STUDY, assert_one_line_error, edit, run_cli

from milpdesign.model.catalog import DEFAULT_CATALOG_DIR, RANGES, load_catalog
from milpdesign.model.study import MAX_RASTER_CELLS, MAX_ROBOTS_PER_FLEET, MAX_RUNS, load_study

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def catalog_copy(tmp_path) -> Path:
    target = tmp_path / "catalog"
    shutil.copytree(DEFAULT_CATALOG_DIR, target)
    return target


# --- catalogs: `milpdesign catalog --data DIR` ------------------------------------------------

A_V1 = "aerial_m,V1,10.0,1.5,2.0,1.0,1.0,4,7,5,50,500,1.0,reeds_shepp,aerial"  # actuation.csv row 2
A_HEADER = ("robot_type,variant,v_max_mps,a_lat_max_mps2,a_lon_max_mps2,r_turn_m,turn_rate_max_radps,"
            "c_vel_ws2_per_m2,c_acc_ws2_per_m,m_max_kg,p_idle_w,cost_usd,mass_kg,path_type,kind")
S_HEADER = "robot_type,module,sensing_radius_m,lambda_base_per_s,sigma_d_m,beta_v_s_per_m,p_req_w,cost_usd,mass_kg"
S_GROUND = "ground,imp1,30,0.99,26,0.02,35,150,2.5"  # sensing.csv row 4


def a_row(**values) -> str:
    """actuation.csv row 2 (aerial_m V1) with some columns changed."""
    cells = dict(zip(A_HEADER.split(","), A_V1.split(",")))
    cells.update({k: str(v) for k, v in values.items()})
    return ",".join(cells.values())


def s_row(**values) -> str:
    cells = dict(zip(S_HEADER.split(","), S_GROUND.split(",")))
    cells.update({k: str(v) for k, v in values.items()})
    return ",".join(cells.values())


# (file, old, new, expected fragments: row / field / message)
CATALOG_CASES = [
    ("actuation.csv", A_V1, a_row(v_max_mps="1e308"), ["row 2", "field 'v_max_mps'", "[0.1, 100] m/s"]),
    ("actuation.csv", A_V1, a_row(v_max_mps="nan"), ["row 2", "field 'v_max_mps'", "got nan"]),
    ("actuation.csv", A_V1, a_row(v_max_mps="inf"), ["row 2", "field 'v_max_mps'", "got inf"]),
    ("actuation.csv", A_V1, a_row(cost_usd="1e308"), ["row 2", "field 'cost_usd'", "[0, 10000000] USD"]),
    ("actuation.csv", A_V1, a_row(a_lat_max_mps2="0"), ["row 2", "field 'a_lat_max_mps2'", "got 0"]),
    ("actuation.csv", A_V1, a_row(r_turn_m="-1"), ["row 2", "field 'r_turn_m'"]),
    ("actuation.csv", A_V1, a_row(p_idle_w="2e6"), ["row 2", "field 'p_idle_w'", "[0, 100000] W"]),
    ("actuation.csv", A_V1, a_row(c_vel_ws2_per_m2="fast"), ["row 2", "field 'c_vel_ws2_per_m2'", "not a number"]),
    ("actuation.csv", A_V1, a_row(mass_kg="5.0"), ["row 2", "field 'm_max_kg'", "no mass for a battery"]),
    ("actuation.csv", A_V1, a_row(variant=""), ["row 2", "field 'variant'", "empty value"]),
    ("actuation.csv", A_V1, a_row(path_type="dubins"), ["row 2", "field 'path_type'", "unknown value 'dubins'"]),
    ("actuation.csv", A_V1, a_row(kind="flying"), ["row 2", "field 'kind'", "unknown value 'flying'",
                                                   "expected one of aerial, ground"]),
    ("actuation.csv", "aerial_m,V2", "aerial_m,V1", ["row 3", "field 'variant'", "duplicate entry aerial_m V1"]),
    ("actuation.csv", A_V1, A_V1 + ",extra", ["row 2", "16 fields but the header has 15", "'extra'"]),
    ("actuation.csv", A_V1, A_V1.rsplit(",", 1)[0], ["row 2", "field 'kind'", "14 fields"]),
    ("actuation.csv", "mass_kg,path_type", "cost_usd,path_type", ["row 1", "field 'cost_usd'", "duplicate column"]),
    ("actuation.csv", ",path_type", ",path_type,colour", ["row 1", "field 'colour'", "unknown column"]),
    ("actuation.csv", ",r_turn_m,", ",r_turn,", ["row 1", "field 'r_turn_m'", "missing column"]),
    ("sensing.csv", S_GROUND, s_row(sensing_radius_m="1e308"), ["row 4", "field 'sensing_radius_m'", "[1, 10000] m"]),
    ("sensing.csv", S_GROUND, s_row(sigma_d_m="0"), ["row 4", "field 'sigma_d_m'"]),
    ("sensing.csv", S_GROUND, s_row(lambda_base_per_s="-0.5"), ["row 4", "field 'lambda_base_per_s'"]),
    ("sensing.csv", S_GROUND, s_row(cost_usd="1e12"), ["row 4", "field 'cost_usd'"]),
    ("sensing.csv", S_GROUND, s_row(robot_type="aerial_l"), ["row 4", "field 'robot_type'", "duplicate entry"]),
    ("battery.csv", "LiPo,250,2.50", "LiPo,250,2.50,", ["row 2", "4 fields but the header has 3"]),
    ("battery.csv", "LFP,90", "LFP,0", ["row 7", "field 'rho_wh_per_kg'", "[1, 1000] Wh/kg"]),
    ("battery.csv", "LFP,90,1.50", "LFP,90,1e9", ["row 7", "field 'alpha_wh_per_usd'"]),
    ("battery.csv", "NiCad", "LiPo", ["row 8", "field 'technology'", "duplicate entry LiPo"]),
    ("battery.csv", "technology,rho", "technology,technology,rho", ["row 1", "field 'technology'", "duplicate column"]),
    ("battery.csv", "technology,rho_wh_per_kg,alpha_wh_per_usd", "technology;rho_wh_per_kg;alpha_wh_per_usd",
     ["row 1", "field 'technology'", "missing column", "must be comma-separated"]),
    ("battery.csv", "LMO,150,2.84", "LMO,150,\x00", ["row 4", "field 'alpha_wh_per_usd'", "not a number"]),
    ("battery.csv", "LMO,150,2.84", 'LMO,150,"2.84', ["not valid CSV"]),
]


@pytest.mark.parametrize("file, old, new, expected", CATALOG_CASES)
def test_bad_catalog_value(catalog_copy, capsys, file, old, new, expected):
    path = catalog_copy / file
    path.write_text(edit(path.read_text(), old, new))
    assert_one_line_error(*run_cli(["catalog", "--data", catalog_copy], capsys), str(path), *expected)


def _not_utf8(path: Path) -> None:
    path.write_bytes(path.read_bytes().replace(b"imp1", "imp\u00e9".encode("latin-1"), 1))


def _empty(path: Path) -> None:
    path.write_text("")


def _header_only(path: Path) -> None:
    path.write_text(path.read_text().splitlines()[0] + "\n")


def _folder(path: Path) -> None:
    path.unlink()
    path.mkdir()


def _missing(path: Path) -> None:
    path.unlink()


def _drop_ground(path: Path) -> None:
    path.write_text("".join(line for line in path.read_text().splitlines(True) if not line.startswith("ground")))


@pytest.mark.parametrize("file, damage, expected", [
    ("sensing.csv", _not_utf8, ["not UTF-8", "byte 0xe9 at byte offset", "(line 2, column 13)"]),
    ("battery.csv", _empty, ["row 1", "empty file"]),
    ("battery.csv", _header_only, ["no data rows"]),
    ("actuation.csv", _folder, ["is a folder"]),
    ("actuation.csv", _missing, ["catalog file not found"]),
    ("sensing.csv", _drop_ground, ["field 'robot_type'", "ground has an actuation module"]),
])
def test_damaged_catalog_file(catalog_copy, capsys, file, damage, expected):
    damage(catalog_copy / file)
    assert_one_line_error(*run_cli(["catalog", "--data", catalog_copy], capsys), str(catalog_copy / file), *expected)


def test_catalog_with_byte_order_marks_loads_as_the_default(catalog_copy):
    for name in ("battery.csv", "actuation.csv", "sensing.csv"):
        path = catalog_copy / name
        path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    bom, default = load_catalog(catalog_copy), load_catalog()
    assert (bom.batteries, bom.actuation, bom.sensing) == (default.batteries, default.actuation, default.sensing)


def test_catalog_docstring_states_every_range():
    """The ranges the docs state are the ranges enforced (no drift), and each bound is where it says."""
    import milpdesign.model.catalog as catalog_module
    doc = catalog_module.__doc__.splitlines()
    for column, rng in RANGES.items():
        bounds = str(rng).removesuffix(f" {rng.unit}")  # e.g. "(0, 100]"
        assert any(f" {column} " in line and f" {bounds} " in f"{line} " for line in doc), (column, bounds)
        assert rng.problem(rng.high) is None and rng.problem(math.nextafter(rng.high, math.inf)) is not None
        assert (rng.problem(rng.low) is None) == (not rng.low_open)


# --- study files: `milpdesign table STUDY` (fails before the store is read) ------------------

STUDY_CASES = [
    # (old, new, ...more pairs, expected fragments)
    (("[fleet]\nmax_per_type = { aerial_m = 2, aerial_l = 1, ground = 1 }\nmax_total = 3\n", ""),
     ["field 'fleet'", "no [fleet] table"]),
    (("max_per_type = { aerial_m = 2, aerial_l = 1, ground = 1 }", "max_per_type = 1"),
     ["key 'fleet', field 'max_per_type'", "must be a table"]),
    (("max_total = 3", 'max_total = 3\nfixed_actuation = { ground = "V9" }'),
     ["key 'fleet.fixed_actuation', field 'ground'", "no actuation variant 'V9'", "V1, V2"]),
    (("max_total = 3", 'max_total = 3\nhomogeneous = "false"'),
     ["key 'fleet', field 'homogeneous'", "must be true or false"]),
    (("max_total = 3", "max_total = 3\nhomogeneous = 0"), ["key 'fleet', field 'homogeneous'"]),
    (('planners = ["AGD", "DARP"]', "planners = []"), ["field 'planners'", "empty"]),
    (('planners = ["AGD", "DARP"]', 'planners = "AGD"'), ["field 'planners'", "must be an array", "'AGD'"]),
    (('planners = ["AGD", "DARP"]', 'planners = ["AGD", "RRT"]'), ["field 'planners[1]'", "unknown planner 'RRT'"]),
    (('planners = ["AGD", "DARP"]', 'planners = ["AGD", "AGD"]'), ["field 'planners[1]'", "listed twice"]),
    (('planners = ["AGD", "DARP"]', 'planners = ["AGD", 7]'), ["field 'planners[1]'", "must be a string"]),
    (("max_total = 3", "max_total = 3\ntypes = []"), ["key 'fleet', field 'types'", "empty"]),
    (("max_total = 3", 'max_total = 3\ntypes = "ground"'), ["key 'fleet', field 'types'", "must be an array"]),
    (("max_total = 3", 'max_total = 3\ntypes = ["ground", "boat"]'), ["key 'fleet', field 'types[1]'", "'boat'"]),
    (("aerial_m = 2, aerial_l = 1, ground = 1", "aerial_m = 0, aerial_l = 0, ground = 0"),
     ["key 'fleet', field 'max_per_type'", "design space is empty"]),
    (("aerial_m = 2, aerial_l = 1, ground = 1", "aerial_m = 2", "max_total = 3", ""),
     ["key 'fleet', field 'max_per_type'", "no count limit for robot type aerial_l"]),
    (("ground = 1 }", 'ground = "1" }'), ["key 'fleet.max_per_type', field 'ground'", "must be a number"]),
    (("ground = 1 }", "ground = 1.5 }"), ["key 'fleet.max_per_type', field 'ground'", "must be an integer"]),
    (("ground = 1 }", "ground = -1 }"), ["key 'fleet.max_per_type', field 'ground'", "[0, 1000]"]),
    (("ground = 1 }", "ground = 1, boat = 1 }"),
     ["key 'fleet.max_per_type', field 'boat'", "robot type 'boat' is not in the catalog"]),
    (("max_total = 3", "max_total = 0"), ["key 'fleet', field 'max_total'", "[1, 1000]"]),
    (("max_total = 3", "max_total = true"),
     ["key 'fleet', field 'max_total'", "must be a number (an integer), got True"]),
    (("aerial_m = 2, aerial_l = 1, ground = 1", "aerial_m = 1000, aerial_l = 1000, ground = 1000", "max_total = 3", ""),
     ["key 'fleet', field 'max_per_type'", "up to 3000 robots", f"limit of {MAX_ROBOTS_PER_FLEET}", "--force"]),
    (("aerial_m = 2, aerial_l = 1, ground = 1", "aerial_m = 30, aerial_l = 30, ground = 30", "max_total = 3", ""),
     ["key 'fleet', field 'max_per_type'", "at least 453,960 runs", f"{MAX_RUNS:,}", "--force"]),
    (("width_m = 100", "width_m = 1e9"), ["key 'maps[0]', field 'width_m'", "[1, 100000] m"]),
    (("width_m = 100", "width_m = 90000", "height_m = 200", "height_m = 2000"),
     ["key 'maps[0]', field 'width_m'", "45,000,000 cells", f"{MAX_RASTER_CELLS:,}", "--force"]),
    (("width_m = 100", 'width_m = "100"'), ["key 'maps[0]', field 'width_m'", "must be a number"]),
    (("n_targets = 3", "n_targets = 1000000"), ["key 'maps[0]', field 'n_targets'", "[0, 1000]"]),
    (("target_seed = 1", "target_seed = -1"), ["key 'maps[0]', field 'target_seed'"]),
    (("n_targets = 3\ntarget_seed = 1", 'targets = "abc"'), ["key 'maps[0]', field 'targets'", "must be an array"]),
    (("n_targets = 3\ntarget_seed = 1", "targets = [[50, 500]]"),
     ["key 'maps[0]', field 'targets[0]'", "y within the map", "got 500"]),
    (("n_targets = 3\ntarget_seed = 1", "targets = [[50]]"), ["key 'maps[0]', field 'targets[0]'", "[x_m, y_m]"]),
    (("n_targets = 3\n", ""), ["key 'maps[0]', field 'target_seed'", "give n_targets too"]),
    (("[[maps]]", "[maps]"), ["field 'maps'", "must be an array of tables"]),
    (('name = "M"\nwidth', 'name = ""\nwidth'), ["key 'maps[0]', field 'name'", "must not be empty"]),
    (('[[tasks]]\nname = "cover"\nrequirements = [{ map = "M", coverage = 0.9 }]\n', ""),
     ["field 'tasks'", "no [[tasks]]"]),
    (("requirements = [{", "requirements = {", "coverage = 0.9 }]", "coverage = 0.9 }"),
     ["key 'tasks[0]', field 'requirements'", "must be an array of tables"]),
    (("requirements = [{ map = \"M\", coverage = 0.9 }]", "requirements = []"),
     ["key 'tasks[0]', field 'requirements'", "at least one requirement"]),
    (("coverage = 0.9", "coverage = 0"), ["key 'tasks[0].requirements[0]', field 'coverage'", "(0, 1]"]),
    (("coverage = 0.9", 'coverage = "high"'), ["key 'tasks[0].requirements[0]', field 'coverage'"]),
    (("coverage = 0.9", "detect_k = 2, detect_delta = 1.0"),
     ["key 'tasks[0].requirements[0]', field 'detect_delta'", "below 1"]),
    (("coverage = 0.9", "detect_k = 2"), ["key 'tasks[0].requirements[0]', field 'detect_delta'", "needs both"]),
    (("coverage = 0.9", "detect_k = 4, detect_delta = 0.9"), ["field 'detect_k'", "map M has 3 targets"]),
    (('map = "M"', 'map = "Q"'), ["key 'tasks[0].requirements[0]', field 'map'", "unknown map 'Q'"]),
    (('name = "AGD only"', 'name = "cover"'), ["key 'comparisons[0]', field 'name'", "already the name"]),
    (('fixed_planner = "AGD"', 'fixed_planner = "MRTA"'), ["key 'comparisons[0]', field 'fixed_planner'"]),
    (('fixed_planner = "AGD"', "fixed_planner = 3"), ["key 'comparisons[0]', field 'fixed_planner'"]),
    (('fixed_planner = "AGD"', 'fixed_actuation = { aerial_l = "V7" }'),
     ["key 'comparisons[0].fixed_actuation', field 'aerial_l'", "'V7'"]),
    (("cell_m = 2.0", "cell_m = 0"), ["key 'simulation', field 'cell_m'", "[0.01, 100] m"]),
    (("cell_m = 2.0", 'cell_m = 2.0\ndt_s = "1"'), ["key 'simulation', field 'dt_s'", "must be a number"]),
    (("cell_m = 2.0", "cell_m = 2.0\nseed = 1.5"), ["key 'simulation', field 'seed'", "integer"]),
    (("cell_m = 2.0", "cell = 2.0"), ["key 'simulation', field 'cell'", "unknown key"]),
    (('name = "t"', 'name = "../elsewhere"'), ["field 'name'", "report folder"]),
    (('name = "t"', 'name = "t"\ntitle = 5'), ["field 'title'", "must be a string"]),
    (('name = "t"', 'name = "t"\nfleet = 3'), ["not valid TOML"]),
    (('[simulation]', '[simulation'), ["not valid TOML"]),
]


@pytest.mark.parametrize("pairs, expected", STUDY_CASES)
def test_bad_study(tmp_path, capsys, pairs, expected):
    path = tmp_path / "bad.toml"
    path.write_text(edit(STUDY, *pairs))
    code, err = run_cli(["table", path, "--cache", tmp_path / "store"], capsys)
    assert_one_line_error(code, err, str(path), *expected)
    assert not (tmp_path / "store").exists()  # refused before the store is opened


def test_study_type_missing_from_the_catalog(tmp_path, catalog_copy, capsys):
    for name in ("actuation.csv", "sensing.csv"):
        _drop_ground(catalog_copy / name)
    path = tmp_path / "s.toml"
    path.write_text(STUDY)
    code, err = run_cli(["table", path, "--data", catalog_copy, "--cache", tmp_path / "store"], capsys)
    assert_one_line_error(code, err, str(path), "key 'fleet.max_per_type', field 'ground'", "not in the catalog")
    path.write_text(edit(STUDY, "max_total = 3", 'max_total = 3\ntypes = ["aerial_m", "ground"]'))
    code, err = run_cli(["table", path, "--data", catalog_copy, "--cache", tmp_path / "store"], capsys)
    assert_one_line_error(code, err, str(path), "key 'fleet', field 'types[1]'", "'ground' is not in the catalog")


_AT = STUDY.index('"cover"') + 4  # the byte replaced by 0xff below (the study is ASCII)


def test_plot_with_a_catalog_lacking_the_asked_fleet(tmp_path, catalog_copy, capsys):
    path = catalog_copy / "actuation.csv"
    path.write_text("".join(line for line in path.read_text().splitlines(True) if ",V2," not in line))
    code, err = run_cli(["plot-plan", "--data", catalog_copy, "--fleet", "1 aerial_m V2", "--out", tmp_path / "p.png"],
                        capsys)
    assert_one_line_error(code, err, str(catalog_copy), "--fleet", "has no actuation module aerial_m V2")
    assert not (tmp_path / "p.png").exists()


@pytest.mark.parametrize("damage, expected", [
    (lambda p: p.write_bytes(STUDY.encode().replace(b'"cover"', b'"cov\xffr"')),
     f"byte 0xff at byte offset {_AT} (line {STUDY.count(chr(10), 0, _AT) + 1}, "
     f"column {_AT - STUDY.rindex(chr(10), 0, _AT)})"),
    (lambda p: p.mkdir(), "is a folder"),
])
def test_unreadable_study(tmp_path, capsys, damage, expected):
    path = tmp_path / "bad.toml"
    damage(path)
    assert_one_line_error(*run_cli(["table", path, "--cache", tmp_path / "store"], capsys), str(path), expected)


def test_study_with_byte_order_mark_loads_as_without(tmp_path):
    (tmp_path / "bom").mkdir()
    plain, bom = tmp_path / "s.toml", tmp_path / "bom" / "s.toml"
    plain.write_text(STUDY)
    bom.write_bytes(b"\xef\xbb\xbf" + STUDY.encode())
    a, b = load_study(plain), load_study(bom)
    assert dataclasses.replace(a, path=b.path) == b


def test_force_lifts_the_size_guard_and_sizes_are_exact(tmp_path):
    from milpdesign.model.errors import InputError
    path = tmp_path / "big.toml"
    path.write_text(edit(STUDY, "width_m = 100", "width_m = 90000", "height_m = 200", "height_m = 2000"))
    study, catalog = load_study(path), load_catalog()
    with pytest.raises(InputError, match="45,000,000 cells"):
        study.check_size(catalog)
    size = study.check_size(catalog, force=True)
    assert size.raster_cells == {"M": 45_000 * 1_000} and size.exact
    assert size.runs == len(study.fleets(catalog)) * 2 and size.robots_per_fleet == 3
    cs1 = load_study("cs1").check_size(catalog)
    assert (cs1.runs, cs1.fleets, cs1.robots_per_fleet, cs1.raster_cells) == (1026, 342, 9, {"M1": 80_000})


# --- command-line arguments --------------------------------------------------------------------

def _file(tmp_path) -> Path:
    path = tmp_path / "a_file"
    path.write_text("x")
    return path


CLI_CASES = [
    (lambda d: ["simulate", "cs1", "--workers", "0"], ["argument --workers", "between 1 and"]),
    (lambda d: ["simulate", "cs1", "--workers", "-3"], ["argument --workers"]),
    (lambda d: ["run", "cs1", "--workers", "two"], ["argument --workers", "'two'"]),
    (lambda d: ["report", "cs1", "--workers", "100000"], ["argument --workers"]),
    (lambda d: ["plot-trajectory", "--planner", "FOO"], ["argument --planner", "unknown planner 'FOO'"]),
    (lambda d: ["table", "cs1", "--out", d], ["argument --out", "is a folder"]),
    (lambda d: ["table", "cs1", "--out", d / "missing" / "t.csv"], ["argument --out", "does not exist"]),
    (lambda d: ["table", "cs1", "--out", _file(d) / "t.csv"], ["argument --out", "is a file, not a folder"]),
    (lambda d: ["solve", "cs1", "--out", _file(d)], ["argument --out", "is a file"]),
    (lambda d: ["solve", "cs1", "--out", _file(d) / "sub"], ["argument --out", "cannot create the folder"]),
    (lambda d: ["run", "cs1", "--reports", _file(d)], ["argument --reports", "is a file"]),
    (lambda d: ["report", "all", "--reports", _file(d)], ["argument --reports", "is a file"]),
    (lambda d: ["catalog", "--data", d / "nope"], ["argument --data", "no such folder"]),
    (lambda d: ["run", "cs1", "--reports", ""], ["argument --reports", "empty path"]),  # not the working folder
    (lambda d: ["simulate", "cs1", "--data", _file(d)], ["argument --data", "is a file"]),
    (lambda d: ["table", "cs1", "--coverage", "0"], ["argument --coverage", "(0, 1]"]),
    (lambda d: ["solve", "cs1", "--coverage", "nan"], ["argument --coverage"]),
    (lambda d: ["plot-plan", "--out", d / "plan.xyz"], ["argument --out", "unknown image format '.xyz'"]),
    (lambda d: ["plot-trajectory", "--out", d / "none" / "t.png"], ["argument --out", "does not exist"]),
    (lambda d: ["robot", "ground", "V1", "--energy-wh", "inf"], ["argument --energy-wh", "finite"]),
    (lambda d: ["query", "cs1", "--max-time-s", "-1"], ["argument --max-time-s"]),
    (lambda d: ["solve", "cs1", "--objectives", "cost_usd"], ["argument --objectives"]),
    (lambda d: ["solve", "cs1", "--solver", "gurobi"], ["argument --solver", "expected milp, pyomo, pyomo:<solver>"]),
    (lambda d: ["simulate"], ["study"]),
    (lambda d: ["simulate", "cs9"], ["error: cs9: study file not found"]),
    (lambda d: ["robot", "ground", "V9", "--energy-wh", "5"], ["no actuation module ground V9"]),
]


@pytest.mark.parametrize("argv, expected", CLI_CASES)
def test_bad_argument(tmp_path, capsys, argv, expected):
    assert_one_line_error(*run_cli(argv(tmp_path), capsys), *expected)


@pytest.mark.parametrize("argv, expected", [
    (["simulate", "cs1", "--workers", "0"], "argument --workers"),
    (["catalog", "--data", "{bad}"], "not UTF-8"),
    (["table", "{study}"], "no [fleet] table"),
])
def test_bad_input_as_a_subprocess(tmp_path, catalog_copy, argv, expected):
    """The installed entry point behaves as main() does: one line, exit 2, no traceback."""
    _not_utf8(catalog_copy / "sensing.csv")
    study = tmp_path / "s.toml"
    study.write_text(edit(STUDY, "[fleet]\nmax_per_type = { aerial_m = 2, aerial_l = 1, ground = 1 }\n"
                          "max_total = 3\n", ""))
    argv = [a.format(bad=catalog_copy, study=study) for a in argv]
    proc = subprocess.run([sys.executable, "-m", "milpdesign", *argv, *(["--cache", str(tmp_path / "c")]
                                                                           if argv[0] == "table" else [])],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert_one_line_error(proc.returncode, proc.stderr, expected)


def test_battery_reason_prints_the_digits_that_differ():
    """'needs 900.0 Wh ... allows 900.0 Wh' would hide why no battery fits: print more digits."""
    import pandas as pd

    from milpdesign.model.problem import DesignProblem, design_table_columns, explain_infeasibility
    from milpdesign.model.resources import battery_mass_budget_kg

    catalog = load_catalog()
    allows_wh = 250 * battery_mass_budget_kg(catalog, "aerial_m", "V1")  # LiPo, the lightest
    row = {c: 0 for c in design_table_columns()}
    row.update(planner="AGD", n_aerial_m=1, actuation_aerial_m="V1", actuation_aerial_l="", actuation_ground="",
               feasible=True, time_s=100.0, energy_wh_aerial_m=allows_wh + 0.004, reason="")
    reason = explain_infeasibility(DesignProblem(pd.DataFrame([row]), catalog))
    assert reason == (f"every battery too heavy: aerial_m V1 needs {allows_wh + 0.004:.3f} Wh, the lightest battery "
                      f"(LiPo) allows {allows_wh:.3f} Wh")
