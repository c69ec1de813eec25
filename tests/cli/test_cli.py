"""The command line on inputs that need no simulation: catalogs, robots, bad arguments."""
from __future__ import annotations

import json

import pytest

from milpdesign.cli import main


def test_catalog_prints_the_three_tables(capsys):
    assert main(["catalog"]) == 0
    out = capsys.readouterr().out
    for title in ("Battery modules", "Actuation modules", "Sensing modules"):
        assert title in out
    assert "NiCad" in out and "aerial_l" in out


def test_robot_json_and_infeasible(capsys):
    assert main(["robot", "aerial_m", "V1", "--energy-wh", "300", "--json"]) == 0
    robot = json.loads(capsys.readouterr().out)
    assert robot["battery"] == "NiMH" and robot["capacity_wh"] == 300.0
    assert robot["cost_usd"] == pytest.approx(600 + 300 / 3.41) and robot["mass_kg"] == pytest.approx(4.4)
    assert main(["robot", "aerial_m", "V1", "--energy-wh", "3000"]) == 1
    assert "exceeds m_max = 5 kg" in capsys.readouterr().err


def test_own_catalog_folder_errors_are_one_line(tmp_path, capsys):
    (tmp_path / "battery.csv").write_text("technology,rho_wh_per_kg,alpha_wh_per_usd\nLiPo,250,x\n")
    assert main(["catalog", "--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {tmp_path / 'battery.csv'}, row 2, field 'alpha_wh_per_usd': not a number: 'x'"


@pytest.mark.parametrize("argv, message", [
    (["robot", "ground", "V1", "--energy-wh", "-5"], "must be a finite number >= 0"),
    (["solve", "cs1", "--objectives", "cost_usd,foo"], "need 2 or 3 distinct names"),
    (["robot", "ground", "V9", "--energy-wh", "5"], "no actuation module ground V9"),
    (["simulate", "nope.toml"], "study file not found"),
    (["plot-plan", "--fleet", "2 ground"], "bad fleet '2 ground': each part is 'COUNT TYPE VARIANT'"),
    (["plot-plan", "--fleet", "1 ground V9"], "has no actuation module ground V9"),
    (["solve", "cs1", "--cache", "/nonexistent/store", "-q", "-v"], "not allowed with argument -q/--quiet"),
])
def test_bad_arguments_exit_2(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        code = main(argv)
        raise SystemExit(code)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


# --- the console script's fast exit ------------------------------------------------------------

def _console(*argv: str, before: str = "pass"):
    """``milpdesign ARGV`` through the console entry point (``cli.console``) in a fresh interpreter."""
    import subprocess
    import sys

    code = (f"import sys; {before}; sys.argv = ['milpdesign', *{list(argv)!r}]; "
            "from milpdesign.cli import console; console()")
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def test_console_output_and_exit_codes_are_main_s(capsys):
    assert main(["catalog"]) == 0
    expected = capsys.readouterr().out
    proc = _console("catalog", before="import atexit; atexit.register(lambda: print('exit handler ran'))")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0 and out == expected + "exit handler ran\n" and err == ""
    proc = _console("robot", "aerial_m", "V1", "--energy-wh", "3000")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1 and "exceeds m_max = 5 kg" in err and "Traceback" not in err


def test_console_reader_leaving_early_ends_quietly():
    proc = _console("catalog", "--help", before="sys.stdout = open(sys.stdout.fileno(), 'w', buffering=1 << 20)")
    proc.stdout.close()  # the reader left before the (buffered) output was flushed
    proc.wait(timeout=60)
    err = proc.stderr.read()
    assert proc.returncode == 141 and "Traceback" not in err and "BrokenPipe" not in err


# --- --help and the first mistakes -------------------------------------------------------------

def _subcommands() -> dict:
    from milpdesign.cli.main import build_parser
    return build_parser()._subparsers._group_actions[0].choices


@pytest.mark.parametrize("command", list(_subcommands()))
def test_help_exits_0_and_shows_every_default(command, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--help"])
    assert exit_info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps help lines
    assert text.startswith(f"usage: milpdesign {command}")
    defaults = [a for a in _subcommands()[command]._actions
                if a.default is not None and a.default is not False and a.default != "==SUPPRESS=="]
    for action in defaults:
        assert f"(default: {action.default})" in text, (action.dest, text)
    assert "(default: None)" not in text and "(default: False)" not in text


def test_help_shows_the_reports_folder_and_the_altitude_defaults(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    for argv, shown in ((["run", "--help"], "reports folder (default: reports)"),
                        (["mission", "--help"], "flight altitude above home (aerial) (default: 40.0)")):
        with pytest.raises(SystemExit):
            main(argv)
        assert shown in " ".join(capsys.readouterr().out.split())


def test_top_level_help_lists_every_subcommand(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert all(command in out for command in _subcommands())


def test_misspelt_study_gets_a_suggestion_and_no_internal_path(capsys):
    from milpdesign.model.bundled import STUDY_DIR
    assert main(["run", "quik"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: quik: study file not found; did you mean quick? (give a path or one of: cs1, ")
    assert str(STUDY_DIR) not in err and err.count("\n") == 1
    assert main(["table", "harbor"]) == 2
    assert "did you mean harbour or harbour-hetero?" in capsys.readouterr().err
    assert main(["solve", "zzzz"]) == 2  # nothing close: no guess, only the list
    err = capsys.readouterr().err
    assert "did you mean" not in err and "one of: cs1, " in err


def test_unknown_fleet_module_lists_the_valid_ones(tmp_path, capsys):
    from milpdesign.model.catalog import DEFAULT_CATALOG_DIR
    assert main(["plot-plan", "--fleet", "1 aerial_m v1", "--out", str(tmp_path / "p.png")]) == 2
    err = capsys.readouterr().err
    assert err == ("error: --fleet: '1 aerial_m v1': the catalog has no actuation module aerial_m v1 (did you mean "
                   "aerial_m V1?); valid: aerial_m V1, aerial_m V2, aerial_l V1, aerial_l V2, ground V1, ground V2\n")
    assert str(DEFAULT_CATALOG_DIR) not in err and not (tmp_path / "p.png").exists()


def test_importing_the_command_line_loads_neither_the_api_nor_numpy():
    """Building the parser may need the API; importing the package (the console script's first step) must not."""
    import subprocess
    import sys

    code = ("import sys, milpdesign.cli; "
            "print(sorted(m for m in ('milpdesign.api', 'numpy', 'pandas') if m in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "[]\n"
