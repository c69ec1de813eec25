"""The solvers of the design problem; each returns the exact nondominated Front.

    milp        solvers.epsilon_sweep: the co-design MILP (solvers.milp_model, Pyomo + HiGHS)
                swept by epsilon constraints over local upper bounds; the primary solver
    antichain   solvers.antichain: the monotone co-design graph solved by antichains
    enumerate   solvers.enumeration: every row in closed form (solvers.row_design), then the
                nondominated filter

All three follow one tie rule (equal objective vectors: the row of smallest position) and give
identical fronts, design by design.
"""
from __future__ import annotations

from milpdesign.model.front import Front
from milpdesign.model.objectives import OBJECTIVES

SOLVERS = ("milp", "antichain", "enumerate")


def solve(problem, solver: str = "milp", objectives=OBJECTIVES) -> Front:
    """The front of ``problem`` by the named solver (imported on demand: each is heavy)."""
    if solver == "milp":
        from milpdesign.solvers.epsilon_sweep import solve_milp as fn
    elif solver == "antichain":
        from milpdesign.solvers.antichain import solve_antichain as fn
    elif solver == "enumerate":
        from milpdesign.solvers.enumeration import solve_enumerate as fn
    else:
        raise ValueError(f"unknown solver {solver!r}; expected one of {', '.join(SOLVERS)}")
    return fn(problem, objectives=tuple(objectives))
