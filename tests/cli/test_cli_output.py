"""The command line's printed results on a small study with sampled missions, simulated once: query
prints the columns of the robot types its design carries only, and the sample-size warning of a
risk level is printed once."""
from __future__ import annotations

import json

import pytest

from milpdesign.cli import main

STUDY = """
name = "few-missions"
title = "Eight sampled missions (test)"
planners = ["AGD"]

[[maps]]
name = "field"
width_m = 120
height_m = 200

[fleet]
types = ["aerial_m", "ground"]
max_per_type = { aerial_m = 1, ground = 1 }
max_total = 1

[[tasks]]
name = "cover"
requirements = [{ map = "field", coverage = 0.95 }]

[simulation]
cell_m = 4.0
dt_s = 1.0
ds_m = 1.0
seed = 0

[uncertainty]
scenarios = 8
seed = 0
speed_factor = { aerial = [0.75, 1.0], ground = [0.9, 1.0] }
"""
WARNING = "8 missions are too few for risk 0.9"


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """(study file, cache) with every run of the study stored."""
    folder = tmp_path_factory.mktemp("few")
    study, cache = folder / "few.toml", folder / "cache"
    study.write_text(STUDY)
    assert main(["simulate", str(study), "--cache", str(cache), "--workers", "1", "-q"]) == 0
    return str(study), str(cache)


def _columns(type_: str) -> list[str]:
    return [f"{k}_{type_}" for k in ("n", "actuation", "battery", "capacity_wh")]


@pytest.mark.parametrize("minimize, carried", [("cost_usd", "aerial_m"), ("time_s", "ground")])
def test_query_prints_only_the_carried_types_columns(stored, minimize, carried, capsys):
    study, cache = stored
    assert main(["query", study, "--cache", cache, "--minimize", minimize]) == 0
    title, header, row = capsys.readouterr().out.strip().split("\n")
    assert title == f"# cover: least {minimize} with no budget"
    assert header.split() == ["cost_usd", "energy_wh", "time_s", "planner", *_columns(carried)]
    assert len(row.split()) == len(header.split()) and row.split()[4] == "1"
    assert main(["query", study, "--cache", cache, "--minimize", minimize, "--json"]) == 0  # the same design
    (design,) = json.loads(capsys.readouterr().out)["designs"]
    assert list(design["design"]["robots"]) == [carried]


@pytest.mark.parametrize("command", ["solve", "query"])
def test_risk_sample_warning_is_printed_once(stored, command, capsys):
    study, cache = stored
    assert main([command, study, "--cache", cache, "--risk", "0.9"]) == 0
    out, err = capsys.readouterr()
    assert (out + err).count(WARNING) == 1 and err.count(WARNING) == 1
    if command == "solve":
        assert "risk 0.9: every design meets at least 8 of 8 sampled missions" in out
