"""``milpdesign catalog``: the battery, actuation and sensing catalogs as tables."""
from __future__ import annotations

from milpdesign.cli import common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "catalog", "print the battery, actuation and sensing catalogs")
    common.add_data(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import catalog_tables
    print(catalog_tables(common.load_catalog(args)))
    return 0
