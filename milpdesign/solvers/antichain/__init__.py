"""Antichain (monotone co-design) solver: a small MCDP library and the paper's co-design graph.

    from milpdesign.solvers.antichain import solve_antichain
    front = solve_antichain(problem, objectives=("cost_usd", "energy_wh", "time_s"))

Modules: posets (orders), antichains (Pareto-min), dp (design problems and compositions),
codesign (the fleet co-design graph and solve_antichain).
"""
from milpdesign.solvers.antichain.codesign import BatteryDP, build_graph, solve_antichain

__all__ = ["BatteryDP", "build_graph", "solve_antichain"]
