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
