"""A risk level, or a sampling setting, on a study that samples no missions ([uncertainty]
scenarios = 0) is refused alike wherever it is given: a task's ``risk`` and ``[uncertainty]``'s
sampling keys in the study file, ``--risk`` and ``phase --vary risk``. Each is one line naming
where, exit 2 (the nominal front would answer another question than the one asked).
"""
from __future__ import annotations

import pytest

from tests.support.cli_errors import STUDY, assert_one_line_error, edit, run_cli

from milpdesign.model.uncertainty import SAMPLING_KEYS

REASON = "is a fraction of the sampled missions, but the study samples none ([uncertainty] scenarios = 0)"
VALUES = {"seed": "3", "start_jitter_m": "25", "speed_factor": "{ aerial = [0.75, 1.0] }",
          "power_factor": "{ ground = [1.0, 1.3] }", "dropout_per_hour": "{ aerial = 0.2 }",
          "resample_targets": "true", "replan": "true"}


def table(tmp_path, capsys, text: str) -> tuple[int, str]:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return run_cli(["table", path, "--cache", tmp_path / "store"], capsys)


@pytest.mark.parametrize("scenarios", ["", "scenarios = 0\n"], ids=["absent", "zero"])
@pytest.mark.parametrize("key", SAMPLING_KEYS)
def test_sampling_keys_beside_no_scenarios_are_refused(tmp_path, capsys, key, scenarios):
    code, err = table(tmp_path, capsys, STUDY + f"\n[uncertainty]\n{scenarios}{key} = {VALUES[key]}\n")
    assert_one_line_error(code, err, "s.toml", f"key 'uncertainty', field '{key}'",
                          f"scenarios = 0 samples no missions, so {key} has no effect")


def test_sampling_keys_with_scenarios_are_accepted(tmp_path, capsys):
    body = "\n".join(f"{k} = {v}" for k, v in VALUES.items())
    code, err = table(tmp_path, capsys, STUDY + f"\n[uncertainty]\nscenarios = 4\n{body}\n")
    assert code == 2 and "not in the store" in err  # past every check: only the runs are missing


def test_a_task_risk_without_scenarios_is_refused_in_the_study_file(tmp_path, capsys):
    code, err = table(tmp_path, capsys, edit(STUDY, 'name = "cover"', 'name = "cover"\nrisk = 0.9'))
    assert_one_line_error(code, err, "s.toml", "key 'tasks[0]', field 'risk'", f"risk 0.9 {REASON}")


@pytest.mark.parametrize("argv, where", [
    (["solve", "quick", "--risk", "0.9"], "error: --risk: risk 0.9 "),
    (["phase", "quick", "--vary", "risk=0.5:1:3", "--out", "{tmp}/phase"], "error: --vary, field 'risk': risk "),
], ids=["--risk", "--vary risk"])
def test_risk_options_without_scenarios_are_refused_alike(tmp_path, capsys, argv, where):
    code, err = run_cli([a.format(tmp=tmp_path) for a in argv] + ["--cache", tmp_path / "store"], capsys)
    assert_one_line_error(code, err, REASON)
    assert err.startswith(where)
    assert not (tmp_path / "phase").exists()
