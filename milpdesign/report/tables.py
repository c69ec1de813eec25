"""Readable text tables (catalogs, fronts) for the terminal and for Markdown reports."""
from __future__ import annotations

from dataclasses import asdict

import pandas as pd

from milpdesign.model.catalog import Catalog
from milpdesign.model.text import md


def catalog_frames(catalog: Catalog) -> dict[str, pd.DataFrame]:
    return {"Battery modules": pd.DataFrame([asdict(b) for b in catalog.batteries]),
            "Actuation modules": pd.DataFrame([asdict(a) for a in catalog.actuation]),
            "Sensing modules": pd.DataFrame([asdict(s) for s in catalog.sensing])}


def catalog_tables(catalog: Catalog) -> str:
    """The three catalogs as aligned text tables, headed by their source folder."""
    parts = [f"Catalog: {catalog.source}"]
    for title, frame in catalog_frames(catalog).items():
        parts.append(f"\n{title}\n{frame.to_string(index=False)}")
    return "\n".join(parts)


def markdown_table(frame: pd.DataFrame, float_format: str = "{:,.1f}") -> str:
    """A GitHub-flavoured Markdown table (no extra dependency)."""
    def cell(v):
        return float_format.format(v) if isinstance(v, float) else md(v)
    header = "| " + " | ".join(map(md, frame.columns)) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    body = ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *body])


def robot_capabilities_frame(catalog: Catalog) -> pd.DataFrame:
    """What each (type, variant) brings at cruise: the numbers behind most trade-offs on a front.

    Sweep rate 2 r_s v_max, cruise power P_idle + P_req + c_vel v_max^2, energy per hectare swept,
    module cost per unit sweep rate, and the largest battery the mass limit allows (best rho).
    """
    from milpdesign.model.resources import battery_mass_budget_kg

    best_rho = max(b.rho_wh_per_kg for b in catalog.batteries)
    rows = []
    for a in catalog.actuation:
        s = catalog.sensing_module(a.robot_type)
        sweep_m2ps = 2 * s.sensing_radius_m * a.v_max_mps
        power_w = a.p_idle_w + s.p_req_w + a.c_vel_ws2_per_m2 * a.v_max_mps ** 2
        rows.append({"robot": f"{a.robot_type} {a.variant}", "sweep (m²/s)": sweep_m2ps, "cruise power (W)": power_w,
                     "Wh per ha": power_w / sweep_m2ps * 1e4 / 3600,
                     "modules (USD)": a.cost_usd + s.cost_usd,
                     "USD per m²/s": (a.cost_usd + s.cost_usd) / sweep_m2ps,
                     "max battery (Wh)": battery_mass_budget_kg(catalog, a.robot_type, a.variant) * best_rho})
    return pd.DataFrame(rows)
