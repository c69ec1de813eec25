"""The module catalogs (paper Tables: battery, actuation, sensing) loaded from CSV and validated.

A catalog folder holds ``battery.csv``, ``actuation.csv`` and ``sensing.csv`` with the
columns below (units in the names). Rows are numbered as in the file: the header is row 1.
Every problem is reported as an :class:`~milpdesign.errors.InputError` naming file, row and
column.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, fields
from pathlib import Path

from simulation.model import RobotSpec

from .bundled import CATALOG_DIR
from .errors import InputError

DEFAULT_CATALOG_DIR = CATALOG_DIR  # the paper's tables, bundled
ROBOT_TYPES = ("aerial_m", "aerial_l", "ground")
PATH_TYPES = ("reeds_shepp",)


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


# Columns that must be strictly positive (zero would make the model degenerate).
_POSITIVE = {"rho_wh_per_kg", "alpha_wh_per_usd", "v_max_mps", "a_lat_max_mps2", "a_lon_max_mps2",
             "r_turn_m", "turn_rate_max_radps", "m_max_kg", "sensing_radius_m", "sigma_d_m"}
_CHOICES = {"robot_type": ROBOT_TYPES, "path_type": PATH_TYPES}


@dataclass(frozen=True)
class Catalog:
    """All modules available to the designer. Battery technologies are shared by every type."""

    batteries: tuple[BatteryTech, ...]
    actuation: tuple[ActuationModule, ...]
    sensing: tuple[SensingModule, ...]
    source: str = ""

    @property
    def robot_types(self) -> tuple[str, ...]:
        present = {a.robot_type for a in self.actuation}
        return tuple(t for t in ROBOT_TYPES if t in present)

    def variants(self, robot_type: str) -> tuple[str, ...]:
        return tuple(a.variant for a in self.actuation if a.robot_type == robot_type)

    def actuation_module(self, robot_type: str, variant: str) -> ActuationModule:
        for a in self.actuation:
            if a.robot_type == robot_type and a.variant == variant:
                return a
        raise KeyError(f"no actuation module {robot_type} {variant} in {self.source}")

    def sensing_module(self, robot_type: str) -> SensingModule:
        for s in self.sensing:
            if s.robot_type == robot_type:
                return s
        raise KeyError(f"no sensing module for {robot_type} in {self.source}")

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
                         beta_v_s_per_m=s.beta_v_s_per_m, path_type=a.path_type)


def _read_rows(path: Path, cls) -> list:
    """Parse one CSV into ``cls`` instances, checking columns and every value."""
    if not path.is_file():
        raise InputError(path, "catalog file not found")
    columns = [f.name for f in fields(cls)]
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        header = [h.strip() for h in (reader.fieldnames or [])]
        missing = [c for c in columns if c not in header]
        if missing:
            raise InputError(path, f"missing column(s): {', '.join(missing)}", row=1, field=missing[0])
        unknown = [h for h in header if h not in columns]
        if unknown:
            raise InputError(path, f"unknown column(s): {', '.join(unknown)}; expected {', '.join(columns)}",
                             row=1, field=unknown[0])
        rows = []
        for row_number, raw in enumerate(reader, start=2):
            values = {}
            for f in fields(cls):
                text = (raw.get(f.name) or "").strip()
                if f.type == "str":
                    if not text:
                        raise InputError(path, "empty value", row=row_number, field=f.name)
                    if f.name in _CHOICES and text not in _CHOICES[f.name]:
                        raise InputError(path, f"unknown value {text!r}; expected one of "
                                         f"{', '.join(_CHOICES[f.name])}", row=row_number, field=f.name)
                    values[f.name] = text
                    continue
                try:
                    number = float(text)
                except ValueError:
                    raise InputError(path, f"not a number: {text!r}", row=row_number, field=f.name) from None
                if not math.isfinite(number) or number < 0:
                    raise InputError(path, f"must be a finite non-negative number, got {text}",
                                     row=row_number, field=f.name)
                if number == 0 and f.name in _POSITIVE:
                    raise InputError(path, "must be positive, got 0", row=row_number, field=f.name)
                values[f.name] = number
            rows.append((row_number, cls(**values)))
    if not rows:
        raise InputError(path, "no data rows")
    return rows


def _reject_duplicates(path: Path, rows: list, key) -> None:
    seen = {}
    for row_number, item in rows:
        k = key(item)
        if k in seen:
            raise InputError(path, f"duplicate entry {' '.join(k)} (first at row {seen[k]})", row=row_number)
        seen[k] = row_number


def load_catalog(directory: Path | str = DEFAULT_CATALOG_DIR) -> Catalog:
    """Load and validate the three catalog CSVs of ``directory``."""
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(directory, "catalog folder not found")
    battery_path, actuation_path, sensing_path = (directory / n for n in
                                                  ("battery.csv", "actuation.csv", "sensing.csv"))
    batteries = _read_rows(battery_path, BatteryTech)
    actuation = _read_rows(actuation_path, ActuationModule)
    sensing = _read_rows(sensing_path, SensingModule)
    _reject_duplicates(battery_path, batteries, lambda b: (b.technology,))
    _reject_duplicates(actuation_path, actuation, lambda a: (a.robot_type, a.variant))
    _reject_duplicates(sensing_path, sensing, lambda s: (s.robot_type,))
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
    return Catalog(batteries=tuple(b for _, b in batteries), actuation=tuple(a for _, a in actuation),
                   sensing=tuple(s for _, s in sensing), source=str(directory))
