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
