"""The solvers of the design problem; each returns the exact nondominated Front.

    milp        solvers.epsilon_sweep: the epsilon-constraint sweep over local upper bounds on
                whichever model is exact for the constraints: the row model (solvers.milp_model,
                highspy; batteries in closed form, row-separable side constraints folded into
                the rows) or, under a coupled side constraint (one battery technology, fleet
                mass), the structured model; the primary solver
    pyomo       the same sweep on the structured model always (solvers.pyomo_model: Pyomo, module
                variables, solved by HiGHS through appsi or any solver Pyomo knows)
    antichain   solvers.antichain: the monotone co-design graph solved by antichains; with side
                constraints only where its monotonicity assumptions hold (count limits and total
                battery energy; not per-battery limits or coupled constraints), as a cross-check
    enumerate   solvers.enumeration: every row in closed form (solvers.row_design; under
                coupled constraints every battery assignment of every row), then the
                nondominated filter

All follow one tie rule (equal objective vectors: the row of smallest position) and give
identical fronts, design by design.
"""
from __future__ import annotations

from simulation.errors import SetupError
from simulation.optional import MissingBackendError

from milpdesign.model.errors import NoDesignError
from milpdesign.model.front import Front
from milpdesign.model.objectives import OBJECTIVES

SOLVERS = ("milp", "pyomo", "antichain", "enumerate")


def solve(problem, solver: str = "milp", objectives=OBJECTIVES) -> Front:
    """The front of ``problem`` by the named solver (imported on demand: each is heavy).

    ``pyomo`` takes an optional Pyomo solver name after a colon (``pyomo:cbc``; default appsi_highs),
    checked by :func:`pyomo_solver_name` first; that solver's own failure is a one-line SetupError.
    """
    name, colon, backend = solver.partition(":")
    if name == "milp":
        from milpdesign.solvers.epsilon_sweep import solve_milp as fn
    elif name == "pyomo":
        from milpdesign.solvers.epsilon_sweep import solve_structured

        if not colon:
            return solve_structured(problem, tuple(objectives))
        backend = pyomo_solver_name(backend)
        try:
            return solve_structured(problem, tuple(objectives), backend)
        except (MissingBackendError, NoDesignError):
            raise
        except Exception as exc:
            raise SetupError(f"--solver pyomo:{backend}: the Pyomo solver failed on the structured model "
                             f"({type(exc).__name__}: {' '.join(str(exc).split())[:300]}); use a MILP solver such "
                             "as appsi_highs, cbc or glpk") from None
    elif name == "antichain":
        from milpdesign.solvers.antichain import solve_antichain as fn
    elif name == "enumerate":
        from milpdesign.solvers.enumeration import solve_enumerate as fn
    else:
        raise ValueError(f"unknown solver {solver!r}; expected one of {', '.join(SOLVERS)}")
    return fn(problem, objectives=tuple(objectives))


def pyomo_solver_name(name: str) -> str:
    """``name`` when Pyomo's SolverFactory registers a solver of that name (``pyomo help --solvers``
    lists them; the underscored ones are Pyomo's internals). Anything else, a path included, is a
    MissingBackendError: SolverFactory would run an unregistered name as an executable (ASL)."""
    if name and not name.startswith("_") and "/" not in name and "\\" not in name:
        import pyomo.environ as pyo  # registers the solver plugins

        if name in pyo.SolverFactory:
            return name
    raise MissingBackendError(f"solver {name!r} is not installed for Pyomo: not a solver name Pyomo knows "
                              "(a name from `pyomo help --solvers`, e.g. cbc or glpk, never a path)")


def cross_check_solver(problem, solver: str) -> str:
    """The independent solver that cross-checks ``solver`` on ``problem``: the antichain solver where
    its monotonicity assumptions hold (no per-battery or coupled side constraint), else the enumeration."""
    side = problem.constraints.side
    antichain_ok = not (side.limits_batteries or side.coupled)
    if solver.partition(":")[0] == "antichain" or not antichain_ok:
        return "enumerate" if not antichain_ok else "milp"
    return "antichain"
