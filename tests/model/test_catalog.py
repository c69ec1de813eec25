"""Catalog loading and its validation errors (one per error kind)."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from milpdesign.model.catalog import DEFAULT_CATALOG_DIR, load_catalog
from milpdesign.model.errors import InputError


def test_paper_tables_loaded():
    c = load_catalog()
    assert [b.technology for b in c.batteries] == ["LiPo", "LCO", "LMO", "NiH2", "NiMH", "LFP", "NiCad", "SLA"]
    assert c.robot_types == ("aerial_m", "aerial_l", "ground")
    assert c.variants("aerial_l") == ("V1", "V2")
    a = c.actuation_module("aerial_l", "V1")
    assert (a.v_max_mps, a.m_max_kg, a.p_idle_w, a.cost_usd, a.mass_kg) == (20.0, 15.0, 250.0, 4000.0, 4.0)
    s = c.sensing_module("ground")
    sensing = (s.sensing_radius_m, s.lambda_base_per_s, s.sigma_d_m, s.beta_v_s_per_m, s.p_req_w)
    assert sensing == (30, 0.99, 26, 0.02, 35)
    spec = c.robot_spec("aerial_m", "V2")
    assert spec.v_max_mps == 13.0 and spec.sensing_radius_m == 12.0 and spec.p_req_w == 20.0


@pytest.fixture
def catalog_copy(tmp_path) -> Path:
    target = tmp_path / "catalog"
    shutil.copytree(DEFAULT_CATALOG_DIR, target)
    return target


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


@pytest.mark.parametrize("file, old, new, expected", [
    ("battery.csv", "alpha_wh_per_usd", "alpha", "battery.csv, row 1, field 'alpha_wh_per_usd': missing column"),
    ("sensing.csv", "mass_kg", "mass_kg,colour", "sensing.csv, row 1, field 'colour': unknown column"),
    ("actuation.csv", "aerial_m,V1,10.0", "aerial_m,V1,fast", "actuation.csv, row 2, field 'v_max_mps': not a number"),
    ("actuation.csv", "ground,V2,7.0,1.5,1.0,1.0,1.0,3,5,100,200,1750", "ground,V2,7.0,1.5,1.0,1.0,1.0,3,5,100,200,-1",
     "actuation.csv, row 7, field 'cost_usd': must be a number in [0, 10000000] USD, got -1"),
    ("actuation.csv", "ground,V2", "ground,V1",
     "actuation.csv, row 7, field 'variant': duplicate entry ground V1 (first at row 6)"),
    ("battery.csv", "LFP,90", "LFP,0",
     "battery.csv, row 7, field 'rho_wh_per_kg': must be a number in [1, 1000] Wh/kg, got 0"),
    ("actuation.csv", "3.5,reeds_shepp,aerial", "3.5,reeds_shepp,ground",
     "actuation.csv, row 5, field 'kind': robot type aerial_l is ground here but aerial at row 4"),
    ("actuation.csv", "aerial_l,V2", "aerial-l,V2", "actuation.csv, row 5, field 'robot_type': bad robot type name"),
    ("actuation.csv", "10,reeds_shepp,ground", "10,reeds_shepp,wheeled",
     "actuation.csv, row 6, field 'kind': unknown value 'wheeled'; expected one of aerial, ground"),
])
def test_validation_errors_name_file_row_field(catalog_copy, file, old, new, expected):
    _edit(catalog_copy / file, old, new)
    with pytest.raises(InputError) as info:
        load_catalog(catalog_copy)
    message = str(info.value)
    assert expected in message
    assert "\n" not in message


def test_type_without_sensing_is_an_error(catalog_copy):
    path = catalog_copy / "sensing.csv"
    path.write_text("\n".join(line for line in path.read_text().splitlines() if not line.startswith("ground")) + "\n")
    with pytest.raises(InputError, match=r"ground has an actuation module .* but no sensing module"):
        load_catalog(catalog_copy)


def test_missing_folder_and_file(tmp_path, catalog_copy):
    with pytest.raises(InputError, match="catalog folder not found"):
        load_catalog(tmp_path / "nope")
    (catalog_copy / "battery.csv").unlink()
    with pytest.raises(InputError, match=r"battery\.csv: catalog file not found"):
        load_catalog(catalog_copy)
