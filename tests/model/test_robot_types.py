"""Robot types come from the catalog: a type that exists only in a user's catalog (here ``rover``,
a ground robot, and ``scout``, an aerial robot whose name does not say so) runs end to end, and
the paper's catalog keeps its run keys and design-table columns."""
from __future__ import annotations

import dataclasses
import re
import shutil

import numpy as np
import pandas as pd
import pytest

from simulation.avoidance import first_blocked_sample
from simulation.executor import execute
from simulation.model import MapSpec, NoGoZone
from simulation.run import RunSpec
from tests.support.text_checks import check_report_text

from milpdesign.cli import main
from milpdesign.model.catalog import DEFAULT_CATALOG_DIR, PAPER_ROBOT_TYPES, load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.front import read_front
from milpdesign.model.problem import design_table_columns
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import study_runs

# rover: slow and cheap, so the cheapest design is a rover and the front must hold one.
ROVER = "rover,V1,3.0,1.0,1.0,1.0,1.0,1,2,60,40,300,8,reeds_shepp,ground"
SCOUT = "scout,V1,9.0,1.5,2.0,1.0,1.0,4,7,5,45,450,1.0,reeds_shepp,aerial"
SENSING = ["rover,imp1,20,0.99,20,0.02,25,80,2.0", "scout,imp1,10,0.95,8,0.004,15,90,0.3"]

STUDY = """name = "rovers"
title = "A catalog's own robot types"
planners = ["AGD"]

[[maps]]
name = "S"
width_m = 100
height_m = 100

[fleet]
types = ["ground", "rover", "scout"]
max_per_type = { ground = 1, rover = 1, scout = 1 }
max_total = 2
fixed_actuation = { ground = "V1" }

[[tasks]]
name = "coverage 90% on S"
requirements = [{ map = "S", coverage = 0.9 }]

[simulation]
cell_m = 4.0
"""


@pytest.fixture()
def catalog_dir(tmp_path):
    d = tmp_path / "catalog"
    shutil.copytree(DEFAULT_CATALOG_DIR, d)
    with open(d / "actuation.csv", "a") as f:
        f.write(ROVER + "\n" + SCOUT + "\n")
    with open(d / "sensing.csv", "a") as f:
        f.write("\n".join(SENSING) + "\n")
    return d


def test_catalog_types_in_row_order_with_their_kind(catalog_dir):
    catalog = load_catalog(catalog_dir)
    assert catalog.robot_types == (*PAPER_ROBOT_TYPES, "rover", "scout")
    kinds = [catalog.robot_spec(t, catalog.variants(t)[0]).kind for t in catalog.robot_types]
    assert kinds == ["aerial", "aerial", "ground", "ground", "aerial"]  # scout: declared, not from the name
    assert load_catalog().robot_types == PAPER_ROBOT_TYPES


def test_kind_enters_the_run_key_only_against_the_name_rule(catalog_dir):
    catalog = load_catalog(catalog_dir)
    world = MapSpec("S", 100.0, 100.0)
    paper = RunSpec.build(world, "AGD", [catalog.robot_spec("ground", "V1"), catalog.robot_spec("rover", "V1")])
    assert all("kind" not in r for r in paper.canonical()["robots"])  # the name rule gives their kind
    scout = RunSpec.build(world, "AGD", [catalog.robot_spec("scout", "V1")])
    assert scout.canonical()["robots"][0]["kind"] == "aerial"
    grounded = dataclasses.replace(catalog.robot_spec("scout", "V1"), kind="ground")
    as_ground = RunSpec.build(world, "AGD", [grounded])
    assert as_ground.key != scout.key
    with pytest.raises(ValueError, match="unknown robot kind 'boat'"):
        dataclasses.replace(catalog.robot_spec("scout", "V1"), kind="boat")


def test_paper_catalog_keeps_keys_and_columns():
    """A catalog without the kind column (as every catalog before it) gives the same robots and
    run keys as the bundled one, which declares the paper's kinds."""
    bundled = load_catalog()
    assert design_table_columns(bundled.robot_types) == design_table_columns()
    for name in ("cs1", "cs3"):
        study = load_study(name)
        keys = [s.key for *_, s in study_runs(study, bundled)]
        assert len(keys) == len(set(keys)) > 1000
        assert all("kind" not in r for *_, s in study_runs(study, bundled)[:50] for r in s.canonical()["robots"])


def test_catalog_without_kind_column_defaults_from_the_name(tmp_path):
    d = tmp_path / "old"
    shutil.copytree(DEFAULT_CATALOG_DIR, d)
    lines = (d / "actuation.csv").read_text().splitlines()
    (d / "actuation.csv").write_text("\n".join(line.rsplit(",", 1)[0] for line in lines) + "\n")
    assert "kind" not in lines[0].rsplit(",", 1)[0]
    old, bundled = load_catalog(d), load_catalog()
    assert [old.robot_spec(a.robot_type, a.variant) for a in old.actuation] == \
        [bundled.robot_spec(a.robot_type, a.variant) for a in bundled.actuation]
    study = load_study("cs2")
    assert [s.key for *_, s in study_runs(study, old)] == [s.key for *_, s in study_runs(study, bundled)]


def test_unknown_kind_is_a_one_line_error(catalog_dir, tmp_path, capsys):
    text = (catalog_dir / "actuation.csv").read_text()
    (catalog_dir / "actuation.csv").write_text(text.replace("reeds_shepp,ground\nscout", "reeds_shepp,wheels\nscout"))
    study = tmp_path / "rovers.toml"
    study.write_text(STUDY)
    code = main(["run", str(study), "--data", str(catalog_dir), "--cache", str(tmp_path / "c"),
                 "--reports", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "Traceback" not in err
    assert str(catalog_dir / "actuation.csv") in err and "row 8" in err and "field 'kind'" in err and "'wheels'" in err


def test_study_naming_a_type_the_catalog_lacks(tmp_path):
    study = tmp_path / "rovers.toml"
    study.write_text(STUDY)
    with pytest.raises(InputError, match=r"field 'types\[1\]': robot type 'rover' is not in the catalog"):
        load_study(study).check(load_catalog())


def test_user_catalog_type_runs_end_to_end(catalog_dir, tmp_path):
    """~4 s: 6 small AGD runs, the front, the report."""
    study = tmp_path / "rovers.toml"
    study.write_text(STUDY)
    reports = tmp_path / "reports"
    code = main(["run", str(study), "--data", str(catalog_dir), "--cache", str(tmp_path / "cache"),
                 "--reports", str(reports), "--workers", "2"])
    assert code == 0
    out = reports / "rovers"
    table = pd.read_csv(out / "design_table.csv")
    assert {"n_rover", "n_scout", "energy_wh_rover"} <= set(table.columns)
    front = read_front(out / "front.csv")
    assert any(p.types["rover"].count > 0 for p in front.points)
    cheapest = min(front.points, key=lambda p: p.cost_usd)
    assert cheapest.fleet_label == "1 rover V1"
    text = (out / "README.md").read_text()
    assert "rover" in text and not re.search(r"\bnan\b", text, re.I) and check_report_text(text) == []


def test_declared_kind_decides_who_may_cross_a_ground_zone(catalog_dir):
    """The executor routes by the catalog's kind, not the name: the aerial scout flies straight
    over a ground no-go zone, the rover (and an 'aerial_*'-named robot declared ground) goes round."""
    square = ((0.0, 0.0), (600.0, 0.0), (600.0, 300.0), (0.0, 300.0))
    zone = NoGoZone(((250.0, 50.0), (350.0, 50.0), (350.0, 250.0), (250.0, 250.0)), ("ground",))
    world = MapSpec("z", 600.0, 300.0, (), square, (), (zone,))
    catalog = load_catalog(catalog_dir)
    grounded = dataclasses.replace(catalog.robot_spec("aerial_m", "V1"), kind="ground")
    lengths = {}
    for name, spec in (("scout", catalog.robot_spec("scout", "V1")), ("rover", catalog.robot_spec("rover", "V1")),
                       ("grounded", grounded)):
        tr = execute(spec, (100.0, 150.0), np.array([[500.0, 150.0]]), world=world)
        assert first_blocked_sample(world, spec.kind, tr.x_m, tr.y_m) is None
        lengths[name] = float(np.sum(np.hypot(np.diff(tr.x_m), np.diff(tr.y_m))))
    assert lengths["scout"] == pytest.approx(400.0, abs=1e-6)
    assert lengths["rover"] > 450.0 and lengths["grounded"] > 450.0  # round the 200 m tall zone
