"""Every CLI subcommand in every output mode, on the bundled ``quick`` study from an empty cache.

Plain, ``-q`` (nothing on stderr: no progress bars, no info lines) and ``-v`` exit 0 and print
something; ``--json``, where a command has it, prints exactly one valid JSON document on stdout
(strict: no NaN). A command added to the parser without a row here fails the coverage test.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from milpdesign.cli import main
from milpdesign.cli.main import build_parser

QUICK = "quick"
SITE = str(Path(__file__).resolve().parents[2] / "data" / "studies" / "great-lawn.toml")  # georeferenced


def commands(tmp: str) -> dict[str, list[str]]:
    """Subcommand -> the arguments of one call on the quick study (outputs under ``tmp``)."""
    return {
        "catalog": [],
        "robot": ["aerial_m", "V1", "--energy-wh", "50"],
        "simulate": [QUICK, "--workers", "2"],
        "table": [QUICK],
        "solve": [QUICK],
        "query": [QUICK, "--max-time-s", "900"],
        "query --maximize": [QUICK, "--maximize", "coverage", "--max-cost-usd", "5000", "--max-time-s", "600"],
        "run": [QUICK, "--reports", f"{tmp}/reports", "--workers", "2"],
        "report": [QUICK, "--reports", f"{tmp}/reports", "--workers", "2"],
        "explore": [QUICK, "--out", f"{tmp}/explore.html"],
        "phase": [QUICK, "--vary", "coverage=0.85:0.95:3", "--out", f"{tmp}/phase", "--workers", "2"],
        "store": ["check"],
        "plot-trajectory": [QUICK, "--out", f"{tmp}/trajectory.png", "--planner", "AGD"],
        "plot-plan": [QUICK, "--out", f"{tmp}/planners.png"],
        "trajectory": [QUICK, "--planner", "MRTA", "--fleet", "1 aerial_m V1 + 1 ground V2", "--csv", f"{tmp}/t.csv"],
        "mission": [SITE, "--planner", "DARP", "--fleet", "1 aerial_m V1 + 1 ground V2", "--out", f"{tmp}/mission"],
    }


def has_json(command: str) -> bool:
    sub = build_parser()._subparsers._group_actions[0].choices[command.split()[0]]
    return any("--json" in a.option_strings for a in sub._actions)


HEAVY = {"run", "report", "phase", "explore"}  # each writes figures: two modes are enough to run
MODES = ["plain", "-q", "-v", "--json"]


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    """One output folder for the module: a figure drawn from unchanged runs is not redrawn."""
    return tmp_path_factory.mktemp("out")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """An empty cache, filled by a first `simulate` (every later command reads it)."""
    path = tmp_path_factory.mktemp("cache")
    assert main(["simulate", QUICK, "--cache", str(path), "--workers", "2", "-q"]) == 0
    return path


def test_every_subcommand_has_a_row():
    assert {c.split()[0] for c in commands("")} == set(build_parser()._subparsers._group_actions[0].choices)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("command", list(commands("")))
def test_command_in_output_mode(command, mode, cache, out_dir, capsys):
    if mode == "--json" and not has_json(command):
        pytest.skip(f"{command} has no --json")
    if command.split()[0] in HEAVY and mode in ("plain", "-v"):
        pytest.skip("figures are drawn in the -q and --json runs")
    args = commands(str(out_dir))[command]
    argv = [command.split()[0], *args]
    if command.split()[0] not in ("catalog", "robot", "plot-trajectory", "plot-plan", "trajectory", "mission"):
        argv += ["--cache", str(cache)]
    if mode != "plain":
        argv.append(mode)
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 0, err
    if mode == "--json":
        json.loads(out, parse_constant=lambda c: pytest.fail(f"{command}: {c} is not JSON"))
    else:
        assert out.strip()
    if mode == "-q":
        assert err == "", err
