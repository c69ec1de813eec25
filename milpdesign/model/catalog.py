"""The module catalogs (paper Tables: battery, actuation, sensing) loaded from CSV and validated.

A catalog folder holds ``battery.csv``, ``actuation.csv`` and ``sensing.csv`` with exactly the
columns below (units in the names), UTF-8 (a byte-order mark is accepted), one header row.
Rows are numbered as lines of the file: the header is row 1. Every problem is reported as an
:class:`~milpdesign.model.errors.InputError` naming file, row and column (the rules of
:mod:`milpdesign.model.validation`). Numbers must lie in these physically plausible ranges (the paper's
values sit well inside; the bounds catch typos, overflow such as 1e308 and near-zero values that
would make a run take forever, long before a simulation or a solver would):

    battery.csv     technology            text, unique
                    rho_wh_per_kg         [1, 1000]      specific energy (Li-ion cells today: < 300)
                    alpha_wh_per_usd      [0.01, 100]    energy per dollar (paper: 0.5 .. 10.5)
    actuation.csv   robot_type            text (a name: letters, digits, '_'); the catalog's robot
                                          types, in the order of their first row, are the design
                                          space (the paper's: aerial_m, aerial_l, ground)
                    variant               text, unique per robot_type
                    v_max_mps             [0.1, 100]     (a slower robot's missions last days)
                    a_lat_max_mps2        [0.01, 100]    (100: about 10 g)
                    a_lon_max_mps2        [0.01, 100]
                    r_turn_m              [0.01, 1000]
                    turn_rate_max_radps   [0.01, 100]
                    c_vel_ws2_per_m2      [0, 1000]
                    c_acc_ws2_per_m       [0, 1000]
                    m_max_kg              (0, 10000]     above mass_kg + the type's sensing mass_kg
                    p_idle_w              [0, 100000]
                    cost_usd              [0, 10000000]
                    mass_kg               [0, 10000]
                    path_type             reeds_shepp
                    kind                  aerial | ground, the same on every row of a type:
                                          aerial robots fly over holes and ground no-go zones,
                                          ground robots may not enter them. Optional column, and
                                          an empty value is allowed: then the kind follows the name
                                          (aerial for a name starting with 'aerial', ground
                                          otherwise), as catalogs without the column always did
    sensing.csv     robot_type            a robot type of actuation.csv, one row per type
                    module                text
                    sensing_radius_m      [1, 10000]     (the planners' grids have ~area / r^2 cells)
                    lambda_base_per_s     [0, 100]       detection rate at distance 0
                    sigma_d_m             [0.01, 10000]
                    beta_v_s_per_m        [0, 100]
                    p_req_w               [0, 100000]
                    cost_usd              [0, 10000000]
                    mass_kg               [0, 10000]

Every robot type with an actuation module needs a sensing module and vice versa; a platform
whose module masses already reach ``m_max_kg`` could carry no battery and is refused.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from simulation.model import ROBOT_KINDS, RobotSpec, robot_kind

from milpdesign.model.bundled import CATALOG_DIR
from milpdesign.model.errors import InputError
from milpdesign.model.limits import CATALOG_RANGES, MAX_CATALOG_BYTES, MODULE_NAME, TYPE_NAME
from milpdesign.model.validation import csv_number, read_csv, show

DEFAULT_CATALOG_DIR = CATALOG_DIR  # the paper's tables, bundled
# The paper's robot types, in the paper's order: the bundled catalog's types, and the order of
# fleet groups (milpdesign.model.fleet) for these names, which run keys depend on.
PAPER_ROBOT_TYPES = ("aerial_m", "aerial_l", "ground")
PATH_TYPES = ("reeds_shepp",)
OPTIONAL_COLUMNS = ("kind",)


@dataclass(frozen=True)
class BatteryTech:
    technology: str
    rho_wh_per_kg: float  # specific energy
    alpha_wh_per_usd: float  # energy per dollar


@dataclass(frozen=True)
class ActuationModule:
    robot_type: str
    variant: str
    v_max_mps: float
    a_lat_max_mps2: float
    a_lon_max_mps2: float
    r_turn_m: float
    turn_rate_max_radps: float
    c_vel_ws2_per_m2: float
    c_acc_ws2_per_m: float
    m_max_kg: float
    p_idle_w: float
    cost_usd: float
    mass_kg: float
    path_type: str
    kind: str  # aerial | ground (filled from the name when the catalog leaves it empty)


@dataclass(frozen=True)
class SensingModule:
    robot_type: str
    module: str
    sensing_radius_m: float
    lambda_base_per_s: float
    sigma_d_m: float
    beta_v_s_per_m: float
    p_req_w: float
    cost_usd: float
    mass_kg: float


RANGES = CATALOG_RANGES  # the ranges of the module docstring, per numeric column
_CHOICES = {"path_type": PATH_TYPES, "kind": ROBOT_KINDS}


@dataclass(frozen=True)
class Catalog:
    """All modules available to the designer. Battery technologies are shared by every type."""

    batteries: tuple[BatteryTech, ...]
    actuation: tuple[ActuationModule, ...]
    sensing: tuple[SensingModule, ...]
    source: str = ""

    @property
    def robot_types(self) -> tuple[str, ...]:
        """The design space's robot types, in the order of their first actuation row."""
        return tuple(dict.fromkeys(a.robot_type for a in self.actuation))

    def variants(self, robot_type: str) -> tuple[str, ...]:
        return tuple(a.variant for a in self.actuation if a.robot_type == robot_type)

    def actuation_module(self, robot_type: str, variant: str) -> ActuationModule:
        """The module, or InputError naming the catalog's actuation file and what it has."""
        for a in self.actuation:
            if a.robot_type == robot_type and a.variant == variant:
                return a
        raise InputError(Path(self.source) / "actuation.csv", f"no actuation module {robot_type} {variant}; known: "
                         + ", ".join(f"{a.robot_type} {a.variant}" for a in self.actuation), field="variant")

    def sensing_module(self, robot_type: str) -> SensingModule:
        for s in self.sensing:
            if s.robot_type == robot_type:
                return s
        raise InputError(Path(self.source) / "sensing.csv", f"no sensing module for {robot_type}; known: "
                         + ", ".join(s.robot_type for s in self.sensing), field="robot_type")

    def robot_spec(self, robot_type: str, variant: str) -> RobotSpec:
        """The capabilities the simulation sees for one (type, actuation variant)."""
        a = self.actuation_module(robot_type, variant)
        s = self.sensing_module(robot_type)
        return RobotSpec(robot_type=robot_type, variant=variant, v_max_mps=a.v_max_mps,
                         a_lat_max_mps2=a.a_lat_max_mps2, a_lon_max_mps2=a.a_lon_max_mps2,
                         r_turn_m=a.r_turn_m, turn_rate_max_radps=a.turn_rate_max_radps,
                         c_vel_ws2_per_m2=a.c_vel_ws2_per_m2, c_acc_ws2_per_m=a.c_acc_ws2_per_m,
                         p_idle_w=a.p_idle_w, p_req_w=s.p_req_w, sensing_radius_m=s.sensing_radius_m,
                         lambda_base_per_s=s.lambda_base_per_s, sigma_d_m=s.sigma_d_m,
                         beta_v_s_per_m=s.beta_v_s_per_m, path_type=a.path_type, kind=a.kind)


def _read_rows(path: Path, cls) -> list:
    """Parse one CSV into ``cls`` instances, checking columns and every value."""
    rows = []
    for row_number, raw in read_csv(path, [f.name for f in fields(cls)], "catalog file", OPTIONAL_COLUMNS,
                                    max_bytes=MAX_CATALOG_BYTES):
        values: dict[str, float | str] = {}
        for f in fields(cls):
            text = raw[f.name]
            if f.type != "str":
                values[f.name] = csv_number(path, row_number, f.name, text, RANGES[f.name])
            elif f.name == "kind" and not text:
                values[f.name] = robot_kind(str(values["robot_type"]))  # robot_type precedes kind
            elif f.name == "robot_type" and not TYPE_NAME.fullmatch(text):
                raise InputError(path, f"bad robot type name {show(text)}: letters, digits and '_', starting with a "
                                 "letter, at most 40", row=row_number, field=f.name)
            elif f.name in _MODULE_NAMES and text and not MODULE_NAME.fullmatch(text):
                raise InputError(path, f"bad name {show(text)}: letters, digits, '_', '.' and '-', at most 40, so that "
                                 "it reads back from fleet labels and file names", row=row_number, field=f.name)
            elif not text:
                raise InputError(path, "empty value", row=row_number, field=f.name)
            elif f.name in _CHOICES and text not in _CHOICES[f.name]:
                raise InputError(path, f"unknown value {show(text)}; expected one of "
                                 f"{', '.join(_CHOICES[f.name])}", row=row_number, field=f.name)
            else:
                values[f.name] = text
        rows.append((row_number, cls(**values)))
    return rows


_MODULE_NAMES = ("technology", "variant", "module")  # words of fleet labels and report tables


def catalog_columns() -> list[tuple[str, str, str]]:
    """(file, column, rule) of every catalog column, for docs/limits.md."""
    rules = {"robot_type": f"`{TYPE_NAME.pattern}`", "path_type": " | ".join(PATH_TYPES),
             "kind": " | ".join(ROBOT_KINDS) + " (optional; empty: from the name)",
             **{n: f"`{MODULE_NAME.pattern}`" for n in _MODULE_NAMES}}
    out = []
    for file, cls in (("battery.csv", BatteryTech), ("actuation.csv", ActuationModule),
                      ("sensing.csv", SensingModule)):
        out += [(file, f.name, str(RANGES[f.name]) if f.name in RANGES else rules[f.name]) for f in fields(cls)]
    return out


def _reject_duplicates(path: Path, rows: list, key: Callable[[Any], tuple[str, ...]], field: str) -> None:
    seen: dict[tuple[str, ...], int] = {}
    for row_number, item in rows:
        k = key(item)
        if k in seen:
            raise InputError(path, f"duplicate entry {' '.join(k)} (first at row {seen[k]})", row=row_number,
                             field=field)
        seen[k] = row_number


def load_catalog(directory: Path | str = DEFAULT_CATALOG_DIR) -> Catalog:
    """Load and validate the three catalog CSVs of ``directory``."""
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(directory, "is a file, expected a catalog folder" if directory.exists()
                         else "catalog folder not found")
    battery_path, actuation_path, sensing_path = (directory / n for n in
                                                  ("battery.csv", "actuation.csv", "sensing.csv"))
    batteries = _read_rows(battery_path, BatteryTech)
    actuation = _read_rows(actuation_path, ActuationModule)
    sensing = _read_rows(sensing_path, SensingModule)
    _reject_duplicates(battery_path, batteries, lambda b: (b.technology,), "technology")
    _reject_duplicates(actuation_path, actuation, lambda a: (a.robot_type, a.variant), "variant")
    _reject_duplicates(sensing_path, sensing, lambda s: (s.robot_type,), "robot_type")
    kinds: dict[str, tuple[int, str]] = {}
    for row_number, a in actuation:
        first = kinds.setdefault(a.robot_type, (row_number, a.kind))
        if first[1] != a.kind:
            raise InputError(actuation_path, f"robot type {a.robot_type} is {a.kind} here but {first[1]} at row "
                             f"{first[0]}: a type has one kind", row=row_number, field="kind")
    actuated = {a.robot_type for _, a in actuation}
    sensed = {s.robot_type for _, s in sensing}
    for row_number, a in actuation:
        if a.robot_type not in sensed:
            raise InputError(sensing_path, f"robot type {a.robot_type} has an actuation module "
                             f"({actuation_path.name} row {row_number}) but no sensing module", field="robot_type")
    for row_number, s in sensing:
        if s.robot_type not in actuated:
            raise InputError(actuation_path, f"robot type {s.robot_type} has a sensing module "
                             f"({sensing_path.name} row {row_number}) but no actuation module", field="robot_type")
    sensing_kg = {s.robot_type: s.mass_kg for _, s in sensing}
    for row_number, a in actuation:
        if a.mass_kg + sensing_kg[a.robot_type] >= a.m_max_kg:
            raise InputError(actuation_path, f"{a.m_max_kg:g} kg leaves no mass for a battery: the modules already "
                             f"weigh {a.mass_kg:g} kg + {sensing_kg[a.robot_type]:g} kg ({a.robot_type} sensing)",
                             row=row_number, field="m_max_kg")
    return Catalog(batteries=tuple(b for _, b in batteries), actuation=tuple(a for _, a in actuation),
                   sensing=tuple(s for _, s in sensing), source=str(directory))
