"""A fleet: how many robots of each type, in which actuation variant. One value, one label format.

``Fleet`` is the one encoding of a fleet in the package: studies enumerate it, design tables and
fronts convert to it (``Fleet.from_row``, ``FrontPoint.fleet``), reports and the CLI print
``label`` and read it back with ``Fleet.parse``.

>>> fleet = Fleet.parse("2 ground V2 + 1 aerial_m V1")
>>> fleet.label                                   # canonical: robot types in type_order
'1 aerial_m V1 + 2 ground V2'
>>> fleet.key, fleet.size
((('aerial_m', 'V1', 1), ('ground', 'V2', 2)), 3)
>>> fleet.robots()
[('aerial_m', 'V1'), ('ground', 'V2'), ('ground', 'V2')]
>>> Fleet.parse("2 ground")
Traceback (most recent call last):
...
ValueError: bad fleet '2 ground': each part is 'COUNT TYPE VARIANT', e.g. '1 aerial_m V1 + 2 ground V2'
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from milpdesign.model.catalog import PAPER_ROBOT_TYPES

if TYPE_CHECKING:
    import pandas as pd

_EXAMPLE = "'1 aerial_m V1 + 2 ground V2'"


def type_order(robot_type: str) -> tuple[int, str]:
    """The canonical position of a robot type in a fleet: the paper's types in the paper's order
    (aerial_m, aerial_l, ground), then any other type by name.

    A fixed order of names, not the catalog's row order, keeps a fleet a plain value (parsed and
    compared without a catalog) and keeps its robots' order, and so its run keys, the same
    whatever order a user's catalog lists its types in."""
    if robot_type in PAPER_ROBOT_TYPES:
        return PAPER_ROBOT_TYPES.index(robot_type), ""
    return len(PAPER_ROBOT_TYPES), robot_type


@dataclass(frozen=True, order=True)
class Fleet:
    """``groups``: (type, variant, count) per robot type used, in :func:`type_order`, counts > 0.

    Build with :meth:`of` (which canonicalises) or :meth:`parse`; the constructor checks the
    canonical form so two equal fleets always compare and hash equal.
    """

    groups: tuple[tuple[str, str, int], ...]

    def __post_init__(self):
        if not self.groups:
            raise ValueError("a fleet needs at least one robot")
        types = [t for t, _, _ in self.groups]
        for t, v, n in self.groups:
            if not (isinstance(n, int) and n > 0) or not v:
                raise ValueError(f"bad fleet group {(t, v, n)!r}: need a variant and a positive integer count")
        if len(set(types)) != len(types):
            raise ValueError(f"robot type listed twice in a fleet: {types}")
        if types != sorted(types, key=type_order):
            raise ValueError(f"fleet groups not in canonical type order ({', '.join(sorted(types, key=type_order))})"
                             ": use Fleet.of")

    @classmethod
    def of(cls, groups: Iterable[tuple[str, str, int]]) -> Fleet:
        """From (type, variant, count) triples in any order; zero counts are dropped."""
        kept = [(str(t), str(v), int(n)) for t, v, n in groups if int(n) != 0]
        return cls(tuple(sorted(kept, key=lambda g: type_order(g[0]))))

    @classmethod
    def from_types(cls, types: dict) -> Fleet:
        """From ``{type: TypeDesign}`` (a front point's ``types``)."""
        return cls.of((t, d.actuation, d.count) for t, d in types.items())

    @classmethod
    def from_row(cls, row: Mapping[str, Any] | pd.Series) -> Fleet:
        """From a design-table row (``n_<type>``, ``actuation_<type>`` for every robot type)."""
        types = [c[2:] for c in row.keys() if c.startswith("n_")]  # noqa: SIM118 (iterating a Series gives values)
        return cls.of((t, row[f"actuation_{t}"], row[f"n_{t}"]) for t in types if row[f"n_{t}"])

    @classmethod
    def parse(cls, label: str) -> Fleet:
        """The inverse of :attr:`label` (parts in any type order); ValueError in one line otherwise."""
        groups = []
        for part in str(label).split("+"):
            words = part.split()
            if len(words) != 3 or not (words[0].isascii() and words[0].isdigit()) or int(words[0]) == 0:
                raise ValueError(f"bad fleet {label!r}: each part is 'COUNT TYPE VARIANT', e.g. {_EXAMPLE}")
            groups.append((words[1], words[2], int(words[0])))
        try:
            return cls.of(groups)
        except ValueError as exc:
            raise ValueError(f"bad fleet {label!r}: {exc}") from None

    @property
    def label(self) -> str:
        """E.g. '1 aerial_m V1 + 2 ground V2'."""
        return " + ".join(f"{n} {t} {v}" for t, v, n in self.groups)

    @property
    def key(self) -> tuple[tuple[str, str, int], ...]:
        """The plain canonical tuple (hashable, sortable, JSON-able as nested lists)."""
        return self.groups

    @property
    def size(self) -> int:
        """Number of robots."""
        return sum(n for _, _, n in self.groups)

    def count(self, robot_type: str) -> int:
        return next((n for t, _, n in self.groups if t == robot_type), 0)

    def variant(self, robot_type: str) -> str:
        """Actuation variant of ``robot_type`` ('' when the fleet has none)."""
        return next((v for t, v, _ in self.groups if t == robot_type), "")

    def robots(self) -> list[tuple[str, str]]:
        """One (type, variant) per robot, in fleet order (the order runs are simulated in)."""
        return [(t, v) for t, v, n in self.groups for _ in range(n)]

    def __str__(self) -> str:
        return self.label
