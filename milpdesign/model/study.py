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

Polygon maps (boundary, holes, no-go zones, depots, GeoJSON): see milpdesign.model.maps. Sampled
missions (``[uncertainty]``) and a task's ``risk`` level: see milpdesign.model.uncertainty.
Side constraints (``[constraints]``: battery technology, per-battery and fleet mass and energy
limits, count limits): see milpdesign.model.side_constraints.

Robots start at the map's depots (round robin in fleet order) or else evenly spaced along the
bottom edge (y = 0) of every map, in fleet order (types in ``milpdesign.model.fleet.type_order``:
aerial_m, aerial_l, ground, then a catalog's other types by name):
simulation.model.default_starts_xy.

Validation (one-line errors naming file, key and field; the rules of milpdesign.model.validation):
UTF-8 (a byte-order mark is accepted); every key known; every value of its TOML type (arrays are
arrays, tables are tables, ``homogeneous`` a real boolean); names unique (maps, tasks,
comparisons; a study name is a folder name); ``[fleet]`` required; planners from the planner
registry; numbers in these ranges:

    width_m, height_m          [1, 100000] m          targets [x, y] inside the map
    n_targets                  integer [0, 1000]      target_seed, simulation.seed: integer >= 0
    max_per_type.<type>        integer [0, 1000]      max_total: integer [1, 1000]
    coverage                   (0, 1]                 detect_delta (0, 1), detect_k 1..targets of the map
    simulation.cell_m          [0.01, 100] m (and the raster limit below)
    simulation.ds_m            [0.1, 100] m           simulation.dt_s [0.1, 3600] s

A task's ``risk`` needs sampled missions (``[uncertainty] scenarios`` >= 1). An empty design
space (``planners = []``, ``types = []``, every maximum 0) is an error. With the
catalog (Study.check): every robot type the fleet limits name must be in the catalog, and every
``fixed_actuation`` variant among its type's variants. Before any work (Study.check_size, the
CLI's ``--force`` lifts it): at most MAX_RUNS runs (planner x fleet x task map), MAX_ROBOTS_PER_FLEET
robots in any fleet, MAX_RASTER_CELLS coverage-raster cells per map and the geometry budget
(vertices, holes, zones, depots: milpdesign.model.budget); every value, with the measurement
behind it, is in milpdesign.model.limits and docs/limits.md. A command that runs one design
(trajectory, mission) takes only a fleet of the study's design spaces unless forced
(:meth:`Study.check_fleet`).
"""
from __future__ import annotations

import itertools
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from simulation.evaluator import raster_shape
from simulation.model import MapSpec
from simulation.planners import PLANNER_MODULES
from simulation.run import Legs
from simulation.scenarios import UncertaintyModel

from milpdesign.model.budget import check_geometry_budget
from milpdesign.model.bundled import STUDY_DIR, study_not_found
from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.fleet import Fleet
from milpdesign.model.limits import (
    ALTITUDE,
    CELL,
    CLIMB_RATE,
    DETECT_K,
    DS,
    DT,
    FLEET_TOTAL,
    FRACTION,
    MAP_SIDE,
    MAX_RASTER_CELLS,
    MAX_ROBOTS_PER_FLEET,
    MAX_RUNS,
    MAX_STUDY_BYTES,
    MAX_TARGETS,
    RASTER_BYTES_PER_CELL,
    ROBOT_COUNT,
    SEED,
    STUDY_NAME,
    TARGET_COUNT,
)
from milpdesign.model.maps import area_file_key, geojson_source, is_polygon_map, parse_polygon_map
from milpdesign.model.problem import Constraints
from milpdesign.model.schema import check_study
from milpdesign.model.side_constraints import parse_side_constraints
from milpdesign.model.text import slug
from milpdesign.model.uncertainty import RISK, TOLERATE, check_risk_sampled, parse_uncertainty
from milpdesign.model.validation import Range, Table, read_text, show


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
    risk: float | None = None  # meet the task in at least this fraction of the scenarios (milpdesign.model.uncertainty)
    tolerate_failures: int = 0  # still meet it when any this many robots fail (milpdesign.tables.fault_table)
    launch_and_return: bool = False  # time and energy include the launch and return legs ([launch], Study.launch)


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


# Size limits, checked before any work starts (Study.check_size; the CLI's --force lifts them); their
# values and the measurements behind them are in milpdesign.model.limits.


@dataclass(frozen=True)
class StudySize:
    """What a study costs, known before any simulation (:meth:`Study.size`)."""

    runs: int  # planner x fleet x task map x (1 + scenarios) (a lower bound when not ``exact``)
    fleets: int
    robots_per_fleet: int  # the largest fleet any front may use
    raster_cells: dict  # task map name -> coverage raster cells
    exact: bool = True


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
    sources: tuple[str, ...] = ()  # other files the study read (its maps' GeoJSON), resolved
    uncertainty: UncertaintyModel = field(default_factory=UncertaintyModel)  # [uncertainty]; 0 scenarios: none
    launch: Legs = field(default_factory=Legs)  # [launch]: the legs of tasks with launch_and_return

    def design_spaces(self) -> list[tuple[str, Constraints]]:
        """(study-file key, constraints) of the main design space and of every comparison."""
        return [("fleet", self.constraints), *((f"comparisons[{i}]", c.constraints)
                                               for i, c in enumerate(self.comparisons))]

    def check(self, catalog: Catalog) -> None:
        """Refuse fleet limits naming robot types or variants ``catalog`` lacks, and empty design
        spaces (InputError naming the study file, key and field). Cheap; :meth:`fleets` calls it.

        A comparison inherits the main space's values, which are checked first, so an error at a
        comparison's key comes from that comparison's own entries.
        """
        def fail(where, field, message):
            raise InputError(self.path, message, key=where, field=field)

        self.constraints.side.check(catalog, self.path)
        known = catalog.robot_types
        missing = f"is not in the catalog {catalog.source} (it has {', '.join(known)})"
        for key, c in self.design_spaces():
            for i, t in enumerate(c.allowed_types or ()):
                if t not in known:
                    fail(key, f"types[{i}]", f"robot type {t!r} {missing}")
            for t, n in c.max_per_type.items():
                if n > 0 and t not in known:
                    fail(f"{key}.max_per_type", t, f"robot type {t!r} {missing}")
            for t, v in c.fixed_actuation.items():
                if t not in known:
                    fail(f"{key}.fixed_actuation", t, f"robot type {t!r} {missing}")
                if v not in catalog.variants(t):
                    fail(f"{key}.fixed_actuation", t, f"{t} has no actuation variant {v!r} in the catalog "
                         f"{catalog.source} (it has {', '.join(catalog.variants(t))})")
            for t in known:
                if (c.allowed_types is None or t in c.allowed_types) and c.max_per_type.get(t, c.max_total) is None:
                    fail(key, "max_per_type", f"no count limit for robot type {t}: set max_per_type.{t} or "
                         "max_total (or leave the type out of types)")
            if count_fleets(c, catalog) == 0:
                fail(key, "max_per_type", f"the design space is empty with the catalog {catalog.source}: no "
                     f"robot type it has ({', '.join(known)}) may have a robot")

    def runs_per_map(self) -> int:
        """Runs per planner x fleet x task map: the nominal run and its sampled missions, twice
        when they replan (flown with and without)."""
        u = self.uncertainty
        return 1 + u.scenarios * (2 if u.replan else 1)

    def size(self, catalog: Catalog) -> StudySize:
        """How big the study is, computed before any simulation (see the size limits above).

        ``runs`` is exact up to the run limit; above it, a lower bound (the largest design space
        alone), so that a runaway design space is never enumerated. It counts the missions twice
        when they replan (also flown without) and the runs with launch and return legs, not the
        failure cases of a task with ``tolerate_failures`` (they follow from the nominal runs: at
        most 4 C(n, k) per design of n robots and map).
        """
        self.check(catalog)
        leg_maps = {r.map for t in self.tasks if t.launch_and_return for r in t.requirements}
        per_fleet = len(self.planners) * (len(self.task_maps()) * self.runs_per_map() + len(leg_maps))
        largest = max(count_fleets(c, catalog) for _, c in self.design_spaces())
        exact = largest * per_fleet <= MAX_RUNS
        fleets = len(self.fleets(catalog)) if exact else largest
        robots = max(max_fleet_robots(c, catalog) for _, c in self.design_spaces())
        cells = {}
        for name in self.task_maps():
            n_rows, n_cols, _, _ = raster_shape(self.maps[name], self.simulation.cell_m)
            cells[name] = n_rows * n_cols
        return StudySize(fleets * per_fleet, fleets, robots, cells, exact)

    def check_size(self, catalog: Catalog, force: bool = False) -> StudySize:
        """:meth:`size`, refusing (InputError with the numbers) a study beyond the size limits
        unless ``force``."""
        if not force:
            check_geometry_budget(self)  # before size(): it rasterises the maps
        size = self.size(catalog)
        if force:
            return size
        if size.robots_per_fleet > MAX_ROBOTS_PER_FLEET:
            key = next(k for k, c in self.design_spaces() if max_fleet_robots(c, catalog) == size.robots_per_fleet)
            raise InputError(self.path, f"fleets of up to {size.robots_per_fleet} robots exceed the limit of "
                             f"{MAX_ROBOTS_PER_FLEET} robots per fleet; lower max_per_type / max_total, or pass "
                             "--force", key=key, field="max_per_type")
        for name, cells in size.raster_cells.items():
            if cells > MAX_RASTER_CELLS:
                world = self.maps[name]
                raise InputError(self.path, f"map {name} ({world.width_m:g} m x {world.height_m:g} m) at cell_m "
                                 f"{self.simulation.cell_m:g} needs a raster of {cells:,} cells, above the limit "
                                 f"of {MAX_RASTER_CELLS:,} (~{RASTER_BYTES_PER_CELL * cells / 2**30:,.1f} GiB "
                                 "per run); raise simulation.cell_m, shrink the map, or pass --force",
                                 key=f"maps[{list(self.maps).index(name)}]", field="width_m")
        if size.runs > MAX_RUNS:
            raise InputError(self.path, f"{'' if size.exact else 'at least '}"
                             f"{size.runs:,} runs ({size.fleets:,} fleets x {len(self.planners)} planners x "
                             f"{len(self.task_maps())} task map(s)"
                             f"{f' x {self.runs_per_map()} missions' if self.uncertainty.scenarios else ''}"
                             f") exceed the limit of {MAX_RUNS:,} runs; narrow "
                             "[fleet] and [[comparisons]], or pass --force", key="fleet", field="max_per_type")
        return size

    def fleets(self, catalog: Catalog) -> list[Fleet]:
        """Every fleet any front of the study may use (main design space and comparisons)."""
        self.check(catalog)
        seen: dict[Fleet, None] = {}  # insertion-ordered set
        for c in (self.constraints, *(c.constraints for c in self.comparisons)):
            for fleet in enumerate_fleets(c, catalog):
                seen.setdefault(fleet, None)
        return list(seen)

    def check_fleet(self, catalog: Catalog, fleet: Fleet, force: bool = False) -> None:
        """Refuse ``fleet`` (InputError naming the study file and the limit that excludes it) unless
        the main design space or a comparison admits it, i.e. it is one of :meth:`fleets`, or
        ``force``: a run outside the study's limits is none of its designs, and its size is what
        the limits bound (a fleet of 5000 robots). O(design spaces x types), nothing enumerated."""
        self.check(catalog)
        if force:
            return
        found = []
        for key, c in self.design_spaces():
            problem = fleet_limit(c, catalog, fleet)
            if problem is None:
                return
            found.append((key, problem))
        key, (sub, field, reason) = found[0]
        others = " (and no comparison admits it)" if len(found) > 1 else ""
        raise InputError(self.path, f"fleet {fleet.label!r} is outside the study's design space: {reason}{others}; "
                         "pass --force (force=True) to run it anyway", key=key + sub, field=field)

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
    options = [[None, *((t, v, n) for n in range(1, max_n + 1) for v in variants)]
               for t, (variants, max_n) in _type_options(constraints, catalog).items()]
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


def _type_options(constraints: Constraints, catalog: Catalog) -> dict[str, tuple[tuple[str, ...], int]]:
    """(actuation variants, max count) per robot type of ``catalog`` the constraints allow, in
    the catalog's order. The count is capped by ``max_total``: a larger one could never be used."""
    out = {}
    for t in catalog.robot_types:
        if constraints.allowed_types is not None and t not in constraints.allowed_types:
            continue
        variants = catalog.variants(t)
        if t in constraints.fixed_actuation:
            variants = (constraints.fixed_actuation[t],)
        max_n = constraints.max_per_type.get(t, constraints.max_total)
        if max_n is None:
            raise ValueError(f"no count limit for robot type {t}: set max_per_type or max_total")
        out[t] = (variants, max_n if constraints.max_total is None else min(max_n, constraints.max_total))
    return out


def fleet_limit(constraints: Constraints, catalog: Catalog, fleet: Fleet) -> tuple[str, str | None, str] | None:
    """(key under the design space's, field, reason) of the first limit of ``constraints`` that
    excludes ``fleet``; None when ``fleet`` is in ``enumerate_fleets(constraints, catalog)`` (the
    same rules, checked without enumerating)."""
    options = _type_options(constraints, catalog)
    for t, v, n in fleet.groups:
        if t not in options:
            return "", "types", f"robot type {t} is not among its types ({', '.join(options)})"
        variants, max_n = options[t]
        if t in constraints.fixed_actuation and v != constraints.fixed_actuation[t]:
            return ".fixed_actuation", t, f"its {t} robots are all {constraints.fixed_actuation[t]}, not {v}"
        if v not in variants:
            return "", None, f"the catalog {catalog.source} has no {t} variant {v} (it has {', '.join(variants)})"
        if n > max_n:
            sub, field = (".max_per_type", t) if t in constraints.max_per_type else ("", "max_total")
            return sub, field, f"{n} {t} robots, above its limit of {max_n}"
    if constraints.max_total is not None and fleet.size > constraints.max_total:
        return "", "max_total", f"{fleet.size} robots, above its limit of {constraints.max_total}"
    if constraints.homogeneous and len(fleet.groups) > 1:
        return "", "homogeneous", f"{len(fleet.groups)} robot types, but its fleets are homogeneous (one type)"
    return None


def count_fleets(constraints: Constraints, catalog: Catalog) -> int:
    """``len(enumerate_fleets(constraints, catalog))`` in closed form, without enumerating: the
    coefficients of prod_t (1 + V_t x + ... + V_t x^N_t) up to degree max_total, minus the empty
    fleet (homogeneous: sum_t V_t N_t). O(types x robots), exact Python integers."""
    options = [(len(variants), n) for variants, n in _type_options(constraints, catalog).values()]
    if constraints.homogeneous:
        return sum(v * n for v, n in options)
    ways = [1]  # ways[k]: fleets of k robots over the types so far
    for v, n in options:
        prefix = [0]
        for w in ways:
            prefix.append(prefix[-1] + w)
        size = len(ways) + n if constraints.max_total is None else min(len(ways) + n, constraints.max_total + 1)
        # k robots: k of this type's earlier total plus j = 1..n of this type, V_t variants each
        ways = [(ways[k] if k < len(ways) else 0)
                + v * (prefix[min(k, len(ways))] - prefix[max(k - n, 0)]) for k in range(size)]
    return sum(ways) - 1


def max_fleet_robots(constraints: Constraints, catalog: Catalog) -> int:
    """Robots in the largest fleet ``constraints`` admit with ``catalog``."""
    counts = [n for _, n in _type_options(constraints, catalog).values()]
    if constraints.homogeneous:
        return max(counts, default=0)
    return min(sum(counts), constraints.max_total if constraints.max_total is not None else sum(counts))


# --- parsing ---------------------------------------------------------------------------------

# The ranges of the module docstring (milpdesign.model.limits; docs/limits.md lists them all).
SIMULATION_RANGES = {"cell_m": CELL, "dt_s": DT, "ds_m": DS, "seed": SEED}


def _name(table: Table, field: str, default: str | None) -> str:
    name = table.string(field, default)
    if not name.strip():
        table.fail(field, "must not be empty")
    return name


def _parse_map(t: Table, geojson_dir: Path | None) -> MapSpec:
    if is_polygon_map(t.data):  # boundary, holes, no-go zones, depots or GeoJSON: milpdesign.model.maps
        return parse_polygon_map(t.path, t.data, t.key, geojson_dir=geojson_dir)
    name = _name(t, "name", None) if "name" in t else t.fail("name", "map needs a name")
    width = t.number("width_m", MAP_SIDE)
    height = t.number("height_m", MAP_SIDE)
    if "targets" in t and "n_targets" in t:
        t.fail("targets", "give either targets or n_targets, not both")
    if "target_seed" in t and "n_targets" not in t:
        t.fail("target_seed", "target_seed draws the n_targets random targets: give n_targets too")
    targets = []
    for i, xy in enumerate(t.array("targets", [])):
        if not (isinstance(xy, list) and len(xy) == 2):
            t.fail(f"targets[{i}]", f"a target is [x_m, y_m], got {show(xy)}")
        targets.append((t.number(f"targets[{i}]", Range(0, width, "m (x within the map)"), value=xy[0]),
                        t.number(f"targets[{i}]", Range(0, height, "m (y within the map)"), value=xy[1])))
    if len(targets) > MAX_TARGETS:
        t.fail("targets", f"{len(targets)} targets, more than the limit of {MAX_TARGETS}")
    if "n_targets" in t:
        n = t.number("n_targets", TARGET_COUNT)
        rng = np.random.default_rng(t.number("target_seed", SEED, default=0))
        targets = [(float(x), float(y)) for x, y in rng.uniform((0, 0), (width, height), size=(n, 2))]
    return MapSpec(name, width, height, tuple(targets))


def _parse_constraints(t: Table, base: Constraints | None, planners: list[str]) -> Constraints:
    kw: dict[str, Any] = {}  # Constraints' keyword arguments, each of its field's type
    if "types" in t:
        types = t.strings("types")
        if not types:
            t.fail("types", "empty: the design space needs at least one robot type")
        kw["allowed_types"] = tuple(types)
    if "max_per_type" in t:
        table = t.table("max_per_type")
        kw["max_per_type"] = {rt: table.number(rt, ROBOT_COUNT) for rt in table.data}
    if "max_total" in t:
        kw["max_total"] = t.number("max_total", FLEET_TOTAL)
    if "fixed_actuation" in t:
        table = t.table("fixed_actuation")
        kw["fixed_actuation"] = {rt: _name(table, rt, None) for rt in table.data}
    if "fixed_planner" in t:
        planner = t.string("fixed_planner")
        if planner not in planners:
            t.fail("fixed_planner", f"fixed planner {planner!r} is not among the study's planners "
                   f"({', '.join(planners)})")
        kw["fixed_planner"] = planner
    if "homogeneous" in t:
        kw["homogeneous"] = t.boolean("homogeneous")
    c = Constraints(planners=tuple(planners), **kw) if base is None else replace(base, **kw)
    # Emptiness that needs no catalog (the types named here); Study.check repeats it with the
    # catalog's types, which only the catalog knows (robot types are the catalog's rows).
    limits = {rt: c.max_per_type.get(rt, c.max_total) for rt in (c.allowed_types or c.max_per_type)}
    for rt, n in limits.items():
        if n is None:
            t.fail("max_per_type", f"no count limit for robot type {rt}: set max_per_type.{rt} or max_total "
                   "(or leave the type out of types)")
    if not any(limits.values()):
        t.fail("max_per_type", "every allowed robot type has a maximum of 0 robots: the design space is empty")
    return c


def _parse_requirement(t: Table, maps: dict) -> Requirement:
    map_name = t.string("map")
    if map_name not in maps:
        t.fail("map", f"unknown map {map_name!r}; defined maps: {', '.join(maps)}")
    coverage = t.number("coverage", FRACTION, default=None)
    k = delta = None
    if ("detect_k" in t) != ("detect_delta" in t):
        t.fail("detect_k" if "detect_k" not in t else "detect_delta",
               "detection needs both detect_k and detect_delta")
    if "detect_k" in t:
        k = t.number("detect_k", DETECT_K)
        n_targets = len(maps[map_name].targets_xy)
        if k > n_targets:
            t.fail("detect_k", f"detect_k = {k} but map {map_name} has {n_targets} targets")
        delta = t.number("detect_delta", FRACTION)
        if delta >= 1:
            t.fail("detect_delta", f"detect_delta must be below 1 (certainty is never reached), got {delta}")
    if coverage is None and k is None:
        t.fail(None, "a requirement needs coverage and/or detect_k + detect_delta")
    return Requirement(map_name, coverage, k, delta)


def load_study(path_or_name: Path | str, *, geojson_dir: Path | str | None = None) -> Study:
    """Parse and validate a study file; ``cs1``..``cs4`` name the bundled studies.

    A map's ``geojson`` file must lie inside the study file's folder, or inside ``geojson_dir``
    when given (the CLI's ``--geojson-dir``): a study file never reads files elsewhere.

    Catalog-dependent checks (robot types and variants the catalog has, the size limits) need
    the catalog: :meth:`Study.check` and :meth:`Study.check_size`.
    """
    path = Path(path_or_name)
    if not path.suffix and not path.exists():
        path = STUDY_DIR / f"{path_or_name}.toml"
    if not path.exists():
        raise InputError(path_or_name, study_not_found(str(path_or_name)))  # as given, not the bundled folder
    try:
        raw = tomllib.loads(read_text(path, "a study file (TOML)", MAX_STUDY_BYTES))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, f"not valid TOML: {exc}") from None
    top = Table(path, None, raw)
    check_study(top)  # every key known and of its kind and range (milpdesign.model.schema)
    name = top.string("name", path.stem)
    if not STUDY_NAME.fullmatch(name):
        top.fail("name", f"{name!r} names the report folder: use letters, digits, '_', '-' and '.' only")
    title = top.string("title", path.stem)
    planners = top.array("planners", list(PLANNER_MODULES))
    for i, p in enumerate(planners):
        if top.string(f"planners[{i}]", value=p) not in PLANNER_MODULES:
            top.fail(f"planners[{i}]", f"unknown planner {p!r}; known: {', '.join(PLANNER_MODULES)}")
    top.strings("planners")  # distinct
    if not planners:
        top.fail("planners", f"empty: give at least one planner ({', '.join(PLANNER_MODULES)})")
    maps: dict[str, MapSpec] = {}
    sources: list[str] = []
    for m in top.tables("maps"):
        spec = _parse_map(m, None if geojson_dir is None else Path(geojson_dir))
        if spec.name in maps:
            m.fail("name", f"duplicate map name {spec.name!r}")
        clash = next((other for other in maps if slug(other) == slug(spec.name)), None)
        if clash is not None:
            m.fail("name", f"map names {clash!r} and {spec.name!r} give the same file name "
                   f"({slug(spec.name)!r}): rename one")
        maps[spec.name] = spec
        if area_file_key(m.data):
            sources.append(str(geojson_source(path, m.data, None if geojson_dir is None else Path(geojson_dir))))
    if not maps:
        top.fail("maps", "no [[maps]] defined")
    if "fleet" not in top:
        top.fail("fleet", "no [fleet] table: the design space needs limits, e.g. [fleet] with max_per_type = "
                 "{ aerial_m = 3, aerial_l = 3, ground = 3 } and/or max_total = 9")
    fleet = top.table("fleet")
    constraints = _parse_constraints(fleet, None, planners)
    if "constraints" in top:  # side constraints (model.side_constraints); comparisons inherit them
        constraints = replace(constraints, side=parse_side_constraints(top.table("constraints")))
    uncertainty = parse_uncertainty(top.table("uncertainty")) if "uncertainty" in top else UncertaintyModel()
    tasks: list[Task] = []
    for i, t in enumerate(top.tables("tasks")):
        task_name = _name(t, "name", f"task{i + 1}")
        if task_name in (x.name for x in tasks):
            t.fail("name", f"duplicate task name {task_name!r}")
        reqs = tuple(_parse_requirement(r, maps) for r in t.tables("requirements"))
        if not reqs:
            t.fail("requirements", "a task needs at least one requirement")
        risk = t.number("risk", RISK, None)
        if risk is not None:
            check_risk_sampled(uncertainty.scenarios, f"risk {risk:g}", path, "risk", t.key)
        task = Task(task_name, reqs, risk, t.number("tolerate_failures", TOLERATE, 0),
                    t.boolean("launch_and_return", False))
        if task.launch_and_return and (task.risk is not None or task.tolerate_failures):
            t.fail("launch_and_return", "cannot be combined with risk or tolerate_failures: sampled missions and "
                   "failure cases fly without the legs")
        tasks.append(task)
    if not tasks:
        top.fail("tasks", "no [[tasks]] defined")
    comparisons: list[Comparison] = []
    for i, c in enumerate(top.tables("comparisons")):
        label = _name(c, "name", f"comparison{i + 1}")
        if label in {x.name for x in tasks} | {x.name for x in comparisons}:
            c.fail("name", f"{label!r} is already the name of a task or comparison")
        body = Table(c.path, c.key, {k: v for k, v in c.data.items() if k != "name"})
        comparisons.append(Comparison(label, _parse_constraints(body, constraints, planners)))
    sim = top.table("simulation", {})
    defaults = SimulationSettings()
    settings = SimulationSettings(**{k: sim.number(k, r, getattr(defaults, k)) for k, r in SIMULATION_RANGES.items()})
    launch = top.table("launch", {})
    legs = Legs(launch.number("altitude_m", ALTITUDE, 0.0), launch.number("climb_rate_mps", CLIMB_RATE, 1.0))
    return Study(name=name, title=title, path=str(path), maps=maps, planners=tuple(planners),
                 constraints=constraints, tasks=tuple(tasks), comparisons=tuple(comparisons), simulation=settings,
                 sources=tuple(sources), uncertainty=uncertainty, launch=legs)
