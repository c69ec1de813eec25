"""Catalog numbers are plain ASCII decimals: Python's float() also reads digit separators
(``1_000``) and non-ASCII digits, which no spreadsheet or other CSV reader would; those are
refused on one line naming file, row and field. inf and nan reach the range check."""
from __future__ import annotations

import shutil

import pytest

from milpdesign.model.catalog import DEFAULT_CATALOG_DIR, load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.validation import Range, csv_number


def catalog_with_cost(tmp_path, text: str):
    folder = tmp_path / "catalog"
    shutil.copytree(DEFAULT_CATALOG_DIR, folder)
    path = folder / "sensing.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    row = lines[1].split(",")
    row[header.index("cost_usd")] = text
    path.write_text("\n".join([lines[0], ",".join(row), *lines[2:]]) + "\n")
    return folder


@pytest.mark.parametrize("text, words", [
    ("1_000", "not a number: '1_000' (write it without digit separators)"),
    ("1_0.5", "digit separators"),
    ("\u0661\u0660", "not a number"),  # Arabic-Indic digits: float() reads 10
    ("\uff11\uff10", "not a number"),  # full-width digits
    ("0x10", "not a number"),
    ("1e", "not a number"),
    ("nan", "got nan"),
    ("-inf", "got -inf"),
], ids=["underscore", "underscore decimal", "arabic-indic", "full-width", "hex", "bare exponent", "nan", "-inf"])
def test_catalog_numbers_python_alone_reads_are_refused(tmp_path, text, words):
    with pytest.raises(InputError) as info:
        load_catalog(catalog_with_cost(tmp_path, text))
    message = str(info.value)
    assert "sensing.csv, row 2, field 'cost_usd'" in message and words in message and "\n" not in message


@pytest.mark.parametrize("text, value", [("1000", 1000.0), ("1e3", 1000.0), ("+3E-2", 0.03), (".5", 0.5),
                                         ("5.", 5.0), ("-0", 0.0)])
def test_plain_decimals_read_as_float_reads_them(text, value):
    assert csv_number("f.csv", 2, "x", text, Range(-1e6, 1e6)) == value == float(text)


def test_the_bundled_catalog_still_loads(tmp_path):
    assert load_catalog(catalog_with_cost(tmp_path, "1000")).sensing[0].cost_usd == 1000.0
