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

from milpdesign.model.front import Front
from milpdesign.model.objectives import OBJECTIVES

SOLVERS = ("milp", "pyomo", "antichain", "enumerate")


def solve(problem, solver: str = "milp", objectives=OBJECTIVES) -> Front:
    """The front of ``problem`` by the named solver (imported on demand: each is heavy).

    ``pyomo`` takes an optional Pyomo solver name after a colon (``pyomo:cbc``; default appsi_highs).
    """
    name, _, backend = solver.partition(":")
    if name == "milp":
        from milpdesign.solvers.epsilon_sweep import solve_milp as fn
    elif name == "pyomo":
        from milpdesign.solvers.epsilon_sweep import solve_structured

        return solve_structured(problem, tuple(objectives), backend or "appsi_highs")
    elif name == "antichain":
        from milpdesign.solvers.antichain import solve_antichain as fn
    elif name == "enumerate":
        from milpdesign.solvers.enumeration import solve_enumerate as fn
    else:
        raise ValueError(f"unknown solver {solver!r}; expected one of {', '.join(SOLVERS)}")
    return fn(problem, objectives=tuple(objectives))


def cross_check_solver(problem, solver: str) -> str:
    """The independent solver that cross-checks ``solver`` on ``problem``: the antichain solver where
    its monotonicity assumptions hold (no per-battery or coupled side constraint), else the enumeration."""
    side = problem.constraints.side
    antichain_ok = not (side.limits_batteries or side.coupled)
    if solver.partition(":")[0] == "antichain" or not antichain_ok:
        return "enumerate" if not antichain_ok else "milp"
    return "antichain"
