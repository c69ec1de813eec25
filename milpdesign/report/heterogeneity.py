"""Report section: the heterogeneity-aware planners against the paper's (Markdown from a
:class:`milpdesign.decisions.heterogeneity.HeterogeneityComparison`; formatting only)."""
from __future__ import annotations

import math

import pandas as pd

from simulation.planners import LATTICE_NODES

from milpdesign.decisions.heterogeneity import SLOWER_TOLERANCE, HeterogeneityComparison, cheapest, fastest, n_types
from milpdesign.model.front import FrontPoint
from milpdesign.report.tables import markdown_table


def _design(point: FrontPoint | None) -> str:
    if point is None:
        return "none"
    return f"{point.fleet_label} ({point.planner}): {point.time_s:,.1f} s, {point.cost_usd:,.0f} USD"


def render_heterogeneity_section(comparison: HeterogeneityComparison, heading_level: int = 2) -> str:
    """The Markdown section: sub-fleet test per planner, fronts with and without the new
    planners (indicators, extreme designs) and the homogeneous-vs-heterogeneous budget table."""
    h = "#" * heading_level
    new, paper = ", ".join(comparison.new_planners), ", ".join(comparison.paper_planners)
    *others, last = comparison.new_planners
    planners = f"{', '.join(others)} and {last}" if others else last
    lines = [f"{h} Heterogeneity-aware planners ({new}) against the paper's ({paper})", ""]

    lines += [f"{h}# Rows slower than a sub-fleet", "",
              f"A (planner, fleet) row is slower than a sub-fleet when some fleet with fewer robots of some "
              f"type (same variants) and the same planner meets the task more than {SLOWER_TOLERANCE:.0%} "
              f"faster. {planners} plan{'s' if len(comparison.new_planners) == 1 else ''} the sub-fleets as their "
              f"own runs would (at the default starts of a fleet of their size; every one of them when the fleet "
              f"has at most {LATTICE_NODES - 1} non-empty sub-fleets, itself included) and deploy the best, "
              f"with the idle robots left at their starts and the active ones launched from the run's own starts "
              f"or (on maps without depots) from the sub-fleet's; what remains comes from choosing the finalists "
              f"by a coarser (4 m) raster score than the design table's.", ""]
    slower = pd.DataFrame([{
        "planner": s["planner"], "slower / rows": f"{s['slower']} / {s['rows']}", "share": f"{s['share']:.1%}",
        "worst case": (f"{s['worst_fleet']}: {s['worst_time_s']:,.0f} s vs {s['worst_subfleet_time_s']:,.0f} s "
                       f"for {s['worst_subfleet']} (x{s['worst_ratio']:.2f})"
                       if math.isfinite(s["worst_ratio"]) and s["worst_ratio"] > 1 + SLOWER_TOLERANCE else "none"),
    } for s in comparison.slower])
    lines += [markdown_table(slower), ""]

    lines += [f"{h}# Fronts with and without the new planners", "",
              "Indicators after joint normalisation; GD+ and IGD+ against the front with all planners "
              "(0: the same front), HV with reference point (1, 1, 1) (larger is better).", ""]
    indicators = pd.DataFrame([{"front": r["front"], "points": r["points"], "HV": f"{r['HV']:.4f}",
                                "GD+": f"{r['GD+']:.4f}", "IGD+": f"{r['IGD+']:.4f}"}
                               for r in comparison.indicators])
    lines += [markdown_table(indicators), ""]
    extremes = pd.DataFrame([{"front": name, "fastest": _design(fastest(front)), "cheapest": _design(cheapest(front)),
                              "new-planner points": sum(p.planner in comparison.new_planners for p in front.points)}
                             for name, front in comparison.fronts.items()])
    lines += [markdown_table(extremes), ""]
    best = fastest(comparison.fronts["all planners"])
    mix = "mixes robot types" if n_types(best) > 1 else "is homogeneous"
    lines += [f"The fastest design with all planners {mix}: {_design(best)}.", ""]

    lines += [f"{h}# Homogeneous or heterogeneous, per cost budget", "",
              "For each budget, the fastest design costing at most that much with one robot type against "
              "the fastest with two or more (all planners, every admissible design).", ""]
    budgets = pd.DataFrame([{"budget (USD)": f"{r['budget_usd']:,.0f}", "best homogeneous": _design(r["homogeneous"]),
                             "best heterogeneous": _design(r["heterogeneous"]), "faster": r["winner"] or "-"}
                            for r in comparison.budgets])
    lines += [markdown_table(budgets), ""]
    return "\n".join(lines)
