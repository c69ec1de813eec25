"""The per-study report: README.md written from the computed fronts, figures and front files.

Every number and design in the text is read from the results; the wording adapts to them.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..catalog import Catalog
from ..front import Front, FrontPoint
from ..objectives import nondominated_mask
from ..indicators import indicator_table
from . import slug
from .examples import REPRESENTATIVE_FLEET, plot_example_trajectory, plot_planner_comparison
from .map_figure import plot_study_map
from .figures import PROJECTIONS, plot_front_projections
from .tables import markdown_table, robot_capabilities_frame

NEAR_FASTEST_SLACK = 0.25  # "near-fastest": the cheapest design within 25 % of the fastest time


def notable_points(front: Front) -> dict[str, FrontPoint]:
    """Cheapest, fastest, the knee of the time-cost trade-off and the cheapest near-fastest design.

    The knee is the point of the 2-D (cost, time) front farthest below the chord from the cheapest
    to the fastest design, both axes normalised to [0, 1] (Das 1999's normal-boundary knee): where
    buying more speed stops paying.
    """
    pts = front.points
    cheapest = min(pts, key=lambda p: (p.cost_usd, p.time_s, p.energy_wh))
    fastest = min(pts, key=lambda p: (p.time_s, p.cost_usd, p.energy_wh))
    ct = np.array([[p.cost_usd, p.time_s] for p in pts])
    lo, span = ct.min(axis=0), np.ptp(ct, axis=0)
    z = (ct - lo) / np.where(span > 0, span, 1.0)
    # Distance below the chord from (0, 1) (cheapest) to (1, 0) (fastest); dominated-in-2-D points excluded.
    gain = np.where(nondominated_mask(ct), 1.0 - z[:, 0] - z[:, 1], -np.inf)
    knee = pts[int(np.argmax(gain))]
    near = min((p for p in pts if p.time_s <= (1 + NEAR_FASTEST_SLACK) * fastest.time_s),
               key=lambda p: (p.cost_usd, p.time_s, p.energy_wh))
    return {"cheapest": cheapest, "fastest": fastest, "knee": knee, "near-fastest": near}


def design_frame(points: dict[str, FrontPoint]) -> pd.DataFrame:
    rows = []
    for role, p in points.items():
        batteries = "; ".join(f"{d.count} x {t} {d.actuation}: {d.battery} {d.capacity_wh:,.0f} Wh"
                              for t, d in p.types.items() if d.count)
        rows.append({"design": role, "planner": p.planner, "fleet": p.fleet_label, "batteries (per robot)": batteries,
                     "time (s)": p.time_s, "cost (USD)": p.cost_usd, "energy (Wh)": p.energy_wh})
    return pd.DataFrame(rows)


def _fleet_key(p: FrontPoint) -> tuple:
    return tuple((t, d.count, d.actuation) for t, d in p.types.items() if d.count)


def _design_key(p: FrontPoint) -> tuple:
    """Planner and fleet: the discrete design (batteries follow from it)."""
    return (p.planner, _fleet_key(p))


def _range(front: Front, key: str, unit: str) -> str:
    vals = [getattr(p, key) for p in front.points]
    return f"{min(vals):,.0f} to {max(vals):,.0f} {unit}"


def _planner_counts(front: Front) -> str:
    counts = pd.Series([p.planner for p in front.points]).value_counts()
    return ", ".join(f"{name} {n}" for name, n in counts.items())


def _dominated_share(a: np.ndarray, b: np.ndarray) -> int:
    """How many points of ``a`` some point of ``b`` dominates (2-D or 3-D, minimised)."""
    if not len(a) or not len(b):
        return 0
    le = np.all(b[None, :, :] <= a[:, None, :], axis=2)
    lt = np.any(b[None, :, :] < a[:, None, :], axis=2)
    return int(np.any(le & lt, axis=1).sum())


def _projected_front(front: Front, keys: tuple[str, str]) -> np.ndarray:
    vals = np.array([[getattr(p, k) for k in keys] for p in front.points], float).reshape(-1, 2)
    return vals[nondominated_mask(vals)] if len(vals) else vals


def _figure_block(figures: list[tuple[str, str]]) -> str:
    return "\n\n".join(f"![{caption}]({name})\n\n*{caption}*" for name, caption in figures)


def _summary_lines(result) -> list[str]:
    pop = result.population
    now = (f"; {pop['simulated_now']} of them simulated by this invocation in {pop['wall_s']:,.0f} s wall"
           if pop["simulated_now"] else "")
    return [f"- Population (simulation): {pop['runs']} runs (planner x fleet x map), {pop['cpu_s']:,.0f} CPU-s "
            f"({pop['cpu_s'] / 60:,.1f} CPU-min) in the results store{now}; {pop['failed']} failed.",
            f"- Query (solvers): {result.query_s:,.1f} s wall for every front of this study (MILP sweep), "
            f"cross-checked against the antichain solver: "
            + ("identical fronts, every point and design." if not any(result.cross_check.values())
               else "DIFFERENCES: " + "; ".join(f"{k}: {v[:3]}" for k, v in result.cross_check.items() if v))]


def write_study_report(result, catalog: Catalog, out_dir: Path) -> Path:
    """Write README.md, figures and front files for one study; return the README path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for old in out_dir.glob("*.png"):
        old.unlink()
    study = result.study
    first_task = study.tasks[0].name
    main = result.fronts[first_task]
    main.write(out_dir, catalog)
    for task, table in result.tables.items():
        table_dir = out_dir if task == first_task else out_dir / slug(task)
        table_dir.mkdir(parents=True, exist_ok=True)
        table.to_csv(table_dir / "design_table.csv", index=False, float_format="%.6f")
    for label, front in {**{t: f for t, f in result.fronts.items() if t != first_task},
                         **result.comparisons}.items():
        front.write(out_dir / slug(label), catalog)
    lines = [f"# {study.title}", "",
             f"Study file: `{Path(study.path).name}`. Maps: " + ", ".join(
                 f"{m.name} ({m.width_m:g} m x {m.height_m:g} m" + (f", {len(m.targets_xy)} hidden targets)"
                                                                   if m.targets_xy else ")")
                 for m in study.maps.values()) + ". Planners: " + ", ".join(study.planners) + ".",
             "", *_summary_lines(result), ""]
    lines += _section_tradeoffs(result, catalog, out_dir)
    if result.comparisons:
        lines += ["", *_section_comparisons(result, catalog, out_dir)]
    if len(study.tasks) > 1:
        lines += ["", *_section_tasks(result, out_dir)]
    lines += ["", "## Planners and executor on this map", ""]
    plan_png = plot_planner_comparison(study, catalog, out_dir / "planners.png", REPRESENTATIVE_FLEET)
    traj_png = plot_example_trajectory(study, catalog, "DARP", out_dir / "trajectory.png", REPRESENTATIVE_FLEET)
    if not study.maps[study.task_maps()[0]].is_rectangle:  # polygon map: area, zones, depots, regions
        map_png = plot_study_map(study, catalog, out_dir / "map.png", REPRESENTATIVE_FLEET)
        lines.append(_figure_block([(map_png.name, "The map: boundary, holes (grey), no-go zones (hatched), "
                                                   "depots (stars) and each planner's regions.")]))
    lines.append(_figure_block([
        (plan_png.name, "Waypoints of the planners for one robot of each type (regions shaded per robot)."),
        (traj_png.name, "The DARP plan executed: Reeds-Shepp paths with a time-optimal speed profile, "
                        "coloured by speed, and the fleet's coverage over time.")]))
    lines += ["", "## Files", "", "- `front.csv`, `front.json`: the co-design front"
              + (f" for {first_task}" if len(study.tasks) > 1 else "")
              + " (one row per nondominated design; the JSON adds per-robot cost and mass breakdowns)."]
    lines.append("- `design_table.csv`: every simulated planner x fleet for that task (mission time, energy per "
                 "robot type, feasibility): the table both solvers read.")
    for label in [t for t in result.fronts if t != first_task]:
        lines.append(f"- `{slug(label)}/front.csv`, `.json`, `design_table.csv`: {label}.")
    for label in result.comparisons:
        lines.append(f"- `{slug(label)}/front.csv`, `.json`: {label}.")
    readme = out_dir / "README.md"
    readme.write_text("\n".join(lines) + "\n")
    return readme


def _section_tradeoffs(result, catalog: Catalog, out_dir: Path) -> list[str]:
    task = result.study.tasks[0].name
    front = result.fronts[task]
    table = result.tables[task]
    notable = notable_points(front)
    png = plot_front_projections({task: front}, out_dir / "front_projections.png", annotate=notable,
                                 title=f"Co-design front, {task}")
    c, f, k, q = (notable[r] for r in ("cheapest", "fastest", "knee", "near-fastest"))
    lines = ["## Design trade-offs", "",
             f"Of {len(table)} planner x fleet combinations, {int(table['feasible'].sum())} reach the task "
             f"({task}); {len(front.points)} designs are Pareto-optimal in (cost, energy, time). They span "
             f"costs {_range(front, 'cost_usd', 'USD')}, energies {_range(front, 'energy_wh', 'Wh')} and mission "
             f"times {_range(front, 'time_s', 's')}. Planners on the front: {_planner_counts(front)}.", "",
             f"The cheapest design ({c.fleet_label}, {c.planner}) costs {c.cost_usd:,.0f} USD and needs "
             f"{c.time_s:,.0f} s; the fastest ({f.fleet_label}, {f.planner}) finishes in {f.time_s:,.0f} s for "
             f"{f.cost_usd:,.0f} USD. The knee of the time-cost trade-off ({k.fleet_label}, {k.planner}) needs "
             f"{k.time_s:,.0f} s ({k.time_s / f.time_s:.1f} x the fastest, {k.time_s / c.time_s:.2f} x the "
             f"cheapest) for {k.cost_usd:,.0f} USD ({100 * k.cost_usd / f.cost_usd:.0f} % of the fastest design's "
             f"cost): beyond it, each second saved costs more. The cheapest design within {100 * NEAR_FASTEST_SLACK:.0f} % of the fastest time "
             f"is {q.fleet_label} ({q.planner}), {q.time_s:,.0f} s for {q.cost_usd:,.0f} USD.", "",
             markdown_table(design_frame(notable)), "",
             *_sensitivity_lines(result), "",
             "What each robot brings at cruise speed (from the catalogs; the executor's turns and stops add to "
             "these ideal figures):", "",
             markdown_table(robot_capabilities_frame(catalog)), "",
             _figure_block([(png.name, "Pairwise projections of the 3-objective front; colour = planner, "
                                       "marker = fleet mix, grey steps = the 2-objective front of each plane.")])]
    return lines


def _sensitivity_lines(result) -> list[str]:
    if not result.sensitivity:
        return []
    rows = []
    for coverage, (feasible, front) in result.sensitivity.items():
        if front is None:
            rows.append({"coverage": f"{coverage:g}", "feasible rows": feasible, "front points": 0})
            continue
        notable = notable_points(front)
        c, f = notable["cheapest"], notable["fastest"]
        rows.append({"coverage": f"{coverage:g}", "feasible rows": feasible, "front points": len(front.points),
                     "cheapest (USD / s)": f"{c.cost_usd:,.0f} / {c.time_s:,.0f}",
                     "fastest (s / USD)": f"{f.time_s:,.0f} / {f.cost_usd:,.0f}"})
    return ["How the front moves with the coverage threshold (the same simulations, re-queried from the store; "
            "fronts by the antichain solver):", "", markdown_table(pd.DataFrame(rows).fillna("-"))]


def _section_comparisons(result, catalog: Catalog, out_dir: Path) -> list[str]:
    """Co-design against constrained designs (sequential baselines, homogeneous fleets)."""
    task = result.study.tasks[0].name
    fronts = {"co-design": result.fronts[task], **result.comparisons}
    png = plot_front_projections(fronts, out_dir / "front_comparison.png", colour_by_planner=False,
                                 title="Co-design front against constrained design spaces")
    values = {k: f.values() for k, f in fronts.items() if f.points}
    study = result.study
    restricted = [c.name for c in study.comparisons if study.is_restriction(c, catalog)]
    widened = [c.name for c in study.comparisons if c.name not in restricted]
    lines = ["## Co-design against constrained design spaces", ""]
    if restricted:
        lines.append(f"{', '.join(restricted)} admit{'s' if len(restricted) == 1 else ''} only designs of the co-design "
                     f"space ({task}), so {'its front is' if len(restricted) == 1 else 'their fronts are'} dominated "
                     f"by or equal to the co-design front ({len(fronts['co-design'].points)} points) by construction.")
    if widened:
        lines.append(f"{', '.join(widened)} also admit{'s' if len(widened) == 1 else ''} fleets outside the co-design "
                     "space (more robots of one type than the co-design limit), so it can dominate co-design points.")
    lines.append("")
    co_keys = {_design_key(p) for p in fronts["co-design"].points}
    for name, front in result.comparisons.items():
        shared = sum(_design_key(p) in co_keys for p in front.points)
        dominated = _dominated_share(values.get(name, np.empty((0, 3))), values["co-design"])
        lines.append(f"- {name}: {len(front.points)} points; {shared} are also co-design optimal and "
                     f"{dominated} are strictly dominated by co-design designs. Times "
                     f"{_range(front, 'time_s', 's')}, costs {_range(front, 'cost_usd', 'USD')}."
                     if front.points else f"- {name}: no feasible design.")
    lines += ["", "In each plane (2-objective fronts of the projected points):", ""]
    labels = {"cost_usd": "cost", "time_s": "time", "energy_wh": "energy"}
    for plane in PROJECTIONS:
        co = _projected_front(fronts["co-design"], plane)
        parts = []
        for name, front in result.comparisons.items():
            other = _projected_front(front, plane)
            parts.append(f"{name}: {_dominated_share(other, co)} of {len(other)} points dominated by co-design, "
                         f"{_dominated_share(co, other)} of co-design's {len(co)} dominated by it")
        lines.append(f"- {labels[plane[1]]} vs {labels[plane[0]]}: " + "; ".join(parts) + ".")
    caps = robot_capabilities_frame(catalog)
    for c in study.comparisons:
        if c.constraints.allowed_types is None:
            continue
        inside = caps["robot"].str.split().str[0].isin(c.constraints.allowed_types)

        def span(col, mask):
            return f"{caps.loc[mask, col].min():.1f}-{caps.loc[mask, col].max():.1f}"
        lines += ["", f"Why ({c.name}): at cruise, {' and '.join(c.constraints.allowed_types)} robots sweep a hectare "
                  f"for {span('Wh per ha', inside)} Wh against {span('Wh per ha', ~inside)} Wh for the others, but "
                  f"pay {span('USD per m²/s', inside)} USD of modules per m²/s of sweep rate against "
                  f"{span('USD per m²/s', ~inside)} USD: the energy-time plane favours the former, the time-cost "
                  "plane the latter (catalog figures, table above)."]
    rows = indicator_table(values, "co-design")
    lines += ["", "Indicators after normalising all fronts jointly to [0, 1] per objective (HV reference (1, 1, 1), "
              "higher is better; GD+ and IGD+ against the co-design front, lower is better):", "",
              markdown_table(pd.DataFrame(rows), float_format="{:.4f}"), "",
              _figure_block([(png.name, "The fronts in the three projections.")])]
    return lines


def _section_tasks(result, out_dir: Path) -> list[str]:
    tasks = [t.name for t in result.study.tasks]
    fronts = {t: result.fronts[t] for t in tasks}
    planes = (("cost_usd", "time_s"), ("time_s", "energy_wh"))
    png = plot_front_projections(fronts, out_dir / "task_fronts.png", colour_by_planner=False,
                                 projections=planes, title="Fronts under each task")
    lines = ["## Task uncertainty", ""]
    for m in result.study.maps.values():
        if m.targets_xy:
            ys = sorted(y for _, y in m.targets_xy)
            lines += [f"Map {m.name} hides {len(ys)} targets (seeded, unknown to the planners) at "
                      + ", ".join(f"({x:.0f}, {y:.0f})" for x, y in m.targets_xy) + f" m; robots start on its bottom "
                      f"edge (y = 0), so the targets are {', '.join(f'{y:.0f}' for y in ys)} m from the start line: "
                      "the nearest ones are found early by any fleet that sweeps from there.", ""]
    for t in tasks:
        lines.append(f"- {t}: {len(fronts[t].points)} Pareto-optimal designs, times {_range(fronts[t], 'time_s', 's')}, "
                     f"costs {_range(fronts[t], 'cost_usd', 'USD')}.")
    t1, t2, last = tasks[0], tasks[1], tasks[-1]
    if len(tasks) > 2:
        seen = {_design_key(p) for t in tasks[:-1] for p in fronts[t].points}
        only_last = [p for p in fronts[last].points if _design_key(p) not in seen]
        lines += ["", f"{len(only_last)} designs are Pareto-optimal only under {last} (under no other task): "
                  "designs that pay off only when one fleet must serve every deployment.", ""]
        if only_last:
            lines += [markdown_table(design_frame({f"only under the last task {i + 1}": p
                                                   for i, p in enumerate(only_last[:8])})), ""]
    best = {}
    for t in (t1, t2):
        table = result.tables[t]
        ok = table[table["feasible"]]
        fleet_cols = [c for c in table.columns if c.startswith(("n_", "actuation_"))]
        best[t] = {tuple(r[fleet_cols]): r["planner"] for _, r in ok.sort_values("time_s").groupby(fleet_cols).head(1).iterrows()}
    common = set(best[t1]) & set(best[t2])
    switched = [f for f in common if best[t1][f] != best[t2][f]]
    lines += [f"Of {len(common)} fleets that can perform both tasks, {len(switched)} have a different fastest planner "
              f"under {t1} than under {t2}."]
    on_fronts = {}
    for t in (t1, t2):
        for p in fronts[t].points:
            on_fronts.setdefault(_fleet_key(p), {})[t] = p.planner
    front_switch = [(k, v) for k, v in on_fronts.items() if len(v) == 2 and v[t1] != v[t2]]
    lines.append(f"On the fronts themselves, {len(front_switch)} fleets appear under both tasks with different planners"
                 + (": " + "; ".join(f"{' + '.join(f'{n} {t} {a}' for t, n, a in k)} ({v[t1]} -> {v[t2]})"
                                     for k, v in front_switch[:6]) if front_switch else "") + ".")
    lines += ["", _figure_block([(png.name, "The three task fronts: time vs cost and energy vs time.")])]
    return lines
