"""Polygon maps in study files: boundary, holes, no-go zones and depots, from TOML or GeoJSON.

TOML form (coordinates in metres, every coordinate >= 0)::

    [[maps]]
    name = "harbour"
    boundary = [[0, 0], [600, 0], [600, 300], [300, 300], [300, 500], [0, 500]]   # simple polygon
    holes = [[[100, 100], [180, 100], [180, 160], [100, 160]]]   # need no coverage
    starts = [[10, 10]]                                           # depot(s): robots start there
    [[maps.no_go]]
    polygon = [[400, 50], [500, 50], [500, 150], [400, 150]]
    blocks = ["ground"]                                           # kinds that may not enter

A rectangle (``width_m``, ``height_m``) may also carry ``starts``, ``holes`` and ``no_go``; it is
then the boundary ``[0, W] x [0, H]``. Instead of ``boundary``/``holes``/``no_go``/``starts``, a
map may give ``geojson = "area.geojson"`` (relative to the study file, and resolving, symbolic links
followed, inside its folder or the folder named by ``--geojson-dir``): a FeatureCollection (or
one Feature or geometry) in metres, whose Polygon (or one-part MultiPolygon) features without a
``no_go`` property form the area (exterior = boundary, interiors = holes; every position [x, y]
or [x, y, z], every ring closed as RFC 7946 and KML 2.2 require); features whose
properties hold ``"no_go": ["ground"]`` (a list of kinds) are no-go zones; Point features with
``"depot": true`` are depots. ``kml = "area.kml"`` gives the same in KML (the same folder rule).
Longitude/latitude (GeoJSON's and KML's WGS84) is projected to a local metric CRS, the map's
``crs = "EPSG:32632"`` or else the area's UTM zone, and the map keeps that origin
(``MapSpec.origin``) so outputs can be written back in longitude/latitude:
:mod:`milpdesign.model.georef` (which CRS a file is in, the refused cases, the KML folders that
mark no-go zones and depots). Coordinates are then shifted so that the area's bounding box starts
at (0, 0) (projected coordinates such as UTM would otherwise make the coverage raster start
hundreds of kilometres away).

Targets (``targets`` or ``n_targets`` + ``target_seed``) must lie in, or are drawn uniformly
from, the free area (boundary minus holes): :func:`draw_targets`, which cannot loop. Types, ranges
and keys are the schema's (:mod:`milpdesign.model.schema`, for TOML maps; GeoJSON structures are
checked here), so every coordinate lies in ``[0, 100 km]`` and each side of the map's bounding box
in the rectangle's ``[1 m, 100 km]`` on every path; a ring whose points lie on one line is refused
(:func:`milpdesign.model.georef.flat_ring`), and ``crs`` is refused on a map without an area file.
Every check fails with one line naming the map and the field (:class:`~milpdesign.model.errors.InputError`).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.validation import explain_validity

from simulation.geometry import boundary_polygon, coverable_area, free_area
from simulation.model import ROBOT_KINDS, MapOrigin, MapSpec, NoGoZone

from milpdesign.model import georef
from milpdesign.model.errors import InputError
from milpdesign.model.limits import COORDINATE, MAP_SIDE, MAX_GEOJSON_BYTES, MAX_TARGETS
from milpdesign.model.schema import SCHEMAS, check_table
from milpdesign.model.validation import Table, read_text, show

AREA_FILE_KEYS = ("geojson", "kml")  # an area file: GeoJSON or KML (milpdesign.model.georef)
# crs belongs to an area file, and parse_polygon_map is where a crs without one is refused
POLYGON_KEYS = {"boundary", "holes", "starts", "no_go", "crs", *AREA_FILE_KEYS}
# Bounding-box rejection draws kept for the first batches (the draws of earlier versions, so the
# run keys of stored polygon maps stay put); whatever is still missing comes from the triangulation.
REJECTION_BATCHES = 8


def is_polygon_map(raw: dict) -> bool:
    """Whether a ``[[maps]]`` table uses any polygon-map key (else it is the plain rectangle)."""
    return any(k in raw for k in POLYGON_KEYS)


class _Where:
    """Builds one-line errors naming the study file, the map and the field."""

    def __init__(self, path: Path | str, where: str | None, name: str):
        self.path, self.where, self.name = path, where, name

    def error(self, field: str, message: str) -> InputError:
        return InputError(self.path, f"map {self.name!r}: {message}", key=self.where, field=field)


def _point(w: _Where, value, field: str) -> tuple[float, float]:
    if not (isinstance(value, (list, tuple)) and len(value) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise w.error(field, f"a point is [x, y] in metres, got {value!r}")
    return float(value[0]), float(value[1])


def _ring(w: _Where, value, field: str, what: str) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, (list, tuple)) or len(value) == 0:
        raise w.error(field, f"{what} is empty")
    pts = [_point(w, p, f"{field}[{i}]") for i, p in enumerate(value)]
    for x, y in pts:
        problem = COORDINATE.problem(x) or COORDINATE.problem(y)
        if problem:
            raise w.error(field, f"{what}: coordinate {problem} (at ({x:g}, {y:g}))")
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts = pts[:-1]  # a closed ring repeats its first point
    distinct = len(set(pts))
    if distinct < 3:
        raise w.error(field, f"{what} needs at least 3 distinct points, got {distinct}")
    if georef.flat_ring(pts):  # shapely would call it a self-intersection
        raise w.error(field, f"{what} has no area (its points lie on one line)")
    polygon = Polygon(pts)
    if not polygon.is_valid:
        reason = explain_validity(polygon)
        if "Self-intersection" in reason:
            raise w.error(field, f"{what} intersects itself ({reason})")
        raise w.error(field, f"{what} is not a simple polygon ({reason})")
    if polygon.area <= 0:
        raise w.error(field, f"{what} has no area")
    return tuple(pts)


def _blocks(w: _Where, value, field: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(k, str) for k in value):
        raise w.error(field, f"blocks is a non-empty list of robot kinds ({', '.join(ROBOT_KINDS)}), got {value!r}")
    for kind in value:
        if kind not in ROBOT_KINDS:
            raise w.error(field, f"unknown robot kind {kind!r} in blocks; expected one of {', '.join(ROBOT_KINDS)}")
        if value.count(kind) > 1:
            raise w.error(field, f"robot kind {kind!r} is listed twice in blocks")
    return tuple(k for k in ROBOT_KINDS if k in value)


def _from_toml(w: _Where, raw: dict):
    holes = tuple(_ring(w, h, f"holes[{i}]", f"hole {i}") for i, h in enumerate(raw.get("holes", [])))
    zones = []
    for i, z in enumerate(raw.get("no_go", [])):
        if not isinstance(z, dict):
            raise w.error(f"no_go[{i}]", "a no-go zone is a table with polygon and blocks")
        bad = set(z) - {"polygon", "blocks"}
        if bad:
            raise w.error(f"no_go[{i}].{sorted(bad)[0]}", "unknown key; expected polygon, blocks")
        if "blocks" not in z:
            raise w.error(f"no_go[{i}].blocks", "a no-go zone needs blocks (robot kinds that may not enter)")
        zones.append(NoGoZone(_ring(w, z.get("polygon"), f"no_go[{i}].polygon", f"no-go zone {i}"),
                              _blocks(w, z["blocks"], f"no_go[{i}].blocks")))
    starts = tuple(_point(w, s, f"starts[{i}]") for i, s in enumerate(raw.get("starts", [])))
    return holes, tuple(zones), starts


def geojson_file(w: _Where, study_path: Path | str, ref: str, geojson_dir: Path | None, key: str = "geojson") -> Path:
    """The GeoJSON (or KML: ``key``) file ``ref`` names, relative to the study file's folder; it must
    resolve (symbolic links followed) inside that folder, or inside ``geojson_dir`` when given."""
    folder = Path(study_path).parent
    root = (Path(geojson_dir) if geojson_dir is not None else folder).resolve()
    file = folder / ref
    try:
        resolved = file.resolve()
    except (OSError, RuntimeError) as exc:  # a symlink loop
        raise w.error(key, f"cannot resolve {file}: {exc}") from None
    if not resolved.is_relative_to(root):
        where = "the --geojson-dir folder" if geojson_dir is not None else "the study file's folder"
        raise w.error(key, f"{ref!r} resolves to {resolved}, outside {where} {root}: move the file there, or "
                      "name its folder with --geojson-dir")
    return resolved


def area_file_key(raw: dict) -> str | None:
    """``"geojson"`` or ``"kml"``: the key naming a ``[[maps]]`` table's area file (None: none)."""
    return next((k for k in AREA_FILE_KEYS if k in raw), None)


def geojson_source(study_path: Path | str, raw: dict, geojson_dir: Path | None = None) -> Path:
    """The resolved area file of a (valid) ``[[maps]]`` table with a ``geojson`` or ``kml`` key."""
    key = area_file_key(raw)
    if key is None:
        raise ValueError(f"map {raw.get('name')!r} has no geojson or kml key")
    return geojson_file(_Where(study_path, "maps", str(raw.get("name", ""))), study_path, raw[key], geojson_dir, key)


def _geojson_polygon(w: _Where, file: Path, where: str, geometry: object, key: str = "geojson") -> BaseGeometry:
    """A shapely geometry of a GeoJSON geometry object, every coordinate a finite number."""
    if not isinstance(geometry, dict) or not isinstance(geometry.get("type"), str):
        raise w.error(key, f"{file}: {where} has no geometry object, got {show(geometry)}")

    def finite(value, depth=0):
        if depth > 4:
            return False
        if isinstance(value, list):
            return all(finite(v, depth + 1) for v in value)
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)

    if "coordinates" in geometry and not (isinstance(geometry["coordinates"], list)
                                          and finite(geometry["coordinates"])):
        raise w.error(key, f"{file}: {where} coordinates must be nested arrays of finite numbers")
    for position in georef.positions(geometry.get("coordinates")):
        if len(position) not in (2, 3):
            raise w.error(key, f"{file}: {where} has the position {show(position)}: a position is [x, y] "
                          "or [x, y, z]")
    standard = "KML 2.2" if key == "kml" else "RFC 7946"
    for k, ring in georef.polygon_rings(geometry):
        what = f"{where} ring {k}" + (" (the exterior)" if k == 0 else "")
        if ring and ring[0] != ring[-1]:  # shapely would close it silently; other readers refuse it
            raise w.error(key, f"{file}: {what} is not closed: its last position {show(ring[-1])} must repeat "
                          f"its first {show(ring[0])} ({standard}); add {show(ring[0])} at its end")
        if len(ring) < 4:
            raise w.error(key, f"{file}: {what} has {len(ring)} positions: a closed ring has at least 4 "
                          f"(3 corners and the closing one, {standard})")
    try:
        return shapely.geometry.shape(geometry)
    except Exception as exc:  # shapely raises several types on malformed geometry
        raise w.error(key, f"{file}: {where} has invalid geometry ({type(exc).__name__}: {exc})") from None


def _from_geojson(w: _Where, file: Path, key: str = "geojson", named_crs: str | None = None) -> tuple:
    """(boundary, holes, zones, starts, origin) of the area file (GeoJSON, or KML for ``key`` "kml")
    in local metres (milpdesign.model.georef: projected from longitude/latitude, to ``named_crs``
    when given), shifted so the area's bounding box starts at (0, 0); origin None for plain metres."""
    try:
        text = read_text(file, f"a {'KML' if key == 'kml' else 'GeoJSON'} file", MAX_GEOJSON_BYTES)
        data = georef.kml_to_geojson(text) if key == "kml" else json.loads(text)
    except InputError as exc:
        raise w.error(key, f"cannot read {exc}") from None
    except (json.JSONDecodeError, RecursionError) as exc:
        raise w.error("geojson", f"{file} is not valid JSON: {str(exc) or 'nested too deeply'}") from None
    except georef.GeorefError as exc:
        raise w.error(key, f"{file}: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("type"), str):
        raise w.error("geojson", f"{file} is not a GeoJSON object")
    try:
        data, crs = georef.project_geojson(data, named_crs)
    except georef.GeorefError as exc:
        raise w.error(exc.field or key, f"{file}: {exc}") from None
    if data["type"] == "FeatureCollection":
        features = data.get("features", [])
        if not isinstance(features, list):
            raise w.error(key, f"{file}: features must be an array, got {show(features)}")
    elif data["type"] == "Feature":
        features = [data]
    else:
        features = [{"type": "Feature", "geometry": data, "properties": {}}]
    areas, zones, starts = [], [], []
    for i, feature in enumerate(features):
        where = f"{key} feature {i}"
        if not isinstance(feature, dict):
            raise w.error(key, f"{file}: {where} must be an object, got {show(feature)}")
        props = feature.get("properties") or {}
        if not isinstance(props, dict):
            raise w.error(key, f"{file}: {where} properties must be an object, got {show(props)}")
        geometry = _geojson_polygon(w, file, where, feature.get("geometry"), key)
        if geometry.geom_type == "Point":
            if props.get("depot") is True:
                starts.append((geometry.x, geometry.y))
            continue
        if geometry.geom_type == "MultiPolygon" and len(geometry.geoms) == 1:
            geometry = geometry.geoms[0]
        if geometry.geom_type != "Polygon":
            raise w.error(key, f"{file}: {where} must be a Polygon (or one-part MultiPolygon), "
                          f"got {geometry.geom_type} with {len(getattr(geometry, 'geoms', [0]))} parts")
        if geometry.is_empty:
            raise w.error(key, f"{file}: {where} is an empty polygon")
        if "no_go" in props:
            zones.append((geometry, props["no_go"], i))
        else:
            areas.append(geometry)
    if len(areas) != 1:
        raise w.error(key, f"{file}: need exactly one area polygon (a feature without no_go), got {len(areas)}")
    area = areas[0]
    x0, y0 = area.bounds[:2]

    def shift(coords):
        return [[x - x0, y - y0] for x, y, *_ in list(coords)[:-1]]

    boundary = _ring(w, shift(area.exterior.coords), key, "boundary")
    holes = tuple(_ring(w, shift(r.coords), key, f"hole {k}") for k, r in enumerate(area.interiors))
    zone_specs = tuple(NoGoZone(_ring(w, shift(g.exterior.coords), key, f"no-go zone (feature {i})"),
                                _blocks(w, blocks, f"{key}.features[{i}].no_go")) for g, blocks, i in zones)
    origin = None if crs is None else MapOrigin(crs, float(x0), float(y0))
    return boundary, holes, zone_specs, tuple((x - x0, y - y0) for x, y in starts), origin


def _check_geometry(w: _Where, world: MapSpec, area_key: str | None) -> None:
    field = (lambda f: area_key) if area_key else (lambda f: f)
    outer = boundary_polygon(world)
    min_x, min_y, max_x, max_y = outer.bounds
    if min_x < 0 or min_y < 0:
        raise w.error(field("boundary"), f"coordinates must be >= 0 m, got a corner at ({min_x:g}, {min_y:g})")
    for side, extent in (("width", max_x - min_x), ("height", max_y - min_y)):
        problem = MAP_SIDE.problem(extent, f"{extent:g}")
        if problem:  # the rectangle's rule: a 0.5 m area would give a front at 0 s and 0 Wh
            raise w.error(field("boundary"), f"the area's {side} {problem.replace('must be a number', 'must be')}")
    holes = [Polygon(h) for h in world.holes_xy]
    for i, hole in enumerate(holes):
        if not outer.contains(hole):
            raise w.error(field(f"holes[{i}]"), f"hole {i} is not inside the boundary")
        for j in range(i):
            if hole.intersection(holes[j]).area > 0:
                raise w.error(field(f"holes[{i}]"), f"hole {i} overlaps hole {j}")
    for i, zone in enumerate(world.no_go):
        if Polygon(zone.polygon_xy).intersection(outer).area <= 0:
            raise w.error(field(f"no_go[{i}].polygon"), f"no-go zone {i} lies outside the map")
    area = free_area(world)
    if area.area <= 0:
        raise w.error(field("holes"), "the holes leave no free area")
    zones = [Polygon(z.polygon_xy) for z in world.no_go]
    for i, (x, y) in enumerate(world.starts_xy):
        p = Point(x, y)
        if not area.covers(p):
            raise w.error(field(f"starts[{i}]"), f"depot {i} at ({x:g}, {y:g}) lies outside the free area")
        for k, zone in enumerate(zones):
            if zone.contains(p):
                raise w.error(field(f"starts[{i}]"), f"depot {i} at ({x:g}, {y:g}) lies inside no-go zone {k}")
    for kind in ROBOT_KINDS:
        if coverable_area(world, kind).area <= 0:
            raise w.error(field("no_go"), f"no free area for {kind} robots (the no-go zones cover it all)")


def _targets(w: _Where, world: MapSpec, raw: dict) -> tuple[tuple[float, float], ...]:
    if "targets" in raw and "n_targets" in raw:
        raise w.error("targets", "give either targets or n_targets, not both")
    area = free_area(world)
    if "targets" in raw:
        if not isinstance(raw["targets"], list):
            raise w.error("targets", f"targets is an array of [x, y], got {show(raw['targets'])}")
        if len(raw["targets"]) > MAX_TARGETS:
            raise w.error("targets", f"{len(raw['targets'])} targets, more than the limit of {MAX_TARGETS}")
        out = []
        for i, xy in enumerate(raw["targets"]):
            x, y = _point(w, xy, f"targets[{i}]")
            if not area.covers(Point(x, y)):
                raise w.error(f"targets[{i}]", f"target ({x:g}, {y:g}) lies outside the free area")
            out.append((x, y))
        return tuple(out)
    if "n_targets" not in raw:
        return ()
    n, seed = raw["n_targets"], raw.get("target_seed", 0)
    for key, value in (("n_targets", n), ("target_seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise w.error(key, f"must be a non-negative integer, got {value!r}")
    if n > MAX_TARGETS:
        raise w.error("n_targets", f"{n} targets, more than the limit of {MAX_TARGETS}")
    return tuple((float(x), float(y)) for x, y in draw_targets(area, n, seed))


def draw_targets(area: BaseGeometry, n: int, seed: int) -> np.ndarray:
    """(n, 2) points uniform in ``area`` (a polygon or multipolygon of positive area), in a
    bounded number of steps whatever its shape.

    First up to REJECTION_BATCHES batches of ``max(n, 16)`` uniform draws from the bounding box,
    keeping those inside (the draws of earlier versions: a stored map's targets, hence its run
    keys, stay the same); a thin or sparse area, where rejection would run for ever, gets the rest
    from its constrained Delaunay triangulation: a triangle chosen with probability proportional
    to its area, then a uniform point in it (a reflected pair of uniforms). O(n + V log V).
    """
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = area.bounds
    shapely.prepare(area)
    out = np.empty((0, 2))
    for _ in range(REJECTION_BATCHES):
        if len(out) >= n:
            return out[:n]
        batch = rng.uniform((x0, y0), (x1, y1), size=(max(n, 16), 2))
        out = np.vstack([out, batch[shapely.intersects_xy(area, batch[:, 0], batch[:, 1])]])
    if len(out) >= n:
        return out[:n]
    return np.vstack([out, _triangulation_draws(area, n - len(out), rng)])


def _triangulation_draws(area, n: int, rng: np.random.Generator) -> np.ndarray:
    parts = getattr(area, "geoms", [area])
    triangles = [t for part in parts for t in shapely.constrained_delaunay_triangles(part).geoms]
    corners = np.array([t.exterior.coords[:3] for t in triangles])  # (T, 3, 2)
    areas = np.array([t.area for t in triangles])
    pick = rng.choice(len(triangles), size=n, p=areas / areas.sum())
    u, v = rng.uniform(size=(2, n))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    a, b, c = corners[pick, 0], corners[pick, 1], corners[pick, 2]
    return a + u[:, None] * (b - a) + v[:, None] * (c - a)


def parse_polygon_map(path: Path | str, raw: dict, where: str | None, *, geojson_dir: Path | None = None) -> MapSpec:
    """A ``[[maps]]`` table with polygon keys as a validated MapSpec (see the module docstring).

    The map's box is ``[0, max x] x [0, max y]`` of its boundary (the evaluator's raster and the
    planners' grids span it). ``geojson_dir``: a folder a ``geojson`` file may lie in besides the
    study file's. Raises InputError naming the map and the field.
    """
    name = str(raw.get("name", ""))
    check_table(Table(Path(path), where, raw, f"map {name!r}"), SCHEMAS["maps"])  # keys, kinds, ranges
    w = _Where(path, where, name)
    has_rect = "width_m" in raw or "height_m" in raw
    area_key = area_file_key(raw)
    if "geojson" in raw and "kml" in raw:
        raise w.error("kml", "give geojson or kml, not both")
    if area_key and (set(raw) & {"boundary", "holes", "no_go", "starts"} or has_rect):
        raise w.error(area_key, f"give {area_key} or boundary/holes/no_go/starts/width_m/height_m, not both")
    if "crs" in raw and not area_key:
        raise w.error("crs", "crs names the local CRS of a geojson or kml area; TOML coordinates are plain metres")
    if "boundary" in raw and has_rect:
        raise w.error("boundary", "give either boundary or width_m/height_m, not both")
    origin = None
    if area_key:
        boundary, holes, zones, starts, origin = _from_geojson(
            w, geojson_file(w, path, raw[area_key], geojson_dir, area_key), area_key, raw.get("crs"))
    else:
        holes, zones, starts = _from_toml(w, raw)
        if "boundary" in raw:
            boundary = _ring(w, raw["boundary"], "boundary", "boundary")
        else:
            sides = []
            for key in ("width_m", "height_m"):
                value = raw.get(key)
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                    raise w.error(key, f"must be a positive number, got {value!r}")
                sides.append(float(value))
            boundary = ((0.0, 0.0), (sides[0], 0.0), (sides[0], sides[1]), (0.0, sides[1]))
    width_m = max(x for x, _ in boundary)
    height_m = max(y for _, y in boundary)
    rectangle = "boundary" not in raw and not area_key
    world = MapSpec(name, width_m, height_m, (), () if rectangle and not (holes or zones) else boundary,
                    holes, zones, starts)
    _check_geometry(w, world, area_key)
    return MapSpec(name, width_m, height_m, _targets(w, world, raw), world.boundary_xy, holes, zones, starts,
                   origin)
