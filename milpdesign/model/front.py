"""The Front value every solver returns, its files, and the design -> objectives rule.

A front point is a concrete design (planner and, per robot type, count, actuation variant,
battery technology and capacity) together with its objective values. ``evaluate_design``
recomputes cost and energy from the catalog, so any point can be checked independently of the
solver that produced it.
"""
from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from milpdesign.model.catalog import Catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.objectives import BUDGETS, OBJECTIVES, check_objective_names, check_objectives, nondominated_mask
from milpdesign.model.resources import design_robot
from milpdesign.model.text import csv_safe_frame


@dataclass(frozen=True)
class TypeDesign:
    """The shared design of all robots of one type in a fleet."""

    count: int
    actuation: str = ""
    battery: str = ""
    capacity_wh: float = 0.0


@dataclass(frozen=True)
class FrontPoint:
    cost_usd: float
    energy_wh: float
    time_s: float
    planner: str
    types: dict  # robot type -> TypeDesign (every type of the problem, count 0 when absent)

    def objectives(self, names: Sequence[str] = OBJECTIVES) -> tuple[float, ...]:
        return tuple(getattr(self, n) for n in names)

    @property
    def fleet(self) -> Fleet:
        return Fleet.from_types(self.types)

    @property
    def fleet_label(self) -> str:
        """Short human label, e.g. '1 aerial_m V2 + 1 ground V1' (``Fleet.label``)."""
        return self.fleet.label


@dataclass
class Front:
    """A set of nondominated points for ``objectives`` (minimised), sorted lexicographically."""

    objectives: tuple[str, ...]
    points: list[FrontPoint]
    solver: str = ""
    stats: dict = field(default_factory=dict)  # solver-specific counters and timings

    def __post_init__(self):
        self.points = sorted(self.points, key=lambda p: p.objectives(self.objectives))

    def values(self) -> np.ndarray:
        return np.array([p.objectives(self.objectives) for p in self.points], dtype=float).reshape(
            -1, len(self.objectives))

    def to_frame(self, robot_types: Sequence[str] | None = None) -> pd.DataFrame:
        """One row per point; columns per robot type of ``robot_types`` (default: the types the
        points carry, in their order)."""
        if robot_types is None:
            robot_types = tuple(dict.fromkeys(t for p in self.points for t in p.types))
        rows = []
        for p in self.points:
            row = {"cost_usd": p.cost_usd, "energy_wh": p.energy_wh, "time_s": p.time_s, "planner": p.planner}
            for t in robot_types:
                d = p.types.get(t, TypeDesign(0))
                row.update({f"n_{t}": d.count, f"actuation_{t}": d.actuation, f"battery_{t}": d.battery,
                            f"capacity_wh_{t}": d.capacity_wh})
            rows.append(row)
        columns = ["cost_usd", "energy_wh", "time_s", "planner"] + [
            f"{k}_{t}" for t in robot_types for k in ("n", "actuation", "battery", "capacity_wh")]
        return pd.DataFrame(rows, columns=columns)

    def write(self, out_dir: Path | str, catalog: Catalog) -> tuple[Path, Path]:
        """Write ``front.csv`` and ``front.json`` (the latter with per-robot breakdowns)."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        csv_path, json_path = out_dir / "front.csv", out_dir / "front.json"
        csv_safe_frame(self.to_frame(catalog.robot_types)).to_csv(csv_path, index=False, float_format="%.6f")
        json_path.write_text(json.dumps(self.to_json(catalog), indent=2) + "\n")
        return csv_path, json_path

    def to_json(self, catalog: Catalog | None = None) -> dict:
        """A JSON-ready dict (``json.dumps`` it): objectives, solver, stats and every point; with
        ``catalog`` each robot type also carries its cost and mass breakdown (as in front.json)."""
        return {"objectives": list(self.objectives), "solver": self.solver, "stats": self.stats,
                "points": [point_json(p, catalog) for p in self.points]}

    # --- decision support: picks from the front as values ------------------------------------
    def filter(self, **budgets: float | None) -> Front:
        """The points within every given budget (inclusive), e.g. ``filter(max_time_s=600)``.

        Budget names are ``objectives.BUDGETS`` values (``max_cost_usd``, ``max_energy_wh``,
        ``max_time_s``); ``None`` means no budget. The result is a Front over the same objectives.
        """
        limits = _budget_limits(budgets)
        kept = [p for p in self.points if all(getattr(p, o) <= b for o, b in limits.items())]
        return Front(self.objectives, kept, solver=self.solver, stats=dict(self.stats))

    def best(self, objective: str, **budgets: float | None) -> FrontPoint | None:
        """The point of least ``objective`` within the budgets (None when none meets them).

        Ties go to the lexicographically smaller (cost, time, energy), as the reports pick them.
        """
        check_objective_names([objective])
        order = (objective, *(o for o in ("cost_usd", "time_s", "energy_wh") if o != objective))
        return min(self.filter(**budgets).points, key=lambda p: p.objectives(order), default=None)

    def cheapest(self, **budgets: float | None) -> FrontPoint | None:
        """Least cost within the budgets, e.g. ``cheapest(max_time_s=600)``."""
        return self.best("cost_usd", **budgets)

    def fastest(self, **budgets: float | None) -> FrontPoint | None:
        """Least mission time within the budgets."""
        return self.best("time_s", **budgets)

    def lowest_energy(self, **budgets: float | None) -> FrontPoint | None:
        """Least total energy within the budgets."""
        return self.best("energy_wh", **budgets)

    def extremes(self) -> dict[str, FrontPoint]:
        """Objective name -> the point best in it (every name of ``OBJECTIVES``); empty front -> {}."""
        out = {}
        for o in OBJECTIVES:
            point = self.best(o)
            if point is None:  # only an empty front has no best point
                return {}
            out[o] = point
        return out

    def knee(self, objectives: Sequence[str] = ("cost_usd", "time_s")) -> FrontPoint | None:
        """The knee of the trade-off between ``objectives`` (default time against cost).

        Definition (Das 1999's normal-boundary knee, as the reports use it): normalise each
        objective to [0, 1] over the front's points, keep the points nondominated in those
        objectives, and return the one farthest below the line (plane, for three objectives)
        sum z = 1 through the normalised extremes, i.e. the largest 1 - sum z: where buying more of
        one objective stops paying in the others. Ties go to the first point in front order.
        """
        objectives = check_objectives(objectives)
        if not self.points:
            return None
        values = np.array([p.objectives(objectives) for p in self.points], float)
        lo, span = values.min(axis=0), np.ptp(values, axis=0)
        z = (values - lo) / np.where(span > 0, span, 1.0)
        gain = np.where(nondominated_mask(values), 1.0 - z.sum(axis=1), -np.inf)
        return self.points[int(np.argmax(gain))]

    def point(self, fleet: Fleet | str, planner: str | None = None) -> FrontPoint:
        """The front's design with this fleet (a Fleet or its label) and, when given, planner, e.g. to
        fly it: ``md.mission(study, point=front.point("2 aerial_m V2", "DARP"), out=...)``.
        ValueError naming the front's designs when it has none such (or several, planner not given)."""
        fleet = fleet if isinstance(fleet, Fleet) else Fleet.parse(fleet)
        found = [p for p in self.points if p.fleet == fleet and planner in (None, p.planner)]
        if len(found) != 1:
            designs = ", ".join(f"{p.fleet_label} ({p.planner})" for p in self.points[:10])
            what = "no design" if not found else f"{len(found)} designs (name the planner)"
            raise ValueError(f"the front has {what} with {fleet.label}" + (f" and {planner}" if planner else "")
                             + f"; its designs: {designs}" + (", ..." if len(self.points) > 10 else ""))
        return found[0]



def point_json(point: FrontPoint, catalog: Catalog | None = None) -> dict:
    """One design as a JSON-ready dict; breakdowns per robot need ``catalog``."""
    robots = {}
    for t, d in point.types.items():
        if d.count == 0:
            continue
        robots[t] = {"count": d.count, "actuation": d.actuation, "battery": d.battery, "capacity_wh": d.capacity_wh}
        if catalog is None:
            continue
        r = design_robot(catalog, t, d.actuation, d.capacity_wh, battery=d.battery)
        robots[t].update({"cost_usd": r.cost_usd, "mass_kg": r.mass_kg, "m_max_kg": r.m_max_kg,
                          "cost_breakdown_usd": {"actuation": r.actuation_cost_usd, "sensing": r.sensing_cost_usd,
                                                 "battery": r.battery_cost_usd},
                          "mass_breakdown_kg": {"actuation": r.actuation_mass_kg, "sensing": r.sensing_mass_kg,
                                                "battery": r.battery_mass_kg}})
    return {"cost_usd": point.cost_usd, "energy_wh": point.energy_wh, "time_s": point.time_s,
            "planner": point.planner, "fleet": point.fleet_label, "robots": robots}


def read_front(csv_path: Path | str, objectives: Sequence[str] = OBJECTIVES) -> Front:
    """The inverse of :meth:`Front.write`'s CSV; the robot types are those with an ``n_<type>`` column."""
    frame = pd.read_csv(csv_path, keep_default_na=False)
    robot_types = [c[2:] for c in frame.columns if c.startswith("n_")]
    points = []
    for _, row in frame.iterrows():
        types = {t: TypeDesign(int(row[f"n_{t}"]), str(row[f"actuation_{t}"]), str(row[f"battery_{t}"]),
                               float(row[f"capacity_wh_{t}"])) for t in robot_types}
        points.append(FrontPoint(float(row["cost_usd"]), float(row["energy_wh"]), float(row["time_s"]),
                                 str(row["planner"]), types))
    return Front(tuple(objectives), points)


def evaluate_design(catalog: Catalog, planner: str, types: dict, time_s: float) -> FrontPoint:
    """The point a design realises: cost and energy recomputed from the catalog."""
    robots = {t: design_robot(catalog, t, d.actuation, d.capacity_wh, battery=d.battery)
              for t, d in types.items() if d.count}
    return designed_point(planner, types, robots, time_s)


def designed_point(planner: str, types: dict, robots: dict, time_s: float) -> FrontPoint:
    """The point of a design whose robots are already sized (``robots``: type -> RobotDesign of
    ``types``' battery and capacity, as ``evaluate_design`` recomputes them): the same sums in the
    same order."""
    cost_usd = 0.0
    energy_wh = 0.0
    for t, d in types.items():
        if d.count == 0:
            continue
        cost_usd += d.count * robots[t].cost_usd
        energy_wh += d.count * d.capacity_wh
    return FrontPoint(cost_usd, energy_wh, time_s, planner, dict(types))


def fronts_equal(a: Front, b: Front, rel_tol: float = 1e-6) -> list[str]:
    """Point-by-point differences between two fronts (empty list when they agree)."""
    diffs = []
    va, vb = a.values(), b.values()
    if len(va) != len(vb):
        diffs.append(f"{a.solver or 'front A'} has {len(va)} points, {b.solver or 'front B'} has {len(vb)}")
    for i in range(min(len(va), len(vb))):
        pa, pb = a.points[i], b.points[i]
        scale = np.maximum(np.abs(va[i]), 1.0)
        if np.any(np.abs(va[i] - vb[i]) > rel_tol * scale):
            diffs.append(f"point {i}: {tuple(np.round(va[i], 6))} vs {tuple(np.round(vb[i], 6))}")
        elif (pa.planner, {t: (d.count, d.actuation, d.battery) for t, d in pa.types.items()}) != (
                pb.planner, {t: (d.count, d.actuation, d.battery) for t, d in pb.types.items()}):
            diffs.append(f"point {i}: same objectives, designs differ: {pa.planner} {pa.fleet_label} vs "
                         f"{pb.planner} {pb.fleet_label}")
    return diffs


def _budget_limits(budgets: dict) -> dict[str, float]:
    """{objective: bound} from budget keywords; unknown names are a ValueError naming them."""
    by_name = {name: objective for objective, name in BUDGETS.items()}
    unknown = [k for k in budgets if k not in by_name]
    if unknown:
        raise ValueError(f"unknown budget(s) {', '.join(unknown)}; expected {', '.join(by_name)}")
    return {by_name[k]: float(v) for k, v in budgets.items() if v is not None}
