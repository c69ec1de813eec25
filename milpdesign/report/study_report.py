"""The per-study report: README.md written from the computed fronts, figures and front files.

Every number, list and design in the text comes from ``decisions.analysis``; this module only formats
those values (wording, singular/plural, tables, figure captions). The tests' ``text_checks``
(tests/support/text_checks.py) states the invariants the text must satisfy.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import pandas as pd

from simulation.planners import COVERAGE_MARGINS

from milpdesign.decisions import analysis as an
from milpdesign.decisions.indicators import indicator_table
from milpdesign.model.catalog import Catalog
from milpdesign.model.front import FrontPoint
from milpdesign.model.outputs import atomic_folder
from milpdesign.model.text import csv_safe_frame, md, md_code, unique_slugs
from milpdesign.report.detection_figure import plot_detections
from milpdesign.report.dual_figure import plot_reachable
from milpdesign.report.examples import PLANNERS_PNG, TRAJECTORY_PNG, plot_example_trajectory, plot_planner_comparison
from milpdesign.report.explore import write_study_explorer
from milpdesign.report.figures import PROJECTIONS, plot_front_projections
from milpdesign.report.heterogeneity import render_heterogeneity_section
from milpdesign.report.mission_files import report_mission_lines
from milpdesign.report.robust import render_fault_section, render_robust_section, risk_caption
from milpdesign.report.side_constraints_section import render_side_constraints_section
from milpdesign.report.tables import markdown_table

SOLVER_NAMES = {"milp": "MILP sweep", "pyomo": "structured model (Pyomo)", "antichain": "antichain solver",
                "enumerate": "exact enumeration"}
LIST_LIMIT = 10  # designs or fleets listed after a count; longer lists say "the first 10 of N"
PLANE_NAMES = {"cost_usd": "cost", "time_s": "time", "energy_wh": "energy"}
EXPLORER = "explore.html"
# A screenshot of the explorer page, committed beside the report (taking it needs a browser, and a
# WebGL rendering is not bit-reproducible), so the PNG cleanup keeps it and the README shows it.
SCREENSHOT = "explore_screenshot.png"
PLOTLY_JS = "plotly.min.js"  # written once in the reports folder, shared by every study's page


# --- wording -----------------------------------------------------------------------------------

def count(n: int, noun: str, plural: str | None = None) -> str:
    """'1 design', '2 designs', '0 designs'."""
    return f"{n:,} {noun if n == 1 else (plural or noun + 's')}"


def verb(n: int, singular: str, plural: str) -> str:
    return singular if n == 1 else plural


def names(items) -> str:
    """'a', 'a and b', 'a, b and c'."""
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def capitalised(text: str) -> str:
    """The first letter in upper case, unless the first word is an identifier (aerial_m) or has capitals."""
    first = text.split(" ", 1)[0]
    if not text or "_" in first or not first.islower():
        return text
    return text[0].upper() + text[1:]


def listed(n_total: int, noun: str) -> str:
    """How a list after a count is introduced: 'the first 8 of 9 designs' when the list is cut."""
    return f"the first {LIST_LIMIT} of {count(n_total, noun)}" if n_total > LIST_LIMIT else ""


def _span(s: an.Span, unit: str) -> str:
    return f"{s.low:,.0f} to {s.high:,.0f} {unit}"


def _figure_block(figures: list[tuple[str, str]]) -> str:
    return "\n\n".join(f"![{caption}]({name})\n\n*{caption}*" for name, caption in figures)


def design_frame(points, roles=None) -> pd.DataFrame:
    """One row per design; ``roles`` (same length) adds a first column naming each one."""
    rows = []
    for i, p in enumerate(points):
        batteries = "; ".join(f"{d.count} x {t} {d.actuation}: {d.battery} {d.capacity_wh:,.0f} Wh"
                              for t, d in p.types.items() if d.count)
        row = {"design": roles[i]} if roles is not None else {}
        row.update({"planner": p.planner, "fleet": p.fleet_label, "batteries (per robot)": batteries,
                    "time (s)": p.time_s, "cost (USD)": p.cost_usd, "energy (Wh)": p.energy_wh})
        rows.append(row)
    return pd.DataFrame(rows)


# --- the README --------------------------------------------------------------------------------

def _summary_lines(result, extras) -> list[str]:
    pop = extras.population
    now = (f"; {pop.simulated_now} of them simulated by this invocation in {pop.wall_s:,.0f} s wall"
           if pop.simulated_now else "")
    return [f"- Population (simulation): {count(pop.runs, 'run')} (planner x fleet x map), {pop.cpu_s:,.0f} "
            f"CPU-s ({pop.cpu_s / 60:,.1f} CPU-min) in the results store{now}; {pop.failed} failed.",
            f"- Query (solvers): {result.query_s:,.2f} s wall for every front of this study (MILP sweep), "
            f"cross-checked against the "
            + " and ".join(sorted({SOLVER_NAMES[s] for s in result.cross_checked_by.values()} or {"antichain solver"}))
            + ": "
            + ("identical fronts, every point and design." if not any(result.cross_check.values())
               else "DIFFERENCES: " + "; ".join(f"{k}: {v[:3]}" for k, v in result.cross_check.items() if v))]


def report_folders(result) -> dict[str, str]:
    """Sub-folder of the report per task after the first and per comparison: distinct slugs of
    their names (a collision gets ``_2``, ...; the README's Files section says which is which)."""
    first_task = result.study.tasks[0].name
    return unique_slugs([*(t for t in result.fronts if t != first_task), *result.comparisons])


def write_study_report(result, extras, runs, catalog: Catalog, out_dir: Path) -> Path:
    """Write README.md, figures, front files and the explorer page (``explore.html``, loading
    ``plotly.min.js`` from ``out_dir``'s parent) for one study from its fronts (a
    ``StudyResult``), the report's extras (``ReportExtras``) and the simulations its figures draw
    (``decisions.examples.ReportRuns``); return the README path.

    The folder is written atomically: into a temporary sibling (a copy of the old folder, so figures
    drawn from unchanged inputs are kept), which then replaces ``out_dir`` by rename; an
    interrupted report leaves the previous one whole."""
    out_dir = Path(out_dir)
    with atomic_folder(out_dir) as scratch:
        _write_study_report(result, extras, runs, catalog, scratch)
    return out_dir / "README.md"


def _write_study_report(result, extras, runs, catalog: Catalog, out_dir: Path) -> Path:
    study = result.study
    first_task = study.tasks[0].name
    folders = report_folders(result)
    main = result.fronts[first_task]
    main.write(out_dir, catalog)
    for task, table in result.tables.items():
        table_dir = out_dir if task == first_task else out_dir / folders[task]
        table_dir.mkdir(parents=True, exist_ok=True)
        csv_safe_frame(table).to_csv(table_dir / "design_table.csv", index=False, float_format="%.6f")
    for label, front in {**{t: f for t, f in result.fronts.items() if t != first_task},
                         **result.comparisons}.items():
        front.write(out_dir / folders[label], catalog)
    summary = an.tradeoff_summary(main, result.tables[first_task], study, catalog)
    lines = [f"# {md(study.title)}", "",
             f"Study file: {md_code(Path(study.path).name)}. Maps: " + ", ".join(
                 f"{md(m.name)} ({m.width_m:g} m x {m.height_m:g} m" + (f", {len(m.targets_xy)} hidden targets)"
                                                                   if m.targets_xy else ")")
                 for m in study.maps.values()) + ". Planners: " + ", ".join(study.planners) + ".",
             "", *_summary_lines(result, extras), "", *_explorer_lines(result, catalog, out_dir), ""]
    lines += _section_tradeoffs(result, extras, summary, catalog, out_dir)
    if extras.reachable is not None:
        lines += ["", *_section_reachable(result, extras.reachable, out_dir)]
    if extras.side_costs is not None:
        lines += ["", *render_side_constraints_section(extras.side_costs, out_dir)]
    if result.comparisons:
        lines += ["", *_section_comparisons(result, catalog, out_dir)]
    if extras.heterogeneity is not None:
        lines += ["", *render_heterogeneity_section(extras.heterogeneity).rstrip("\n").splitlines()]
    if extras.robust is not None:
        lines += ["", *render_robust_section(study, extras.robust, out_dir)]
    if extras.faults is not None:
        lines += ["", *render_fault_section(extras.faults)]
    if len(study.tasks) > 1:
        lines += ["", *_section_tasks(result, out_dir)]
    if detection_task(study) is not None:
        lines += ["", *_section_detections(result, runs, out_dir)]
    lines += ["", *_section_example(result, runs, out_dir)]
    if runs.mission is not None:  # an area in longitude/latitude: fly the knee
        lines += ["", *report_mission_lines(runs.mission, main.knee(), out_dir, "the knee of the time-cost trade-off")]
    lines += ["", "## Files", "", "- `front.csv`, `front.json`: the co-design front"
              + (f" for {md(first_task)}" if len(study.tasks) > 1 else "")
              + " (one row per nondominated design; the JSON adds per-robot cost and mass breakdowns)."]
    outside = summary.table_rows - summary.space_rows
    lines.append("- `design_table.csv`: every simulated planner x fleet of the study for "
                 + ("that task" if len(study.tasks) > 1 else "the task")
                 + f", {count(summary.table_rows, 'row')} (mission time, energy per robot type, feasibility). "
                 + (f"The co-design front reads the {summary.space_rows:,} inside the co-design limits; the other "
                    f"{count(outside, 'row')} {verb(outside, 'lies', 'lie')} outside them, and each comparison reads "
                    "the rows within its own limits." if outside else
                    "The co-design front reads all of them" + (", each comparison the rows within its own limits."
                                                               if result.comparisons else ".")))
    for label in [t for t in result.fronts if t != first_task]:
        lines.append(f"- `{folders[label]}/front.csv`, `.json`, `design_table.csv`: {md(label)}.")
    for label in result.comparisons:
        lines.append(f"- `{folders[label]}/front.csv`, `.json`: {md(label)}.")
    readme = out_dir / "README.md"
    text = "\n".join(lines) + "\n"
    readme.write_text(text)
    # figures are kept when drawn from the same inputs (figures.drawn_from); drop those this report no longer shows
    shown = set(re.findall(r"\]\(([^)/]+\.png)\)", text))
    for old in out_dir.glob("*.png"):
        if old.name not in shown:
            old.unlink()
    return readme


def _explorer_lines(result, catalog: Catalog, out_dir: Path) -> list[str]:
    """Write the explorer page; the README lines linking it (and its screenshot, when committed)."""
    write_study_explorer(result, catalog, out_dir / EXPLORER, plotly_js=out_dir.parent / PLOTLY_JS)
    lines = [f"Interactive explorer: [{EXPLORER}]({EXPLORER}) (the front in 3-D and in its three projections, a "
             "hover card per design, budget sliders and planner / robot-type toggles with a sortable table, the "
             f"comparisons and other tasks as layers; offline, it loads `../{PLOTLY_JS}`)."]
    if (out_dir / SCREENSHOT).exists():
        lines += ["", _figure_block([(SCREENSHOT, "The explorer page (a screenshot committed with the report, "
                                                  "not regenerated with it).")])]
    return lines


def _section_tradeoffs(result, extras, s: an.TradeoffSummary, catalog: Catalog, out_dir: Path) -> list[str]:
    task = result.study.tasks[0].name
    notable = s.picks.as_dict()
    title = ", ".join(filter(None, [f"Co-design front, {task}", risk_caption(result, task)]))
    png = plot_front_projections({task: result.fronts[task]}, out_dir / "front_projections.png", annotate=notable,
                                 title=title)
    c, f, k, q = s.picks.cheapest, s.picks.fastest, s.picks.knee, s.picks.near_fastest
    lines = ["## Design trade-offs", "",
             f"Of {count(s.space_rows, 'planner x fleet combination')} in the co-design space, {s.feasible_rows:,} "
             f"{verb(s.feasible_rows, 'reaches', 'reach')} the task ({md(task)}); {count(s.points, 'design')} "
             f"{verb(s.points, 'is', 'are')} Pareto-optimal in (cost, energy, time). "
             + (f"They span costs {_span(s.cost_usd, 'USD')}, energies {_span(s.energy_wh, 'Wh')} and mission "
                f"times {_span(s.time_s, 's')}. " if s.points > 1 else "")
             + "Planners on the front: " + ", ".join(f"{name} {n}" for name, n in s.planners) + ".", ""]
    if c is f:
        lines.append(f"One design ({c.fleet_label}, {c.planner}) is both the cheapest and the fastest: "
                     f"{c.cost_usd:,.0f} USD, {c.time_s:,.0f} s.")
    else:
        lines.append(
            f"The cheapest design ({c.fleet_label}, {c.planner}) costs {c.cost_usd:,.0f} USD and needs "
            f"{c.time_s:,.0f} s; the fastest ({f.fleet_label}, {f.planner}) finishes in {f.time_s:,.0f} s for "
            f"{f.cost_usd:,.0f} USD. The knee of the time-cost trade-off ({k.fleet_label}, {k.planner}) needs "
            f"{k.time_s:,.0f} s ({k.time_s / f.time_s:.1f} x the fastest, {k.time_s / c.time_s:.2f} x the "
            f"cheapest) for {k.cost_usd:,.0f} USD ({100 * k.cost_usd / f.cost_usd:.0f} % of the fastest design's "
            f"cost): beyond it, each second saved costs more. The cheapest design within "
            f"{100 * an.NEAR_FASTEST_SLACK:.0f} % of the fastest time is {q.fleet_label} ({q.planner}), "
            f"{q.time_s:,.0f} s for {q.cost_usd:,.0f} USD.")
    lines += ["", markdown_table(design_frame(list(notable.values()), list(notable))), ""]
    if extras.sensitivity:
        lines += [*_sensitivity_lines(result, extras), ""]
    lines += ["What each robot brings at cruise speed (from the catalogs; the executor's turns and stops add to "
              "these ideal figures):", "",
              markdown_table(an.robot_capabilities_frame(catalog)), "",
              _figure_block([(png.name, "Pairwise projections of the 3-objective front; colour = planner, "
                                        "marker = fleet mix, grey steps = the 2-objective front of each plane.")])]
    return lines


def _sensitivity_lines(result, extras) -> list[str]:
    if not extras.sensitivity:
        return []
    rows = []
    for coverage, q in extras.sensitivity.items():
        if q.front is None or not q.front.points:
            rows.append({"coverage": f"{coverage:g}", "feasible rows": q.feasible_rows, "front points": 0})
            continue
        p = an.picks(q.front)
        rows.append({"coverage": f"{coverage:g}", "feasible rows": q.feasible_rows, "front points": len(q.front.points),
                     "cheapest (USD / s)": f"{p.cheapest.cost_usd:,.0f} / {p.cheapest.time_s:,.0f}",
                     "fastest (s / USD)": f"{p.fastest.time_s:,.0f} / {p.fastest.cost_usd:,.0f}"})
    solvers = sorted({q.front.solver for q in extras.sensitivity.values() if q.front is not None and q.front.solver})
    by = f"; fronts by the {' and '.join(SOLVER_NAMES.get(s, s) for s in solvers)}" if solvers else ""
    return ["How the front moves with the coverage threshold (the same simulations, re-queried from the store"
            f"{by}):", "", markdown_table(pd.DataFrame(rows).fillna("-")),
            *(line for sentence in _coverage_stop_sentences(result, extras) for line in ("", sentence))]


def _coverage_stop_sentences(result, extras) -> list[str]:
    """Per planner that stops at a coverage target (MRTA) below a re-queried threshold: the limit and
    how many of its rows still meet the threshold (runs that overshot their stop)."""
    maps = {r.map for r in result.study.tasks[0].requirements if r.coverage is not None}
    out = []
    for planner, stops in extras.coverage_stops.items():
        for map_name in sorted(maps & set(stops)):
            stop = stops[map_name]
            above = [(c, q) for c, q in extras.sensitivity.items() if c > stop + 1e-9 and planner in q.rows_by_planner]
            if not any(q.feasible_by_planner[planner] < q.rows_by_planner[planner] for _, q in above):
                continue  # the stop costs this planner no row: nothing to explain
            counts = "; ".join(f"at {c:g}, {q.feasible_by_planner[planner]:,} of "
                               f"{count(q.rows_by_planner[planner], 'row')}"
                               for c, q in above)
            out.append(f"{planner} runs are planned to stop at {stop:.0%} coverage on map {md(map_name)} (the study's "
                       f"largest required coverage there plus {COVERAGE_MARGINS[planner]:g}), so at a re-queried "
                       "threshold above "
                       f"that, {planner}'s rows meet it only where their runs overshot the stop; the other planners "
                       f"plan to cover the whole map. {planner} rows feasible above the stop: {counts}.")
    return out


def _section_reachable(result, reach, out_dir: Path) -> list[str]:
    """The dual query (fix the budgets, maximise coverage) as a figure and the least cost per time budget."""
    png = plot_reachable(reach, out_dir / "coverage_vs_budget.png")
    parts, never = [], []
    for time_s, (costs, values) in reach.curves.items():
        least = reach.least_cost_usd(time_s, reach.required)
        if least is not None:
            parts.append(f"{least:,.0f} USD within {time_s:,.0f} s")
        elif len(costs):
            never.append(f"within {time_s:,.0f} s no design reaches it (at most {values[-1]:.1%}, from "
                         f"{costs[-1]:,.0f} USD)")
        else:
            never.append(f"within {time_s:,.0f} s no design meets the catalog's limits")
    times = names([f"{t:,.0f} s" for t in reach.curves])
    lines = ["## Most coverage within a budget", "",
             f"The paper's other query fixes the resources and maximises the functionality: the best coverage of "
             f"{verb(len(reach.maps), 'map', 'maps')} {names(list(reach.maps))} any admissible design reaches "
             f"within a cost budget and a mission time of {times} (read from the stored coverage curves, batteries "
             "sized for the energy used up to then)."]
    if parts:
        lines[-1] += (f" On these curves the task's {reach.required:.0%} becomes reachable from {names(parts)}"
                      + ("; " + "; ".join(never) if never else "") + ".")
    else:
        lines[-1] += f" For the task's {reach.required:.0%}: " + "; ".join(never) + "."
    front = result.fronts[reach.task]
    primal = [(t, front.cheapest(max_time_s=t)) for t in reach.curves]
    primal = [f"{p.cost_usd:,.0f} USD within {t:,.0f} s" for t, p in primal if p is not None]
    if primal:
        lines[-1] += (f" The cheapest front designs within the same times, which stop at {reach.required:.0%}, cost "
                      f"{names(primal)}: the dual query flies each design to the most coverage it reaches within the "
                      "time budget, with the battery that takes.")
    study = result.study.name
    lines += ["", f"`milpdesign query {study} --maximize coverage --max-cost-usd C --max-time-s T` answers one "
              "pair of budgets with its design.", "",
              _figure_block([(png.name, "Best coverage reachable against the cost budget, one step curve per time "
                                        "budget; dashed: the task's required coverage.")])]
    return lines


def detection_task(study):
    """(task, requirement) asking for detections on the study's first map with targets, or None."""
    maps = [m.name for m in study.maps.values() if m.targets_xy]
    for task in study.tasks:
        for r in task.requirements:
            if maps and r.map == maps[0] and r.detect_k is not None:
                return task, r
    return None


def _section_detections(result, runs, out_dir: Path) -> list[str]:
    """One design of the first detection task's front flown on its map: when each target is detected."""
    task, req = detection_task(result.study)
    front = result.fronts[task.name]
    design = front.knee()
    if design is None or runs.detections is None:
        return [f"## Detections on map {req.map}", "", f"No design meets {task.name}, so no detection is shown."]
    map_name = req.map
    png = plot_detections(runs.detections, runs.simulated, design.planner, design.fleet, out_dir)
    times_s = runs.detections.times_s
    found_s = sorted(t for t in times_s if math.isfinite(t))
    n, k = len(found_s), req.detect_k
    items = "; ".join(f"T{j + 1} " + (f"at {t:,.0f} s" if math.isfinite(t) else "never")
                      for j, t in enumerate(times_s))
    lines = [f"## Detections on map {map_name}", "",
             f"The figure flies {design.fleet_label} with {design.planner} ({design.cost_usd:,.0f} USD), the knee of "
             f"the front of {md(task.name)}. It detects {n} of {count(len(times_s), 'target')} with confidence "
             f"{req.detect_delta:g} during its run. Detection times, target by target: {items}."]
    if n >= k:
        kth = found_s[k - 1]
        agree = abs(kth - design.time_s) <= result.study.simulation.dt_s
        lines[-1] += (f" The task asks for {k}; the {_ordinal(k)} detection, at {kth:,.0f} s, is "
                      + ("the design's mission time on the front." if agree else
                         f"not the design's mission time on the front ({design.time_s:,.0f} s)."))
    lines += ["", _figure_block([(png.name, f"{design.planner} plan for {design.fleet_label} on {md(map_name)}: "
                                            "trajectories, targets with their detection times, and each target's "
                                            f"detection confidence over time against delta {req.detect_delta:g}.")])]
    return lines


def _ordinal(n: int) -> str:
    return f"{n}{'th' if 10 <= n % 100 <= 20 else {1: 'st', 2: 'nd', 3: 'rd'}.get(n % 10, 'th')}"


def _section_comparisons(result, catalog: Catalog, out_dir: Path) -> list[str]:
    """Co-design against constrained designs (sequential baselines, homogeneous fleets)."""
    study = result.study
    task = study.tasks[0].name
    co = result.fronts[task]
    fronts = {"co-design": co, **result.comparisons}
    png = plot_front_projections(fronts, out_dir / "front_comparison.png", colour_by_planner=False,
                                 title=", ".join(filter(None, ["Co-design front against constrained design spaces",
                                                               risk_caption(result, task)])))
    summaries = [an.comparison_summary(study, catalog, c, result.comparisons[c.name], co) for c in study.comparisons]
    restricted = [md(s.name) for s in summaries if s.restriction]
    widened = [s for s in summaries if not s.restriction]
    lines = ["## Co-design against constrained design spaces", ""]
    if restricted:
        one = len(restricted) == 1
        lines.append(f"{'The comparison' if one else 'The comparisons'} {names(restricted)} "
                     f"{verb(len(restricted), 'admits', 'admit')} only designs of the co-design space ({md(task)}), so "
                     f"{'its front is' if one else 'their fronts are'} dominated by or equal to the co-design front "
                     f"({count(len(co.points), 'point')}) by construction.")
    for s in widened:
        extra = [count(s.fleets_outside, "fleet")] if s.fleets_outside else []
        extra += [f"the {verb(len(s.planners_outside), 'planner', 'planners')} {names(s.planners_outside)}"] \
            if s.planners_outside else []
        lines.append(f"The comparison {md(s.name)} also admits {names(extra)} outside the co-design space, so its "
                     "front can dominate co-design points.")
    lines.append("")
    for s in summaries:
        if not s.points:
            lines.append(f"- {md(capitalised(s.name))}: no feasible design.")
            continue
        lines.append(f"- {md(capitalised(s.name))}: {count(s.points, 'point')}; {s.shared:,} "
                     f"{verb(s.shared, 'is', 'are')} also co-design optimal and {s.dominated:,} "
                     f"{verb(s.dominated, 'is', 'are')} strictly dominated by co-design designs. "
                     + (f"Times {_span(s.time_s, 's')}, costs {_span(s.cost_usd, 'USD')}." if s.points > 1 else
                        f"Time {s.time_s.low:,.0f} s, cost {s.cost_usd.low:,.0f} USD."))
    rows = [{"plane": f"{PLANE_NAMES[pc.plane[1]]} vs {PLANE_NAMES[pc.plane[0]]}", "front": pc.name,
             "its 2-D points": pc.points, "dominated by co-design": pc.dominated,
             "co-design 2-D points": pc.co_points, "co-design points it dominates": pc.co_dominated}
            for pc in an.plane_counts(co, result.comparisons, PROJECTIONS)]
    lines += ["", "In each plane, the 2-objective fronts of the projected points against each other:", "",
              markdown_table(pd.DataFrame(rows))]
    for c in study.comparisons:
        why = an.type_contrast(c, catalog)
        if why is not None:
            lines += ["", _contrast_sentence(why)]
    values = {k: f.values() for k, f in fronts.items() if f.points}
    lines += ["", "Indicators after normalising all fronts jointly to [0, 1] per objective (HV reference (1, 1, 1), "
              "higher is better; GD+ and IGD+ against the co-design front, lower is better):", "",
              markdown_table(pd.DataFrame(indicator_table(values, "co-design")), float_format="{:.4f}"), "",
              _figure_block([(png.name, "The fronts in the three projections.")])]
    return lines


def _contrast_sentence(w: an.TypeContrast) -> str:
    def rng(s: an.Span) -> str:
        return f"{s.low:.1f}-{s.high:.1f}" if f"{s.low:.1f}" != f"{s.high:.1f}" else f"{s.low:.1f}"
    kept, excluded = names(w.kept), names(w.excluded)
    text = (f"Why {w.name} trades differently: at cruise, its {kept} robots sweep a hectare for "
            f"{rng(w.wh_per_ha_kept)} Wh against {rng(w.wh_per_ha_excluded)} Wh for the excluded {excluded}, and pay "
            f"{rng(w.usd_per_sweep_kept)} USD of modules per m²/s of sweep rate against "
            f"{rng(w.usd_per_sweep_excluded)} USD (catalog figures, table above)")
    side = {"kept": f"the {kept} robots", "excluded": f"the excluded {excluded}"}
    verdicts = []
    if w.cheaper_energy:
        verdicts.append(f"less energy per hectare favours {side[w.cheaper_energy]} on the energy axis")
    if w.cheaper_sweep:
        verdicts.append(f"less module cost per unit sweep rate favours {side[w.cheaper_sweep]} in the time-cost plane")
    return text + (": " + ", ".join(verdicts) + "." if verdicts else "; the ranges overlap, so neither figure alone "
                   "explains the difference.")


def _section_tasks(result, out_dir: Path) -> list[str]:
    study = result.study
    tasks = [t.name for t in study.tasks]
    fronts = {t: result.fronts[t] for t in tasks}
    planes = (("cost_usd", "time_s"), ("time_s", "energy_wh"))
    png = plot_front_projections(fronts, out_dir / "task_fronts.png", colour_by_planner=False,
                                 projections=planes, title="Fronts under each task")
    lines = ["## Task uncertainty", ""]
    for m in study.maps.values():
        if m.targets_xy:
            ys = sorted(y for _, y in m.targets_xy)
            lines += [f"Map {md(m.name)} hides {count(len(ys), 'target')} (seeded, unknown to the planners) at "
                      + ", ".join(f"({x:.0f}, {y:.0f})" for x, y in m.targets_xy) + " m. Robots start on its bottom "
                      f"edge (y = 0), so the targets are {', '.join(f'{y:.0f}' for y in ys)} m from the start line: "
                      "the nearest ones are found early by any fleet that sweeps from there.", ""]
    for t in tasks:
        f = fronts[t]
        lines.append(f"- {md(capitalised(t))}: {count(len(f.points), 'Pareto-optimal design')}"
                     + (f", times {_span(an.span(f.points, 'time_s'), 's')}, costs "
                        f"{_span(an.span(f.points, 'cost_usd'), 'USD')}." if f.points else "."))
    t1, t2, last = tasks[0], tasks[1], tasks[-1]
    if len(tasks) > 2:
        only = an.only_under_last(fronts)
        n = len(only)
        why = (" Those designs pay off only when one fleet must serve every deployment."
               if an.combines_other_tasks(study.tasks) else "")
        if n:
            cut = listed(n, "design")
            lines += ["", f"{count(n, 'design')} {verb(n, 'is', 'are')} Pareto-optimal only under {md(last)} (under no "
                      f"other task).{why} " + (f"By cost, {cut}:" if cut else
                                               "It is:" if n == 1 else "They are, by cost:"), "",
                      markdown_table(design_frame(only[:LIST_LIMIT]))]
        else:
            lines += ["", f"No design is Pareto-optimal only under {md(last)}: every design on its front is also on "
                      "another task's front."]
    common, switched = an.fastest_planner_switches(result.tables[t1], result.tables[t2])
    lines += ["", f"Of {count(common, 'fleet')} that can perform both {md(t1)} and {md(t2)}, {switched:,} "
              f"{verb(switched, 'has', 'have')} a different fastest planner under each."]
    moves = an.front_planner_switches(fronts[t1], fronts[t2])
    items = "; ".join(f"{m.fleet.label} ({', '.join(m.first)} -> {', '.join(m.second)})"
                      for m in moves[:LIST_LIMIT])
    n = len(moves)
    if n:
        cut = listed(n, "fleet")
        lines.append(f"On the fronts themselves, {count(n, 'fleet')} {verb(n, 'appears', 'appear')} under both tasks "
                     f"with different planners" + (f" ({cut})" if cut else "") + f": {items}.")
    else:
        lines.append("On the fronts themselves, no fleet appears under both tasks with different planners.")
    lines += ["", _figure_block([(png.name, f"The fronts of the {len(tasks)} tasks: time vs cost and energy "
                                            "vs time.")])]
    return lines


def _section_example(result, runs, out_dir: Path) -> list[str]:
    """The planner and trajectory figures for one design of the main front."""
    study = result.study
    design: FrontPoint = an.example_design(result.fronts[study.tasks[0].name])
    fleet = design.fleet
    world = study.maps[an.example_map(study)]
    plan_png = plot_planner_comparison(runs.example, runs.plans, out_dir / PLANNERS_PNG)
    traj_png = plot_example_trajectory(runs.example, runs.plans, out_dir / TRAJECTORY_PNG)
    kinds, target = len(fleet.groups), an.example_coverage_target(study)
    lines = [f"## Planners and executor on map {world.name}", ""]
    return [
        *lines,
        f"The example is {fleet.label} with {design.planner}: of the co-design front's designs mixing the "
        f"most robot types ({kinds}), the one with the fewest robots.", "",
        _figure_block([
            (plan_png.name, f"Waypoints of every planner for {fleet.label} on the map (regions shaded per robot"
                            + ("" if world.is_rectangle else "; holes grey, no-go zones hatched, depots as stars")
                            + ("; axes in longitude/latitude" if world.origin is not None else "") + ")."),
            (traj_png.name, f"The {design.planner} plan executed: Reeds-Shepp paths with a time-optimal speed "
                            "profile, coloured by speed, and the fleet's coverage over time"
                            + (f" (dashed: the task's {target:.0%} threshold)." if target is not None else "."))])]
