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
map may give ``geojson = "area.geojson"`` (relative to the study file): a FeatureCollection (or
one Feature or geometry) in metres, whose Polygon (or one-part MultiPolygon) features without a
``no_go`` property form the area (exterior = boundary, interiors = holes); features whose
properties hold ``"no_go": ["ground"]`` (a list of kinds) are no-go zones; Point features with
``"depot": true`` are depots. ``kml = "area.kml"`` gives the same in KML. Longitude/latitude
(GeoJSON's and KML's WGS84) is projected to a local metric CRS, the map's ``crs = "EPSG:32632"``
or else the area's UTM zone, and the map keeps that origin (``MapSpec.origin``) so outputs can be
written back in longitude/latitude: :mod:`milpdesign.model.georef` (which CRS a file is in, the
refused cases, the KML folders that mark no-go zones and depots). Coordinates are then shifted so
that the area's bounding box starts at (0, 0) (projected coordinates such as UTM would otherwise
make the coverage raster start hundreds of kilometres away).

Targets (``targets`` or ``n_targets`` + ``target_seed``) must lie in, or are drawn uniformly
from, the free area (boundary minus holes). Every check fails with one line naming the map and
the field (:class:`~milpdesign.model.errors.InputError`).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.validation import explain_validity

from simulation.geometry import boundary_polygon, coverable_area, free_area
from simulation.model import ROBOT_KINDS, MapOrigin, MapSpec, NoGoZone

from milpdesign.model import georef
from milpdesign.model.errors import InputError

AREA_FILE_KEYS = ("geojson", "kml")
POLYGON_KEYS = {"boundary", "holes", "starts", "no_go", *AREA_FILE_KEYS}
MAP_KEYS = {"name", "width_m", "height_m", "targets", "n_targets", "target_seed", "crs"} | POLYGON_KEYS


def is_polygon_map(raw: dict) -> bool:
    """Whether a ``[[maps]]`` table uses any polygon-map key (else it is the plain rectangle)."""
    return any(k in raw for k in POLYGON_KEYS)


class _Where:
    """Builds one-line errors naming the study file, the map and the field."""

    def __init__(self, path, where: str, name: str):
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
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts = pts[:-1]  # a closed ring repeats its first point
    if len(pts) < 3:
        raise w.error(field, f"{what} needs at least 3 distinct points, got {len(pts)}")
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
    if not isinstance(value, list) or not value:
        raise w.error(field, f"blocks is a non-empty list of robot kinds ({', '.join(ROBOT_KINDS)}), got {value!r}")
    for kind in value:
        if kind not in ROBOT_KINDS:
            raise w.error(field, f"unknown robot kind {kind!r} in blocks; expected one of {', '.join(ROBOT_KINDS)}")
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


def _from_geojson(w: _Where, study_path, raw: dict, key: str) -> tuple:
    """(boundary, holes, zones, starts, origin) of the area file at ``raw[key]`` (GeoJSON or KML),
    in local metres (milpdesign.model.georef) shifted so the area's bounding box starts at (0, 0)."""
    ref = raw[key]
    if not isinstance(ref, str):
        raise w.error(key, f"{key} is a file path, got {ref!r}")
    file = Path(study_path).parent / ref
    try:
        text = file.read_text(encoding="utf-8-sig")
        data = georef.kml_to_geojson(text) if key == "kml" else json.loads(text)
    except OSError as exc:
        raise w.error(key, f"cannot read {file}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise w.error(key, f"{file} is not valid JSON: {exc}") from None
    except georef.GeorefError as exc:
        raise w.error(key, f"{file}: {exc}") from None
    if not isinstance(data, dict) or "type" not in data:
        raise w.error(key, f"{file} is not a GeoJSON object")
    try:
        data, crs = georef.project_geojson(data, raw.get("crs"))
    except georef.GeorefError as exc:
        raise w.error(exc.field or key, f"{file}: {exc}") from None
    if data["type"] == "FeatureCollection":
        features = data.get("features", [])
    elif data["type"] == "Feature":
        features = [data]
    else:
        features = [{"type": "Feature", "geometry": data, "properties": {}}]
    areas, zones, starts = [], [], []
    for i, feature in enumerate(features):
        where = f"{key} feature {i}"
        try:
            geometry = shapely.geometry.shape(feature["geometry"])
        except Exception as exc:  # shapely raises several types on malformed geometry
            raise w.error(key, f"{file}: {where} has invalid geometry ({exc})") from None
        props = feature.get("properties") or {}
        if geometry.geom_type == "Point":
            if props.get("depot"):
                starts.append((geometry.x, geometry.y))
            continue
        if geometry.geom_type == "MultiPolygon" and len(geometry.geoms) == 1:
            geometry = geometry.geoms[0]
        if geometry.geom_type != "Polygon":
            raise w.error(key, f"{file}: {where} must be a Polygon (or one-part MultiPolygon), "
                          f"got {geometry.geom_type} with {len(getattr(geometry, 'geoms', [0]))} parts")
        if "no_go" in props:
            zones.append((geometry, props["no_go"], i))
        else:
            areas.append(geometry)
    if len(areas) != 1:
        raise w.error(key, f"{file}: need exactly one area polygon (a feature without no_go), got {len(areas)}")
    area = areas[0]
    x0, y0 = area.bounds[:2]

    def shift(coords):
        return [[x - x0, y - y0] for x, y in list(coords)[:-1]]

    boundary = _ring(w, shift(area.exterior.coords), key, "boundary")
    holes = tuple(_ring(w, shift(r.coords), key, f"hole {k}") for k, r in enumerate(area.interiors))
    zone_specs = tuple(NoGoZone(_ring(w, shift(g.exterior.coords), key, f"no-go zone (feature {i})"),
                                _blocks(w, blocks, f"{key}.features[{i}].no_go")) for g, blocks, i in zones)
    origin = None if crs is None else MapOrigin(crs, float(x0), float(y0))
    return boundary, holes, zone_specs, tuple((x - x0, y - y0) for x, y in starts), origin


def _check_geometry(w: _Where, world: MapSpec, area_key: str | None) -> None:
    field = (lambda f: area_key) if area_key else (lambda f: f)
    outer = boundary_polygon(world)
    min_x, min_y = outer.bounds[:2]
    if min_x < 0 or min_y < 0:
        raise w.error(field("boundary"), f"coordinates must be >= 0 m, got a corner at ({min_x:g}, {min_y:g})")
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
    # Uniform in the free area: rejection from its bounding box, batch by batch, in draw order.
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = area.bounds
    shapely.prepare(area)
    out = np.empty((0, 2))
    while len(out) < n:
        batch = rng.uniform((x0, y0), (x1, y1), size=(max(n, 16), 2))
        out = np.vstack([out, batch[shapely.intersects_xy(area, batch[:, 0], batch[:, 1])]])
    return tuple((float(x), float(y)) for x, y in out[:n])


def parse_polygon_map(path, raw: dict, where: str) -> MapSpec:
    """A ``[[maps]]`` table with polygon keys as a validated MapSpec (see the module docstring).

    The map's box is ``[0, max x] x [0, max y]`` of its boundary (the evaluator's raster and the
    planners' grids span it). Raises InputError naming the map and the field.
    """
    name = str(raw.get("name", ""))
    w = _Where(path, where, name)
    if not name:
        raise w.error("name", "map needs a name")
    bad = set(raw) - MAP_KEYS
    if bad:
        raise w.error(sorted(bad)[0], f"unknown key; expected one of {', '.join(sorted(MAP_KEYS))}")
    has_rect = "width_m" in raw or "height_m" in raw
    files = [k for k in AREA_FILE_KEYS if k in raw]
    area_key = files[0] if files else None
    if len(files) > 1:
        raise w.error(files[1], "give geojson or kml, not both")
    if area_key and (set(raw) & {"boundary", "holes", "no_go", "starts"} or has_rect):
        raise w.error(area_key, f"give {area_key} or boundary/holes/no_go/starts/width_m/height_m, not both")
    if "crs" in raw and not area_key:
        raise w.error("crs", "crs names the local CRS of a geojson or kml area; TOML coordinates are plain metres")
    if "boundary" in raw and has_rect:
        raise w.error("boundary", "give either boundary or width_m/height_m, not both")
    origin = None
    if area_key:
        boundary, holes, zones, starts, origin = _from_geojson(w, path, raw, area_key)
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
