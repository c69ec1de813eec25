"""Hand-made design tables: partial rows completed with the columns of the paper's robot types."""
from __future__ import annotations

import pandas as pd

from milpdesign.model.catalog import PAPER_ROBOT_TYPES
from milpdesign.model.problem import design_table_columns


def make_table(*rows: dict) -> pd.DataFrame:
    """A design table from partial rows (defaults: AGD, feasible, 100 s, no robots)."""
    base = {"planner": "AGD", "feasible": True, "time_s": 100.0, "reason": ""}
    for t in PAPER_ROBOT_TYPES:
        base |= {f"n_{t}": 0, f"actuation_{t}": "", f"energy_wh_{t}": 0.0}
    return pd.DataFrame([{**base, **r} for r in rows], columns=design_table_columns())


def aerial_m(n: int, energy_wh: float, variant: str = "V1", **row) -> dict:
    """A partial row of n aerial_m robots of one variant, each with energy_wh."""
    return {"n_aerial_m": n, "actuation_aerial_m": variant, "energy_wh_aerial_m": energy_wh, **row}
