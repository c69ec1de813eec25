"""Study files (TOML): maps, fleet limits, planners, task profiles, comparisons, simulation settings.

Example (see data/studies/cs1.toml..cs4.toml)::

    name = "cs1"
    title = "Case Study I: design trade-offs"
    planners = ["AGD", "DARP", "MRTA"]

    [[maps]]
    name = "M1"
    width_m = 400
    height_m = 800
    # targets = [[x, y], ...]          explicit hidden targets, or
    # n_targets = 5                    drawn uniformly in the map with
    # target_seed = 7                  this seed

    [fleet]                            # the design space of the main front
    types = ["aerial_m", "aerial_l", "ground"]
    max_per_type = { aerial_m = 3, aerial_l = 3, ground = 3 }
    max_total = 9
    # fixed_actuation = { aerial_l = "V1" }, fixed_planner = "AGD", homogeneous = false

    [[tasks]]                          # one front per task
    name = "coverage"
    requirements = [{ map = "M1", coverage = 0.95 }]
    # detection: { map = "M2", detect_k = 3, detect_delta = 0.95 }

    [[comparisons]]                    # constrained fronts solved on the same tables
    name = "fixed planner"
    fixed_planner = "AGD"              # any [fleet] key overrides the main design space

    [simulation]
    cell_m = 2.0                       # coverage raster cell
    dt_s = 1.0                         # exposure time grid
    ds_m = 1.0                         # path sampling step
    seed = 0                           # planner seed

Polygon maps (boundary, holes, no-go zones, depots, GeoJSON): see milpdesign.maps.

Robots start at the map's depots (round robin in fleet order) or else evenly spaced along the
bottom edge (y = 0) of every map, in fleet order (types in the order aerial_m, aerial_l, ground):
simulation.model.default_starts_xy.
"""
from __future__ import annotations

import itertools
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from simulation.model import MapSpec
from simulation.planners import PLANNER_MODULES

from .bundled import STUDY_DIR
from .catalog import ROBOT_TYPES, Catalog
from .errors import InputError
from .fleet import Fleet
from .maps import is_polygon_map, parse_polygon_map
from .problem import Constraints


@dataclass(frozen=True)
class Requirement:
    """What one deployment on one map must achieve (coverage and/or detection)."""

    map: str
    coverage: float | None = None
    detect_k: int | None = None
    detect_delta: float | None = None


@dataclass(frozen=True)
class Task:
    """A task profile: every requirement must hold, by one fleet (hardware shared across maps)."""

    name: str
    requirements: tuple[Requirement, ...]


@dataclass(frozen=True)
class Comparison:
    name: str
    constraints: Constraints


@dataclass(frozen=True)
class SimulationSettings:
    cell_m: float = 2.0
    dt_s: float = 1.0
    ds_m: float = 1.0
    seed: int = 0


@dataclass(frozen=True)
class Study:
    name: str
    title: str
    path: str
    maps: dict  # name -> MapSpec
    planners: tuple[str, ...]
    constraints: Constraints
    tasks: tuple[Task, ...]
    comparisons: tuple[Comparison, ...] = ()
    simulation: SimulationSettings = field(default_factory=SimulationSettings)

    def fleets(self, catalog: Catalog) -> list[Fleet]:
        """Every fleet any front of the study may use (main design space and comparisons)."""
        seen = {}
        for c in (self.constraints, *(c.constraints for c in self.comparisons)):
            for fleet in enumerate_fleets(c, catalog):
                seen.setdefault(fleet, None)
        return list(seen)

    def is_restriction(self, comparison: Comparison, catalog: Catalog) -> bool:
        """True when every design the comparison admits is also in the main design space, so its
        front is dominated by or equal to the main front by construction."""
        main, other = self.constraints, comparison.constraints
        planners_ok = other.fixed_planner is not None or set(other.planners or ()) <= set(main.planners or ())
        return planners_ok and set(enumerate_fleets(other, catalog)) <= set(enumerate_fleets(main, catalog))

    def task_maps(self) -> list[str]:
        return sorted({r.map for t in self.tasks for r in t.requirements})


def enumerate_fleets(constraints: Constraints, catalog: Catalog) -> list[Fleet]:
    """Per type: count 0..max with one actuation variant when used; total within the limit;
    the empty fleet excluded. Case Study I: 7^3 - 1 = 342 fleets."""
    options = []
    for t in ROBOT_TYPES:
        allowed = t in catalog.robot_types and (constraints.allowed_types is None or t in constraints.allowed_types)
        choices = [None]
        if allowed:
            variants = catalog.variants(t)
            if t in constraints.fixed_actuation:
                variants = (constraints.fixed_actuation[t],)
            max_n = constraints.max_per_type.get(t, constraints.max_total)
            if max_n is None:
                raise ValueError(f"no count limit for robot type {t}: set max_per_type or max_total")
            choices += [(t, v, n) for n in range(1, max_n + 1) for v in variants]
        options.append(choices)
    fleets = []
    for combo in itertools.product(*options):
        groups = tuple(c for c in combo if c is not None)
        total = sum(n for _, _, n in groups)
        if total == 0 or (constraints.max_total is not None and total > constraints.max_total):
            continue
        if constraints.homogeneous and len(groups) > 1:
            continue
        fleets.append(Fleet(groups))
    return fleets


# --- parsing ---------------------------------------------------------------------------------

_FLEET_KEYS = {"types", "max_per_type", "max_total", "fixed_actuation", "fixed_planner", "homogeneous"}


def _check_keys(path, table: dict, allowed: set, where: str) -> None:
    for key in table:
        if key not in allowed:
            raise InputError(path, f"unknown key {key!r} in {where}; expected one of {', '.join(sorted(allowed))}",
                             field=f"{where}.{key}" if where else key)


def _number(path, value, where: str, *, positive=False, integer=False, upper=None):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(path, f"must be a number, got {value!r}", field=where)
    if integer and int(value) != value:
        raise InputError(path, f"must be an integer, got {value!r}", field=where)
    if value < 0 or (positive and value == 0):
        raise InputError(path, f"must be {'positive' if positive else 'non-negative'}, got {value!r}", field=where)
    if upper is not None and value > upper:
        raise InputError(path, f"must be at most {upper}, got {value!r}", field=where)
    return int(value) if integer else float(value)


def _parse_map(path, raw: dict, where: str) -> MapSpec:
    if is_polygon_map(raw):  # boundary, holes, no-go zones, depots or GeoJSON: milpdesign.maps
        return parse_polygon_map(path, raw, where)
    _check_keys(path, raw, {"name", "width_m", "height_m", "targets", "n_targets", "target_seed"}, where)
    if "name" not in raw:
        raise InputError(path, "map needs a name", field=f"{where}.name")
    width = _number(path, raw.get("width_m"), f"{where}.width_m", positive=True)
    height = _number(path, raw.get("height_m"), f"{where}.height_m", positive=True)
    if "targets" in raw and "n_targets" in raw:
        raise InputError(path, "give either targets or n_targets, not both", field=f"{where}.targets")
    targets = []
    for i, xy in enumerate(raw.get("targets", [])):
        if not (isinstance(xy, list) and len(xy) == 2):
            raise InputError(path, f"a target is [x, y], got {xy!r}", field=f"{where}.targets[{i}]")
        x = _number(path, xy[0], f"{where}.targets[{i}]", upper=width)
        y = _number(path, xy[1], f"{where}.targets[{i}]", upper=height)
        targets.append((x, y))
    if "n_targets" in raw:
        n = _number(path, raw["n_targets"], f"{where}.n_targets", integer=True)
        seed = _number(path, raw.get("target_seed", 0), f"{where}.target_seed", integer=True)
        rng = np.random.default_rng(seed)
        targets = [(float(x), float(y)) for x, y in rng.uniform((0, 0), (width, height), size=(n, 2))]
    return MapSpec(str(raw["name"]), width, height, tuple(targets))


def _parse_constraints(path, raw: dict, where: str, base: Constraints | None, planners) -> Constraints:
    kw = {}
    if "types" in raw:
        bad = [t for t in raw["types"] if t not in ROBOT_TYPES]
        if bad:
            raise InputError(path, f"unknown robot type {bad[0]!r}; expected one of {', '.join(ROBOT_TYPES)}",
                             field=f"{where}.types")
        kw["allowed_types"] = tuple(raw["types"])
    if "max_per_type" in raw:
        mpt = {}
        for t, n in raw["max_per_type"].items():
            if t not in ROBOT_TYPES:
                raise InputError(path, f"unknown robot type {t!r}", field=f"{where}.max_per_type.{t}")
            mpt[t] = _number(path, n, f"{where}.max_per_type.{t}", integer=True)
        kw["max_per_type"] = mpt
    if "max_total" in raw:
        kw["max_total"] = _number(path, raw["max_total"], f"{where}.max_total", integer=True, positive=True)
    if "fixed_actuation" in raw:
        fa = {}
        for t, v in raw["fixed_actuation"].items():
            if t not in ROBOT_TYPES:
                raise InputError(path, f"unknown robot type {t!r}", field=f"{where}.fixed_actuation.{t}")
            fa[t] = str(v)
        kw["fixed_actuation"] = fa
    if "fixed_planner" in raw:
        if raw["fixed_planner"] not in planners:
            raise InputError(path, f"fixed planner {raw['fixed_planner']!r} is not among the study's planners "
                             f"({', '.join(planners)})", field=f"{where}.fixed_planner")
        kw["fixed_planner"] = raw["fixed_planner"]
    if "homogeneous" in raw:
        kw["homogeneous"] = bool(raw["homogeneous"])
    if base is None:
        return Constraints(planners=tuple(planners), **kw)
    return replace(base, **kw)


def _parse_requirement(path, raw: dict, where: str, maps: dict) -> Requirement:
    _check_keys(path, raw, {"map", "coverage", "detect_k", "detect_delta"}, where)
    if raw.get("map") not in maps:
        raise InputError(path, f"unknown map {raw.get('map')!r}; defined maps: {', '.join(maps)}",
                         field=f"{where}.map")
    coverage = None
    if "coverage" in raw:
        coverage = _number(path, raw["coverage"], f"{where}.coverage", positive=True, upper=1.0)
    k = delta = None
    if ("detect_k" in raw) != ("detect_delta" in raw):
        raise InputError(path, "detection needs both detect_k and detect_delta", field=f"{where}.detect_k")
    if "detect_k" in raw:
        k = _number(path, raw["detect_k"], f"{where}.detect_k", integer=True, positive=True)
        n_targets = len(maps[raw["map"]].targets_xy)
        if k > n_targets:
            raise InputError(path, f"detect_k = {k} but map {raw['map']} has {n_targets} targets",
                             field=f"{where}.detect_k")
        delta = _number(path, raw["detect_delta"], f"{where}.detect_delta", positive=True)
        if delta >= 1:
            raise InputError(path, f"detect_delta must be below 1, got {delta}", field=f"{where}.detect_delta")
    if coverage is None and k is None:
        raise InputError(path, "a requirement needs coverage and/or detect_k + detect_delta", field=where)
    return Requirement(raw["map"], coverage, k, delta)


def load_study(path_or_name: Path | str) -> Study:
    """Parse and validate a study file; ``cs1``..``cs4`` name the bundled studies."""
    path = Path(path_or_name)
    if not path.suffix and not path.exists():
        path = STUDY_DIR / f"{path_or_name}.toml"
    if not path.is_file():
        raise InputError(path, "study file not found (give a path or one of: "
                         f"{', '.join(p.stem for p in sorted(STUDY_DIR.glob('*.toml')))})")
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, f"not valid TOML: {exc}") from None
    _check_keys(path, raw, {"name", "title", "planners", "maps", "fleet", "tasks", "comparisons", "simulation"}, "")
    planners = tuple(raw.get("planners", PLANNER_MODULES))
    for i, p in enumerate(planners):
        if p not in PLANNER_MODULES:
            raise InputError(path, f"unknown planner {p!r}; known: {', '.join(PLANNER_MODULES)}",
                             field=f"planners[{i}]")
    maps = {}
    for i, m in enumerate(raw.get("maps", [])):
        spec = _parse_map(path, m, f"maps[{i}]")
        if spec.name in maps:
            raise InputError(path, f"duplicate map name {spec.name!r}", field=f"maps[{i}].name")
        maps[spec.name] = spec
    if not maps:
        raise InputError(path, "no [[maps]] defined", field="maps")
    fleet_raw = raw.get("fleet", {})
    _check_keys(path, fleet_raw, _FLEET_KEYS, "fleet")
    constraints = _parse_constraints(path, fleet_raw, "fleet", None, planners)
    tasks = []
    for i, t in enumerate(raw.get("tasks", [])):
        _check_keys(path, t, {"name", "requirements"}, f"tasks[{i}]")
        reqs = tuple(_parse_requirement(path, r, f"tasks[{i}].requirements[{j}]", maps)
                     for j, r in enumerate(t.get("requirements", [])))
        if not reqs:
            raise InputError(path, "a task needs at least one requirement", field=f"tasks[{i}].requirements")
        tasks.append(Task(str(t.get("name", f"task{i + 1}")), reqs))
    if not tasks:
        raise InputError(path, "no [[tasks]] defined", field="tasks")
    comparisons = []
    for i, c in enumerate(raw.get("comparisons", [])):
        _check_keys(path, c, _FLEET_KEYS | {"name"}, f"comparisons[{i}]")
        body = {k: v for k, v in c.items() if k != "name"}
        comparisons.append(Comparison(str(c.get("name", f"comparison{i + 1}")),
                                      _parse_constraints(path, body, f"comparisons[{i}]", constraints, planners)))
    sim_raw = raw.get("simulation", {})
    _check_keys(path, sim_raw, {f.name for f in fields(SimulationSettings)}, "simulation")
    sim = SimulationSettings(
        cell_m=_number(path, sim_raw.get("cell_m", 2.0), "simulation.cell_m", positive=True),
        dt_s=_number(path, sim_raw.get("dt_s", 1.0), "simulation.dt_s", positive=True),
        ds_m=_number(path, sim_raw.get("ds_m", 1.0), "simulation.ds_m", positive=True),
        seed=_number(path, sim_raw.get("seed", 0), "simulation.seed", integer=True))
    return Study(name=str(raw.get("name", path.stem)), title=str(raw.get("title", path.stem)), path=str(path),
                 maps=maps, planners=planners, constraints=constraints, tasks=tuple(tasks),
                 comparisons=tuple(comparisons), simulation=sim)
