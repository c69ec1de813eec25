"""The front explorer: one offline HTML page to look at, hover over and filter a study's fronts.

``milpdesign.api.explore`` solves a study's fronts from the results store (no simulation) and
writes the page with :func:`write_study_page`; ``write_explorer(explorer_data(...), out)`` writes
one from fronts already at hand (what the reports do). The page shows the 3-objective front as a
3-D scatter and its three pairwise projections with the 2-D fronts as steps (colour = planner,
marker = fleet mix, the same markers in every view and in the 3-D view's legend), a hover
card per design (planner, fleet, per-robot battery, cost and mass with its margin under m_max),
budget sliders and planner / robot-type toggles that highlight the designs meeting them and list
them in a sortable table (CSV export), the study's comparisons and other tasks as switchable
layers, and the knee, cheapest, fastest and lowest-energy designs marked (``Front`` picks).

Safety and offline use. Every value reaches the page as JSON inside a ``<script
type="application/json">`` element with ``<``, ``>``, ``&`` (and U+2028/9) escaped as ``\\u003c``
etc., so no data string can close the element; the page's script builds the DOM with
``textContent`` only and HTML-escapes every string it hands to plotly (which renders a few tags in
hover text). A Content-Security-Policy forbids any network load. plotly.js is inlined (the
default: one self-contained file of about 5 MB) or, with ``plotly_js=PATH``, written once to PATH
and referenced relatively, so several pages share one copy (``milpdesign report`` for four studies).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from milpdesign.model.catalog import Catalog
from milpdesign.model.fleet import type_order
from milpdesign.model.front import Front, FrontPoint, point_json
from milpdesign.model.objectives import OBJECTIVES, UNITS, nondominated_mask
from milpdesign.report.palette import PAPER_MIXES, mix_markers, planner_colours

if TYPE_CHECKING:
    from milpdesign.decisions.study_fronts import ExplorerFronts

TEMPLATE = Path(__file__).resolve().parent / "assets" / "explore.html"
PROJECTIONS = (("cost_usd", "time_s"), ("cost_usd", "energy_wh"), ("time_s", "energy_wh"))
# The legend lists the paper's fleet mixes in their order, then mixes with a catalog's other types by name.
MIX_ORDER = tuple(" + ".join(m) for m in PAPER_MIXES)
_JSON_ESCAPES = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028", "\u2029": "\\u2029"}


def script_json(value) -> str:
    """``json.dumps`` safe inside a ``<script>`` element (no ``</script>``, ``<!--`` or ``&``)."""
    text = json.dumps(value, allow_nan=False, separators=(",", ":"))
    return "".join(_JSON_ESCAPES.get(c, c) for c in text)


def _mix(point: FrontPoint) -> list[str]:
    return sorted((t for t, d in point.types.items() if d.count > 0), key=type_order)


def _point_record(point: FrontPoint, catalog: Catalog, index: int, roles: list[str]) -> dict:
    """One design for the page: objectives, labels and per-robot battery, cost, mass and margin."""
    full = point_json(point, catalog)  # per-robot cost and mass from the resource model, as front.json
    robots = [{"type": t, "count": r["count"], "actuation": r["actuation"], "battery": r["battery"],
               "capacity_wh": r["capacity_wh"], "cost_usd": r["cost_usd"], "mass_kg": r["mass_kg"],
               "m_max_kg": r["m_max_kg"], "margin_kg": r["m_max_kg"] - r["mass_kg"]}
              for t, r in full["robots"].items()]
    return {"index": index, "planner": point.planner, "fleet": point.fleet_label, "types": _mix(point),
            "mix": " + ".join(_mix(point)), "cost_usd": point.cost_usd, "energy_wh": point.energy_wh,
            "time_s": point.time_s, "robots": robots, "roles": roles,
            "margin_kg": min((r["margin_kg"] for r in robots), default=0.0)}


def _steps(front: Front) -> list[list[list[float]]]:
    """Per projection, the 2-D nondominated points of the front sorted by x (drawn as steps)."""
    out = []
    for xk, yk in PROJECTIONS:
        values = np.array([[getattr(p, xk), getattr(p, yk)] for p in front.points], float).reshape(-1, 2)
        kept = values[nondominated_mask(values)] if len(values) else values
        out.append(kept[np.lexsort((kept[:, 1], kept[:, 0]))].tolist())
    return out


def marked_designs(front: Front) -> dict[str, FrontPoint]:
    """The designs the page marks: knee (time vs cost), cheapest, fastest, lowest energy."""
    if not front.points:
        return {}
    ext = front.extremes()
    return {"knee": front.knee(), "cheapest": ext["cost_usd"], "fastest": ext["time_s"],
            "lowest energy": ext["energy_wh"]}


def explorer_data(title: str, subtitle: str, front: Front, catalog: Catalog, layers: dict[str, Front] | None = None,
                  *, footer: str = "", csv_name: str = "designs.csv") -> dict:
    """Everything the page shows, as plain JSON-able data (strings are escaped by the page)."""
    marked = marked_designs(front)
    roles = {id(p): [r for r, q in marked.items() if q is p] for p in front.points}
    points = [_point_record(p, catalog, i, roles[id(p)]) for i, p in enumerate(front.points)]
    index = {id(p): i for i, p in enumerate(front.points)}
    knee = marked.get("knee")
    picks = [{"role": role, "index": index[id(p)],
              "note": "normal-boundary knee of time vs cost: beyond it each second saved costs more"
              if p is knee and role == "knee" else ""} for role, p in marked.items()]
    layer_data = [{"name": name, "points": [_point_record(p, catalog, i, []) for i, p in enumerate(f.points)],
                   "steps": _steps(f)} for name, f in (layers or {}).items()]
    records = points + [r for layer in layer_data for r in layer["points"]]
    mixes = {r["mix"] for r in records}
    markers = mix_markers((tuple(r["types"]) for r in records), scatter3d=True)  # the 2-D and 3-D views share them
    return {"title": title, "subtitle": subtitle, "footer": footer, "csv_name": csv_name,
            "objectives": list(OBJECTIVES), "units": dict(UNITS), "robot_types": list(catalog.robot_types),
            "mix_order": list(MIX_ORDER) + sorted(mixes - set(MIX_ORDER)),
            "planner_colours": planner_colours(sorted({r["planner"] for r in records})),
            "mix_markers": {" + ".join(m): {"plotly": k.plotly, "glyph": k.glyph}
                            for m, k in markers.items()},
            "projections": [list(p) for p in PROJECTIONS],
            "points": points, "steps": _steps(front), "picks": picks, "layers": layer_data}


def _plotly_js() -> str:
    from plotly.offline import get_plotlyjs
    return get_plotlyjs()


def write_explorer(data: dict, out: Path | str, *, plotly_js: Path | str | None = None) -> Path:
    """Write the page for ``data`` (from :func:`explorer_data`) to ``out`` and return its path.

    ``plotly_js`` None inlines plotly.js; a path writes it there once (if absent) and the page loads
    it by a relative URL.
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if plotly_js is None:
        # "</script" cannot occur in plotly's bundle as shipped; guard so a future bundle fails loudly
        source = _plotly_js()
        if "</script" in source.lower():
            raise ValueError("plotly.js contains '</script'; cannot inline it")
        script, script_src = f"<script>{source}</script>", ""
    else:
        plotly_js = Path(plotly_js)
        if not plotly_js.exists():
            plotly_js.parent.mkdir(parents=True, exist_ok=True)
            plotly_js.write_text(_plotly_js(), encoding="utf-8")
        rel = Path(os.path.relpath(plotly_js.resolve(), out.parent.resolve())).as_posix()
        script = f'<script src="{_attribute(rel)}"></script>'
        script_src = "'self' file:"
    head, rest = TEMPLATE.read_text(encoding="utf-8").split("__SCRIPT_SRC__")
    before, middle = rest.split("__PLOTLY__")
    middle, after = middle.split("__DATA__")
    out.write_text(head + script_src + before + script + middle + script_json(data) + after, encoding="utf-8")
    return out


def _attribute(text: str) -> str:
    import html
    return html.escape(text, quote=True)


def write_study_page(study, catalog: Catalog, fronts: ExplorerFronts, out: Path | str, *,
                     plotly_js: Path | str | None = None) -> Path:
    """The explorer page of fronts solved by :func:`milpdesign.decisions.study_fronts.explorer_fronts`."""
    return _write_study_page(study, catalog, fronts.task, fronts.front, fronts.layers, out, plotly_js, "MILP")


def write_study_explorer(result, catalog: Catalog, out: Path | str, *, plotly_js: Path | str | None = None) -> Path:
    """The explorer page from a ``StudyResult`` (its MILP fronts, no re-solve): main front
    the first task's, layers its comparisons and other tasks. What ``milpdesign report`` writes."""
    study = result.study
    first = study.tasks[0].name
    layers = {**result.comparisons, **{f"task: {t}": f for t, f in result.fronts.items() if t != first}}
    return _write_study_page(study, catalog, first, result.fronts[first], layers, out, plotly_js, "MILP")


def _write_study_page(study, catalog: Catalog, task_name: str, front: Front, layers: dict, out, plotly_js,
                      solver: str) -> Path:
    maps = ", ".join(f"{m.name} ({m.width_m:g} m x {m.height_m:g} m)" for m in study.maps.values())
    subtitle = (f"{task_name} \u00b7 {len(front.points)} Pareto-optimal designs in (cost, energy, time) "
                f"\u00b7 maps {maps} \u00b7 planners {', '.join(study.planners)}")
    footer = (f"Study {study.name}. Fronts solved from the design tables in the results store ({solver}; the "
              "reports cross-check the MILP against the antichain solver). Batteries sized by the resource model "
              "(least-cost technology holding the required energy under m_max).")
    data = explorer_data(study.title, subtitle, front, catalog, layers, footer=footer,
                         csv_name=f"{study.name}_designs.csv")
    return write_explorer(data, out, plotly_js=plotly_js)
