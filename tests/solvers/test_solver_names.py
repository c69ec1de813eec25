"""``pyomo:NAME`` names a solver Pyomo's SolverFactory registers, never a path or an unknown name
(which SolverFactory would run as an executable); a registered solver that is missing or fails on
the structured model is one line, and no third-party traceback reaches the user."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from simulation.errors import SetupError
from simulation.optional import MissingBackendError
from simulation.store import ResultStore
from simulation.tabulation import tabulate
from tests.support.store_fakes import fake_run
from tests.support.synthetic import synthetic_design_table

from milpdesign.cli import main
from milpdesign.model.catalog import load_catalog
from milpdesign.model.problem import Constraints, DesignProblem
from milpdesign.model.side_constraints import SideConstraints
from milpdesign.model.study import load_study
from milpdesign.solvers import pyomo_solver_name, solve
from milpdesign.tables.study_runs import study_runs

CATALOG = load_catalog()
MINI = str(Path(__file__).resolve().parents[1] / "data" / "mini.toml")
# one battery technology: a coupled side constraint, so the structured model's solver is called
COUPLED = DesignProblem(synthetic_design_table(CATALOG, seed=3, max_per_type=2), CATALOG,
                        Constraints(side=SideConstraints(same_battery_technology=True)))
REFUSED = ["/bin/sh", "../../bin/sh", "bin\\sh", "nosuchsolver", "_mock_cbc", "", "sh"]


@pytest.fixture
def no_subprocess(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError(f"a program was run: {args[1:2]}")
    monkeypatch.setattr(subprocess.Popen, "__init__", refuse)


@pytest.mark.parametrize("name", REFUSED)
def test_paths_and_unknown_names_are_refused_before_anything_runs(name, no_subprocess):
    refusal = re.escape(f"solver {name!r} is not installed for Pyomo: not a solver")
    with pytest.raises(MissingBackendError, match=refusal):
        solve(COUPLED, f"pyomo:{name}")


def test_registered_names_pass_the_check():
    assert [pyomo_solver_name(n) for n in ("appsi_highs", "highs", "cbc", "glpk")] == ["appsi_highs", "highs", "cbc",
                                                                                       "glpk"]


def test_a_registered_solver_that_is_not_installed_is_named():
    pytest.importorskip("pyomo")
    import pyomo.environ as pyo

    if pyo.SolverFactory("glpk").available(exception_flag=False):
        pytest.skip("glpk is installed here")
    with pytest.raises(MissingBackendError, match="solver 'glpk' is not installed for Pyomo"):
        solve(COUPLED, "pyomo:glpk")


@pytest.mark.parametrize("name", ["gdpopt", "scipy.fsolve"])
def test_a_registered_solver_that_fails_on_the_model_is_one_line(name):
    with pytest.raises(SetupError) as error:
        solve(COUPLED, f"pyomo:{name}")
    message = str(error.value)
    assert message.startswith(f"--solver pyomo:{name}: the Pyomo solver failed") and "\n" not in message


def test_the_default_pyomo_solver_named_explicitly_solves():
    assert solve(COUPLED, "pyomo:appsi_highs").points == solve(COUPLED, "pyomo").points


@pytest.fixture(scope="module")
def mini_store(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("mini")
    with ResultStore.open(folder) as store:
        tabulate([s for *_, s in study_runs(load_study(MINI), CATALOG)], store, workers=1, progress=False,
                 run_fn=fake_run)
    return folder


@pytest.mark.parametrize("name", ["/bin/sh", "nosuchsolver"])
def test_the_cli_prints_one_line_and_no_traceback(name, mini_store, capfd):
    code = main(["-q", "solve", MINI, "--task", "1", "--solver", f"pyomo:{name}", "--cache", str(mini_store)])
    err = capfd.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and "Traceback" not in err and "Error" not in err.replace("error: ", ""), err
    assert len(lines) == 1 and lines[0].startswith(f"error: solver '{name}' is not installed for Pyomo"), err
