"""The coverage raster's cell size: at least 1 cm (a cell of 1e-300 m overflowed the size check),
and at that bound the largest map's raster is still counted and refused with its numbers."""
from __future__ import annotations

import pytest

from tests.support.cli_errors import STUDY, assert_one_line_error, edit, run_cli

from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.study import load_study


@pytest.mark.parametrize("cell", ["1e-300", "5e-324", "0.001", "0.00999", "0", "-1", "100.5", "nan"])
def test_cells_outside_one_centimetre_to_100_m_are_refused(tmp_path, capsys, cell):
    path = tmp_path / "s.toml"
    path.write_text(edit(STUDY, "cell_m = 2.0", f"cell_m = {cell}"))
    code, err = run_cli(["table", path, "--cache", tmp_path / "store"], capsys)
    assert_one_line_error(code, err, "s.toml", "key 'simulation', field 'cell_m'", "[0.01, 100] m")


def test_the_smallest_cell_on_the_largest_map_is_counted_and_refused(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(edit(STUDY, "width_m = 100\nheight_m = 200", "width_m = 100000\nheight_m = 100000",
                         "cell_m = 2.0", "cell_m = 0.01"))
    study = load_study(path)
    size = study.size(load_catalog())
    assert size.raster_cells == {"M": 10**14}
    with pytest.raises(InputError, match=r"needs a raster of 100,000,000,000,000 cells, above the limit"):
        study.check_size(load_catalog())
