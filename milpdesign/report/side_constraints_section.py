"""Report section: the side constraints a front was computed under and what each costs (Markdown
and one figure from a :class:`milpdesign.decisions.side_costs.SideCosts`; formatting only)."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from milpdesign.decisions.side_costs import ConstrainedFront, SideCosts
from milpdesign.model.side_constraints import COUPLED
from milpdesign.report.figures import plot_front_projections
from milpdesign.report.tables import markdown_table

FIGURE = "side_constraints_fronts.png"


def _pick(point, base) -> tuple[str, str]:
    """'cost USD / time s' of a picked design and its difference to the unconstrained pick."""
    if point is None:
        return "none", ""
    text = f"{point.cost_usd:,.0f} USD, {point.time_s:,.1f} s ({point.planner} {point.fleet_label})"
    if base is None:
        return text, ""
    return text, f"{point.cost_usd - base.cost_usd:+,.0f} USD, {point.time_s - base.time_s:+,.1f} s"


def _row(c: ConstrainedFront, base: ConstrainedFront) -> dict:
    knee, knee_delta = _pick(c.knee, base.knee)
    fastest, fastest_delta = _pick(c.fastest, base.fastest)
    return {"constraints": c.label, "designs": len(c.front.points) if c.front else 0,
            "knee": knee, "knee vs none": knee_delta, "fastest": fastest, "fastest vs none": fastest_delta,
            "model": c.model, "solve s": f"{c.solve_s:.2f}"}


def render_side_constraints_section(costs: SideCosts, out_dir: Path, heading_level: int = 2) -> list[str]:
    """The section's Markdown lines; draws the constrained and unconstrained fronts into ``out_dir``."""
    h = "#" * heading_level
    together, base = costs.together, costs.unconstrained
    lines = [f"{h} Side constraints", "",
             "The co-design front above was computed under the study's `[constraints]`:", ""]
    for c in costs.alone:
        name = c.label.split(" = ")[0]
        path = ("coupled: the structured model (Pyomo) carries it" if name in COUPLED
                else "row-separable: folded into the rows of the fast model")
        lines.append(f"- `{c.label}` ({path})")
    lines += ["", "What each constraint costs, alone and together, against the same design table without "
              "them (knee of time against cost, and the fastest design; differences to the unconstrained "
              "front's picks):", ""]
    frame = pd.DataFrame([_row(c, base) for c in (base, *costs.alone, together)])
    lines += [markdown_table(frame), ""]
    for c in (*costs.alone, together):
        if c.front is None:
            lines.append(f"- `{c.label}`: no design: {c.reason}")
    if together.front is not None and base.front is not None:
        plot_front_projections({"without side constraints": base.front, "with them": together.front},
                               out_dir / FIGURE, colour_by_planner=False,
                               title="co-design front with and without the side constraints")
        same = {(p.planner, p.fleet_label, p.objectives()) for p in base.front.points}
        kept = sum((p.planner, p.fleet_label, p.objectives()) in same for p in together.front.points)
        lines += [f"With all of them the front has {len(together.front.points)} designs against "
                  f"{len(base.front.points)} without; {kept} of them are unconstrained front points unchanged, "
                  f"the other {len(together.front.points) - kept} are designs the constraints made optimal "
                  "(another battery, fleet or planner).", "",
                  f"![front with and without the side constraints]({FIGURE})"]
    return lines
