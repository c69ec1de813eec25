"""The declarative schema of study files: every table, its keys, their types and ranges, in one place.

One :class:`TableSchema` per TOML table (the file's top level, ``[[maps]]``, ``[[maps.no_go]]``,
``[fleet]``, ``[[tasks]]``, ``[[tasks.requirements]]``, ``[[comparisons]]``, ``[simulation]``),
each a tuple of :class:`Field` declarations naming a kind (:data:`KINDS`) and, where it applies,
a range, a name pattern or the allowed values, all taken from :mod:`milpdesign.model.limits`.
:func:`check_study` walks a parsed TOML document against it before any value is used, so every
path to a map (rectangle, polygon, GeoJSON reference) and every table gets the same types, ranges
and one-line errors (:class:`~milpdesign.model.errors.InputError` naming file, key and field).
The parsers (:mod:`milpdesign.model.study`, :mod:`milpdesign.model.maps`) then only apply rules
between fields (targets inside the map, a detection needing both of its keys, geometry validity).

Adding a table is one declaration: ``declare(TableSchema("uncertainty", "...", fields, parent="study"))``
makes ``[uncertainty]`` a known key of the top level, type-checks its fields and lists it in
``docs/limits.md``.

Why the project's own validation layer (:mod:`milpdesign.model.validation`) made table-driven,
rather than pydantic v2: the messages must be one line naming file, key and field in the
project's form (pydantic's would be rewritten); TOML already gives typed values, so pydantic's
coercion would have to be switched off field by field (strict mode) to keep integers integers; the
CSV catalogs and the byte-level UTF-8 checks are outside what pydantic covers; and it would be a new
dependency for every install.
"""
from __future__ import annotations

import math
import unicodedata
from collections.abc import Callable
from dataclasses import dataclass
from re import Pattern

from simulation.model import ROBOT_KINDS
from simulation.planners import PLANNER_MODULES

from milpdesign.model import limits as L, side_constraints as C, uncertainty as U
from milpdesign.model.validation import Range, Table, show


@dataclass(frozen=True)
class Field:
    """One key of a table: its kind (a key of :data:`KINDS`), its rule and what it means."""

    name: str
    kind: str
    doc: str
    range: Range | None = None
    pattern: Pattern | None = None
    choices: tuple[str, ...] | None = None
    required: bool = False
    table: str | None = None  # kind "table" / "tables": the TableSchema of the value
    missing: str | None = None  # the message when a required key is absent
    noun: str = "value"  # what a wrong choice is called in messages ("unknown planner 'RRT'")

    def rule(self) -> str:
        """The rule as documented."""
        if self.range is not None:
            return f"{'integer ' if self.range.integer else ''}{self.range}"
        if self.pattern is not None:
            return f"`{self.pattern.pattern}`"
        if self.choices is not None:
            return " | ".join(self.choices)
        if self.kind == "text":
            return f"printable, 1-{L.MAX_TEXT_CHARS} characters"
        if self.kind in ("point", "points", "polygon", "polygons"):
            return f"coordinates in {L.COORDINATE}"
        return ""


@dataclass(frozen=True)
class TableSchema:
    """A TOML table: its fields, and where it sits (``parent``; ``array`` for ``[[...]]``)."""

    name: str
    doc: str
    fields: tuple[Field, ...]
    parent: str | None = None
    array: bool = False
    required: bool = False
    missing: str | None = None  # the message when a required table is absent
    label: str | None = None  # messages inside a table with a string name say "<label> '<name>': ..."

    def keys(self) -> dict[str, Field]:
        own = {f.name: f for f in self.fields}
        for child in SCHEMAS.values():
            if child.parent == self.name:
                own[child.name] = Field(child.name, "tables" if child.array else "table", child.doc,
                                        required=child.required, table=child.name, missing=child.missing)
        return own


SCHEMAS: dict[str, TableSchema] = {}


def declare(schema: TableSchema) -> TableSchema:
    """Register a table (a new table of the study format is this one call)."""
    SCHEMAS[schema.name] = schema
    return schema


# --- kinds: each checks a value of its field and fails on one line ------------------------------

def _number(t: Table, f: Field, value) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        t.fail(f.name, f"must be a number{' (an integer)' if f.range and f.range.integer else ''}, got {show(value)}")
    if f.range is not None:
        t.number(f.name, f.range, value=value)


def _string(t: Table, f: Field, value) -> None:
    if not isinstance(value, str):
        t.fail(f.name, f"must be a string, got {show(value)}")
    if f.choices is not None and value not in f.choices:
        t.fail(f.name, f"unknown {f.noun} {value!r}; known: {', '.join(f.choices)}")
    if f.pattern is not None and not value.strip():
        t.fail(f.name, "must not be empty")
    if f.pattern is not None and not f.pattern.fullmatch(value):
        used = "it names the report folder" if f.noun == "report folder" else "it is written into labels and file names"
        t.fail(f.name, f"{show(value)} is not a valid name: it must match {f.pattern.pattern} ({used})")


def text_problem(value: str) -> str | None:
    """Why ``value`` is not one printable line of at most MAX_TEXT_CHARS characters (None when it is)."""
    if not value.strip():
        return "must not be empty"
    if len(value) > L.MAX_TEXT_CHARS:
        return f"{len(value)} characters, more than the limit of {L.MAX_TEXT_CHARS}"
    bad = next((c for c in value if unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp", "Cs", "Co", "Cn")), None)
    if bad is not None:
        return f"contains the control character U+{ord(bad):04X} at position {value.index(bad)}: one printable line"
    return None


def _text(t: Table, f: Field, value) -> None:
    _string(t, f, value)
    problem = text_problem(value)
    if problem:
        t.fail(f.name, problem)


def _boolean(t: Table, f: Field, value) -> None:
    if not isinstance(value, bool):
        t.fail(f.name, f"must be true or false (unquoted), got {show(value)}")


def _array(t: Table, f: Field, value) -> list:
    if not isinstance(value, list):
        t.fail(f.name, f"must be an array [...], got {show(value)}")
    return value


def _strings(t: Table, f: Field, value) -> None:
    for i, item in enumerate(_array(t, f, value)):
        _string(t, Field(f"{f.name}[{i}]", "string", "", choices=f.choices, pattern=f.pattern, noun=f.noun), item)
        if item in value[:i]:
            t.fail(f"{f.name}[{i}]", f"{item!r} is listed twice")


def _kinds(t: Table, f: Field, value) -> None:
    if isinstance(value, str):
        value = [value]
    if not value:
        t.fail(f.name, f"a non-empty list of robot kinds ({', '.join(ROBOT_KINDS)}), got []")
    _strings(t, f, value)


def _point(t: Table, f: Field, value) -> None:
    if not (isinstance(value, list) and len(value) == 2):
        t.fail(f.name, f"a point is [x_m, y_m], got {show(value)}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            t.fail(f.name, f"a point is [x_m, y_m] of finite numbers, got {show(value)}")
        problem = L.COORDINATE.problem(v)
        if problem:
            t.fail(f.name, f"coordinate {problem}")


def _points(t: Table, f: Field, value) -> None:
    for i, p in enumerate(_array(t, f, value)):
        _point(t, Field(f"{f.name}[{i}]", "point", ""), p)


def _polygon(t: Table, f: Field, value) -> None:
    _points(t, f, value)
    if len(value) < 3:
        t.fail(f.name, f"{'is empty: ' if not value else ''}a polygon needs at least 3 points [[x, y], ...], "
               f"got {len(value)}")


def _polygons(t: Table, f: Field, value) -> None:
    for i, ring in enumerate(_array(t, f, value)):
        _polygon(t, Field(f"{f.name}[{i}]", "polygon", ""), ring)


def _counts(t: Table, f: Field, value) -> None:
    table = _table_value(t, f, value)
    for name, n in table.data.items():
        _string(table, Field(name, "string", "", pattern=L.TYPE_NAME), name)
        _number(table, Field(name, "integer", "", range=f.range), n)


def _names(t: Table, f: Field, value) -> None:
    table = _table_value(t, f, value)
    for name, v in table.data.items():
        _string(table, Field(name, "string", "", pattern=L.TYPE_NAME), name)
        _string(table, Field(name, "string", "", pattern=f.pattern), v)


def _path(t: Table, f: Field, value) -> None:
    _string(t, f, value)
    if not value.strip():
        t.fail(f.name, "empty path")
    if "\x00" in value:
        t.fail(f.name, "a path has no NUL character")


def _interval(t: Table, f: Field, value) -> None:
    if not (isinstance(value, list) and len(value) == 2):
        t.fail(f.name, f"a range is [low, high], got {show(value)}")
    for v in value:
        _number(t, Field(f.name, "number", "", range=f.range), v)
    if value[0] > value[1]:
        t.fail(f.name, f"low {value[0]:g} above high {value[1]:g}")


def _number_table(t: Table, f: Field, value) -> None:
    table = _table_value(t, f, value)
    for name, v in table.data.items():
        _number(table, Field(name, "integer" if f.range and f.range.integer else "number", "", range=f.range), v)


def _table_value(t: Table, f: Field, value) -> Table:
    if not isinstance(value, dict):
        t.fail(f.name, f"must be a table (e.g. {f.name} = {{ key = value }}), got {show(value)}")
    return Table(t.path, f"{t.key}.{f.name}" if t.key else f.name, value)


def _schema_of(f: Field) -> TableSchema:
    """The schema of a field of kind "table" or "tables" (each names its table)."""
    if f.table is None:
        raise TypeError(f"field {f.name!r} of kind {f.kind!r} names no table schema")
    return SCHEMAS[f.table]


def _table(t: Table, f: Field, value) -> None:
    check_table(_table_value(t, f, value), _schema_of(f))


def _tables(t: Table, f: Field, value) -> None:
    schema = _schema_of(f)
    for sub in t.tables(f.name):
        name = sub.data.get("name")
        if schema.label and isinstance(name, str):
            sub = Table(sub.path, sub.key, sub.data, f"{schema.label} {name!r}")
        check_table(sub, schema)


KINDS: dict[str, tuple[str, Callable]] = {  # kind -> (as documented, checker)
    "number": ("number", _number), "integer": ("integer", _number), "string": ("string", _string),
    "interval": ("[low, high]", _interval), "numbers": ("table name -> number", _number_table),
    "name": ("name", _string), "text": ("text", _text), "boolean": ("true / false", _boolean),
    "strings": ("array of strings", _strings), "kinds": ("robot kind or array of them", _kinds),
    "point": ("[x_m, y_m]", _point), "points": ("array of [x_m, y_m]", _points),
    "polygon": ("array of >= 3 [x_m, y_m]", _polygon), "polygons": ("array of polygons", _polygons),
    "counts": ("table robot type -> integer", _counts), "names": ("table robot type -> name", _names),
    "path": ("file path", _path), "table": ("table", _table), "tables": ("array of tables", _tables),
}


def check_table(t: Table, schema: TableSchema) -> None:
    """Every key of ``t`` known, every required key present, every value of its kind and range."""
    fields = schema.keys()
    t.check_keys(fields)
    for f in fields.values():
        if f.name in t.data:
            KINDS[f.kind][1](t, f, t.data[f.name])
        elif f.required:
            t.fail(f.name, f.missing or f"missing: {KINDS[f.kind][0]} is required here")


def check_study(top: Table) -> None:
    """The whole study document against the schema (before any parsing)."""
    check_table(top, SCHEMAS["study"])


# --- the study format ----------------------------------------------------------------------------

_PLANNERS = tuple(PLANNER_MODULES)
_FLEET_FIELDS = (
    Field("types", "strings", "robot types of the design space (default: every type the limits name)",
          pattern=L.TYPE_NAME),
    Field("max_per_type", "counts", "most robots of each type", range=L.ROBOT_COUNT),
    Field("max_total", "integer", "most robots in a fleet", range=L.FLEET_TOTAL),
    Field("fixed_actuation", "names", "one actuation variant per robot type", pattern=L.MODULE_NAME),
    Field("fixed_planner", "string", "one planner for every design", choices=_PLANNERS, noun="planner"),
    Field("homogeneous", "boolean", "one robot type per fleet"),
)

declare(TableSchema("study", "the file's top level", (
    Field("name", "name", "study name (its report folder; default: the file name)", pattern=L.STUDY_NAME,
          noun="report folder"),
    Field("title", "text", "report title"),
    Field("planners", "strings", "planners to simulate", choices=_PLANNERS, noun="planner"),
)))
declare(TableSchema("maps", "one map: a rectangle, a polygon or a GeoJSON file", (
    Field("name", "name", "map name", pattern=L.MAP_NAME, required=True),
    Field("width_m", "number", "rectangle width", range=L.MAP_SIDE),
    Field("height_m", "number", "rectangle height", range=L.MAP_SIDE),
    Field("boundary", "polygon", "simple polygon (its bounding box's sides in the width_m range)"),
    Field("holes", "polygons", "areas needing no coverage, inside the boundary"),
    Field("starts", "points", "depots: robots start there"),
    Field("geojson", "path", "GeoJSON file (WGS84 longitude/latitude, a projected CRS or metres), inside the "
          "study file's folder (or --geojson-dir)"),
    Field("kml", "path", "KML file (WGS84), inside the study file's folder (or --geojson-dir)"),
    Field("crs", "string", "local metric CRS of a geojson or kml area (default: its UTM zone), e.g. EPSG:32632"),
    Field("targets", "points", "hidden targets, in the free area"),
    Field("n_targets", "integer", "targets drawn uniformly in the free area", range=L.TARGET_COUNT),
    Field("target_seed", "integer", "seed of those draws", range=L.SEED),
), parent="study", array=True, required=True, missing="no [[maps]] defined", label="map"))
declare(TableSchema("no_go", "a no-go zone of a map", (
    Field("polygon", "polygon", "the zone", required=True),
    Field("blocks", "kinds", "robot kinds that may not enter", choices=ROBOT_KINDS, required=True,
          noun="robot kind", missing="a no-go zone needs blocks (robot kinds that may not enter)"),
), parent="maps", array=True))
declare(TableSchema("fleet", "the main design space", _FLEET_FIELDS, parent="study", required=True,
                    missing="no [fleet] table: the design space needs limits, e.g. [fleet] with max_per_type = "
                            "{ aerial_m = 3, aerial_l = 3, ground = 3 } and/or max_total = 9"))
declare(TableSchema("tasks", "one front per task", (
    Field("name", "text", "task name"),
    Field("risk", "number", "meet the task in at least this fraction of the sampled missions", range=U.RISK),
    Field("tolerate_failures", "integer", "still meet the task when any this many robots fail (with replanning)",
          range=U.TOLERATE),
    Field("launch_and_return", "boolean", "time and energy include the climb, the return to the start and the descent"),
), parent="study", array=True, required=True, missing="no [[tasks]] defined"))
declare(TableSchema("requirements", "what one deployment on one map must achieve", (
    Field("map", "string", "a map name", required=True),
    Field("coverage", "number", "covered fraction of the free area", range=L.FRACTION),
    Field("detect_k", "integer", "targets to detect (at most the map's)", range=L.DETECT_K),
    Field("detect_delta", "number", "probability of detecting them (below 1)", range=L.FRACTION),
), parent="tasks", array=True, required=True, missing="a task needs at least one requirement"))
declare(TableSchema("comparisons", "constrained fronts on the same tables ([fleet] keys override)", (
    Field("name", "text", "comparison name"), *_FLEET_FIELDS,
), parent="study", array=True))
declare(TableSchema("simulation", "simulation settings", (
    Field("cell_m", "number", "coverage raster cell", range=L.CELL),
    Field("dt_s", "number", "exposure time grid", range=L.DT),
    Field("ds_m", "number", "path sampling step", range=L.DS),
    Field("seed", "integer", "planner seed", range=L.SEED),
), parent="study"))
declare(TableSchema("launch", "launch and return legs of the tasks with launch_and_return", (
    Field("altitude_m", "number", "aerial robots climb to it at their start and descend from it at the end",
          range=L.ALTITUDE),
    Field("climb_rate_mps", "number", "vertical speed of the climb and the descent", range=L.CLIMB_RATE),
), parent="study"))
declare(TableSchema("uncertainty", "sampled missions around every run (robust co-design)", (
    Field("scenarios", "integer", "missions sampled per run (0: the deterministic run only)", range=U.SCENARIOS),
    Field("seed", "integer", "seed of the sampling", range=U.SEED),
    Field("start_jitter_m", "number", "starts displaced uniformly within this radius", range=U.JITTER),
    Field("resample_targets", "boolean", "maps with targets: new placements per mission"),
    Field("replan", "boolean", "after a dropout the survivors re-plan the uncovered remainder"),
), parent="study"))
for _name, _doc in (("speed_factor", "speed factor per robot, uniform in [low, high] (wind, terrain)"),
                    ("power_factor", "power draw factor per robot at the same speed")):
    declare(TableSchema(_name, _doc, tuple(Field(k, "interval", f"{k} robots", range=U.FACTOR) for k in ROBOT_KINDS),
                        parent="uncertainty"))
declare(TableSchema("dropout_per_hour", "rate at which a robot stops at a random time", tuple(
    Field(k, "number", f"{k} robots", range=U.DROPOUT) for k in ROBOT_KINDS), parent="uncertainty"))
_SIDE = C.RANGES
declare(TableSchema("constraints", "side constraints on the whole fleet (milpdesign.model.side_constraints)", (
    Field("same_battery_technology", "boolean", "one battery technology for the whole fleet"),
    Field("max_battery_wh", "numbers", "per battery, by technology (e.g. LiPo = 100)", range=_SIDE["max_battery_wh"]),
    Field("max_battery_kg", "number", "per battery", range=_SIDE["max_battery_kg"]),
    Field("max_fleet_mass_kg", "number", "all robots with their batteries", range=_SIDE["max_fleet_mass_kg"]),
    Field("max_total_battery_wh", "number", "battery energy on site", range=_SIDE["max_total_battery_wh"]),
    Field("max_robot_types", "integer", "distinct robot types in a fleet", range=_SIDE["max_robot_types"]),
    Field("min_robots", "numbers", "at least this many robots of a type or kind", range=_SIDE["min_robots"]),
    Field("stock", "numbers", "at most this many robots of a type and variant (\"aerial_m V2\" = 2)",
          range=_SIDE["stock"]),
), parent="study"))
declare(TableSchema("linear", "a linear combination of robot counts within bounds", (
    Field("counts", "numbers", "coefficient per robot type, kind or \"type variant\"", range=_SIDE["coefficient"],
          required=True),
    Field("min", "number", "lower bound", range=_SIDE["bound"]),
    Field("max", "number", "upper bound", range=_SIDE["bound"]),
), parent="constraints", array=True))


# --- docs/limits.md ------------------------------------------------------------------------------

def _path_of(schema: TableSchema) -> str:
    parts = []
    s = schema
    while s.parent is not None:
        parts.append(s.name)
        s = SCHEMAS[s.parent]
    return ".".join(reversed(parts))


def limits_markdown() -> str:
    """``docs/limits.md``: every study-file key, catalog column and size limit, from the schema
    and :mod:`milpdesign.model.limits` (tests/cli/test_hostile_inputs.py checks the committed file)."""
    from milpdesign.model.catalog import catalog_columns

    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    lines = ["# Input limits", "",
             ("Generated by `milpdesign.model.schema.limits_markdown()` from the schema the checks use; do not "
             "edit by hand. A value outside a rule is one line naming the file, key (or row) and field, exit 2."),
             "", "## Study files (TOML)", ""]
    for schema in SCHEMAS.values():
        where = _path_of(schema)
        title = "top level" if schema.parent is None else f"[[{where}]]" if schema.array else f"[{where}]"
        lines += [f"### {title}: {schema.doc}", "", "| key | type | rule | meaning |", "| --- | --- | --- | --- |"]
        for f in schema.keys().values():
            rule = f.rule() + (" (required)" if f.required else "")
            lines.append(f"| `{f.name}` | {cell(KINDS[f.kind][0])} | {cell(rule)} | {cell(f.doc)} |")
        lines.append("")
    lines += ["## Catalogs (CSV)", "", "| file | column | rule |", "| --- | --- | --- |"]
    lines += [f"| {file} | `{column}` | {cell(rule)} |" for file, column, rule in catalog_columns()]
    lines += ["", "## Size budget and files", "",
              "Size limits are checked before any work starts; `--force` lifts those marked so.", "",
              "| what | limit | `--force` | why |", "| --- | --- | --- | --- |"]
    lines += [f"| {x.what} | {x.value} | {'yes' if x.forceable else 'no'} | {x.why} |" for x in L.SIZE_LIMITS]
    lines += ["", "## Command options", "", "| option | rule | `--force` | why |", "| --- | --- | --- | --- |"]
    lines += [f"| {x.what} | {cell(x.value)} | {'yes' if x.forceable else 'no'} | {x.why} |" for x in L.OPTION_LIMITS]
    lines += ["", "## Rules between values", "", *(f"- {rule}" for rule in L.RULES)]
    return "\n".join(lines) + "\n"

