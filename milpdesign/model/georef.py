"""Georeferenced areas: GeoJSON and KML in longitude/latitude (or a projected CRS) to map metres, and back.

A study map may give its area as ``geojson = "site.geojson"`` or ``kml = "site.kml"``
(:mod:`milpdesign.model.maps` parses the features; this module decides what their coordinates
mean and projects them). Which coordinate reference system (CRS) a file is in:

- a GeoJSON ``crs`` member (``{"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32632"}}``)
  names it; features or geometries naming another one are refused (mixed CRSs);
- a GeoJSON without one is in WGS84 longitude/latitude when every coordinate lies in
  [-180, 180] x [-90, 90] (the GeoJSON standard, RFC 7946), and in plain metres otherwise (as
  before georeferencing existed: such a map has no origin unless the study names its ``crs``);
- a KML file is always WGS84 longitude/latitude (the KML 2.2 standard).

Geographic coordinates are projected, with pyproj, to a local metric CRS: the one the map names
(``crs = "EPSG:32632"``, which must be projected and in metres) or else the UTM zone of the area
(WGS84 / UTM, EPSG:326zz north of the equator, 327zz south). A file already in a projected metric
CRS stays in it unless the map names another (then it is reprojected). Refused, on one line: a
geographic CRS named as the map's ``crs``, coordinates outside the longitude/latitude range in a
geographic file, an area whose longitudes span two UTM zones with no ``crs`` named (zones are 6
degrees wide; Norway's and Svalbard's exceptions are not applied), an area outside UTM's
latitudes (80 S to 84 N) with no ``crs`` named, a polygon crossing the antimeridian, and a ring
whose points lie on one line in the file's CRS (projected, it would be a sliver of a few square
metres that every run fails on).

The map keeps its origin (:class:`simulation.model.MapOrigin`: the CRS and the offset that moved
the area's bounding box to (0, 0)), so :func:`to_lonlat` writes any map point back in
longitude/latitude and :func:`from_lonlat` goes the other way; the round trip is exact to well
under a millimetre (PROJ's transverse Mercator: at most 4e-9 m, measured at six sites within 0.01 degree).

KML (a real reader of the format: Document / Folder / Placemark with Polygon, MultiGeometry,
Point and ExtendedData): a Polygon placemark outside any no-go folder is the area (outer
boundary, inner boundaries = holes); a placemark inside a Folder named ``no_go: ground`` (or
``no-go: aerial, ground``; the kinds it blocks after the name) or with ExtendedData
``<Data name="no_go"><value>ground</value></Data>`` is a no-go zone; a Point inside a Folder named
``depots`` or with ExtendedData ``depot`` = true is a depot.
"""
from __future__ import annotations

import functools
import re
import xml.etree.ElementTree as ET
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from simulation.model import MapOrigin

if TYPE_CHECKING:
    import pyproj  # imported where used: loading PROJ costs every command that reads no area file

WGS84 = "OGC:CRS84"  # longitude/latitude in that order: the CRS of GeoJSON (RFC 7946) and of KML
UTM_LATITUDES = (-80.0, 84.0)
_NO_GO_FOLDER = re.compile(r"^\s*no[\s_-]?go\b\s*:?\s*(.*)$", re.IGNORECASE)
_DEPOT_FOLDER = re.compile(r"^\s*depots?\s*$", re.IGNORECASE)
_TRUE = {"1", "true", "yes"}


class GeorefError(ValueError):
    """A file whose coordinates cannot be placed (one line; maps.py names the map and the field:
    ``field`` when the map's ``crs`` key is at fault, else the area file's key)."""

    def __init__(self, message: str, field: str | None = None):
        super().__init__(message)
        self.field = field


# --------------------------------------------------------------------------------------------
# CRS and transformations
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=64)
def _crs(name: str):
    import pyproj
    try:
        return pyproj.CRS.from_user_input(name)
    except pyproj.exceptions.CRSError:
        raise GeorefError(f"unknown coordinate reference system {name!r}") from None


@functools.lru_cache(maxsize=64)
def _transformer(source: str, target: str):
    import pyproj
    return pyproj.Transformer.from_crs(_crs(source), _crs(target), always_xy=True)


def _is_metric_projection(crs) -> bool:
    return crs.is_projected and all(a.unit_name in ("metre", "meter") for a in crs.axis_info[:2])


def crs_name(crs: pyproj.CRS) -> str:
    """A short, stable name of a pyproj CRS: ``AUTHORITY:CODE`` when it has one, else its WKT."""
    authority = crs.to_authority()
    return ":".join(authority) if authority else crs.to_wkt()


def utm_zone(lon: float) -> int:
    """The UTM zone number (1..60) of a longitude in degrees: 6-degree bands from 180 W."""
    return min(int((lon + 180.0) // 6.0) + 1, 60)


def utm_crs(lon: float, lat: float) -> str:
    """The WGS84 / UTM CRS of a point: EPSG:326zz north of the equator, EPSG:327zz south."""
    return f"EPSG:{(32600 if lat >= 0 else 32700) + utm_zone(lon)}"


def to_lonlat(origin: MapOrigin, x_m: ArrayLike, y_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Map metres (arrays or scalars) to WGS84 (longitude, latitude) in degrees."""
    x = np.asarray(x_m, float) + origin.x_m
    y = np.asarray(y_m, float) + origin.y_m
    lon, lat = _transformer(origin.crs, WGS84).transform(x, y)
    return np.asarray(lon, float), np.asarray(lat, float)


def from_lonlat(origin: MapOrigin, lon: ArrayLike, lat: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """WGS84 (longitude, latitude) in degrees to map metres: the inverse of :func:`to_lonlat`."""
    x, y = _transformer(WGS84, origin.crs).transform(np.asarray(lon, float), np.asarray(lat, float))
    return np.asarray(x, float) - origin.x_m, np.asarray(y, float) - origin.y_m


# --------------------------------------------------------------------------------------------
# GeoJSON: which CRS, and projection to metres
# --------------------------------------------------------------------------------------------
def _crs_member(obj, where: str) -> str | None:
    """The CRS a (2008-style) GeoJSON ``crs`` member names, or None."""
    member = obj.get("crs") if isinstance(obj, dict) else None
    if member is None:
        return None
    if isinstance(member, str):
        return member
    name = member.get("properties", {}).get("name") if isinstance(member, dict) else None
    if not isinstance(name, str):
        raise GeorefError(f"{where}: crs member must name a CRS ({{\"type\": \"name\", \"properties\": "
                          f"{{\"name\": \"EPSG:32632\"}}}}), got {member!r}")
    return name


def _geometries(data):
    """(where, geometry dict, owner dict) of every geometry, in file order."""
    if data.get("type") == "FeatureCollection":
        features = data.get("features") or []
    elif data.get("type") == "Feature":
        features = [data]
    else:
        features = [{"geometry": data}]
    if not isinstance(features, list):
        return  # malformed: milpdesign.model.maps refuses it with its own message
    for i, feature in enumerate(features):
        geometry = feature.get("geometry") if isinstance(feature, dict) else None
        if isinstance(geometry, dict):
            yield f"feature {i}", geometry, feature


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _positions(coords, out: list) -> None:
    """Append every [x, y(, z)] position of nested GeoJSON coordinates to ``out``."""
    if isinstance(coords, (list, tuple)) and coords and all(isinstance(c, (int, float)) for c in coords):
        out.append(coords)
    elif isinstance(coords, (list, tuple)):
        for c in coords:
            _positions(c, out)


def positions(coords: object) -> list:
    """Every position (an array of numbers) of nested GeoJSON coordinates, in order."""
    out: list = []
    _positions(coords, out)
    return out


def polygon_rings(geometry: dict) -> list[tuple[int, list]]:
    """(index within its polygon, 0 = the exterior; its positions) of every ring of a Polygon or
    MultiPolygon geometry, in order; parts that are not arrays of arrays are skipped."""
    coords = geometry.get("coordinates")
    kind = geometry.get("type")
    polygons = [coords] if kind == "Polygon" else coords if kind == "MultiPolygon" else []
    return [(k, ring) for rings in (polygons if isinstance(polygons, list) else []) if isinstance(rings, list)
            for k, ring in enumerate(rings) if isinstance(ring, list) and all(isinstance(p, list) for p in ring)]


def _rebuild(coords, values):
    """``coords`` with every position replaced by the next (x, y) of iterator ``values``."""
    if isinstance(coords, (list, tuple)) and coords and all(isinstance(c, (int, float)) for c in coords):
        return list(next(values))
    if isinstance(coords, (list, tuple)):
        return [_rebuild(c, values) for c in coords]
    return coords


def _geometry_positions(geometry) -> list:
    out = []
    if geometry.get("type") == "GeometryCollection":
        for g in geometry.get("geometries") or []:
            out += _geometry_positions(g)
    else:
        _positions(geometry.get("coordinates"), out)
    return out


def _source_crs(data, positions: np.ndarray, named: str | None):
    """The file's CRS (pyproj) or None for unreferenced metres; refuses mixed CRSs (a feature or
    geometry naming another CRS than the file, or than other features when the file names none)."""
    declared = _crs_member(data, "the file")
    members = [] if declared is None else [("the file", declared)]
    unnamed = []
    for where, geometry, owner in _geometries(data):
        own = [name for obj in (owner, geometry) if obj is not data
               for name in [_crs_member(obj, where)] if name is not None]
        members += [(where, name) for name in own]
        if not own:
            unnamed.append(where)
    for where, name in members[1:]:
        if not _crs(name).equals(_crs(members[0][1])):
            raise GeorefError(f"mixed CRSs: {where} names {name} but {members[0][0]} names {members[0][1]}; "
                              "give every feature in one CRS")
    if members and declared is None and unnamed:
        raise GeorefError(f"mixed CRSs: {members[0][0]} names {members[0][1]} but {unnamed[0]} names none "
                          "(a GeoJSON without crs is longitude/latitude); give every feature in one CRS")
    in_range = bool(len(positions)) and bool(np.all(np.abs(positions[:, 0]) <= 180) and
                                             np.all(np.abs(positions[:, 1]) <= 90))
    if members:
        name = members[0][1]
        crs = _crs(name)
        if crs.is_geographic and not in_range:
            raise GeorefError(f"crs {name} is geographic (degrees) but coordinates lie outside "
                              "[-180, 180] x [-90, 90]: name the projected CRS they are in")
        return crs
    if in_range:
        return _crs(WGS84)
    return None if named is None else _crs(named)


def _check_lonlat(data, lonlat_of) -> None:
    """Refuse a geometry whose longitudes span more than 180 degrees (it crosses the antimeridian)."""
    for where, geometry, _ in _geometries(data):
        pts = lonlat_of(_geometry_positions(geometry))
        if len(pts) and np.ptp(pts[:, 0]) > 180.0:
            raise GeorefError(f"{where} crosses the antimeridian (longitudes {pts[:, 0].min():.4f} to "
                              f"{pts[:, 0].max():.4f}): split the area at 180 degrees or give it in a projected CRS")


def flat_ring(xy: ArrayLike) -> bool:
    """Whether the points ``xy`` ((n, 2) coordinates of a ring) lie on one line up to rounding: the
    smaller singular value of the centred points at most 1e-9 of the larger. Scale-free, so it holds
    in degrees as in metres; a self-intersecting ring (a bow tie) is not flat. O(n)."""
    pts = np.asarray(xy, float).reshape(-1, 2)
    if len(pts) < 3:
        return True
    spread = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    return bool(spread[1] <= 1e-9 * spread[0])


def _check_rings_have_area(data) -> None:
    """Refuse a polygon ring whose points lie on one line in the file's own CRS: projected, it would
    become a sliver of a few square metres that maps accept and every run then fails on."""
    for where, geometry, _ in _geometries(data):
        for k, ring in polygon_rings(geometry):
            well_formed = all(len(p) in (2, 3) and all(_is_number(c) for c in p) for p in ring)
            if well_formed and flat_ring([p[:2] for p in ring]):  # else milpdesign.model.maps refuses it
                raise GeorefError(f"{where} ring {k}{' (the exterior)' if k == 0 else ''} has no area "
                                  "(its points lie on one line)")


def _local_crs(lonlat: np.ndarray) -> str:
    """The UTM CRS of an area given by its longitude/latitude points, refusing areas no one zone holds."""
    lon0, lat0 = lonlat.min(axis=0)
    lon1, lat1 = lonlat.max(axis=0)
    if lat0 < UTM_LATITUDES[0] or lat1 > UTM_LATITUDES[1]:
        raise GeorefError(f"the area (latitudes {lat0:.4f} to {lat1:.4f}) lies outside UTM's 80 S to 84 N: "
                          "name a local metric CRS with crs = \"EPSG:...\" (e.g. a polar stereographic one)")
    z0, z1 = utm_zone(lon0), utm_zone(lon1)
    centre_lat = 0.5 * (lat0 + lat1)
    if z0 != z1:
        options = " or ".join(f'"{utm_crs(-180 + 6 * (z - 1) + 3, centre_lat)}"' for z in (z0, z1))
        raise GeorefError(f"the area spans UTM zones {z0} and {z1} (longitudes {lon0:.4f} to {lon1:.4f}): "
                          f"name one local CRS with crs = {options}")
    return utm_crs(0.5 * (lon0 + lon1), centre_lat)


def project_geojson(data: dict, named: str | None = None) -> tuple[dict, str | None]:
    """``data`` with every coordinate in local metres, and the CRS of those metres (None: the file is
    in unreferenced metres, returned as it is). ``named``: the map's ``crs`` (the target CRS).

    O(points) plus one pyproj transformation of all positions at once. Raises GeorefError.
    """
    if named is not None:
        if not isinstance(named, str):
            raise GeorefError(f"crs is a CRS name such as \"EPSG:32632\", got {named!r}", "crs")
        try:
            metric = _is_metric_projection(_crs(named))
        except GeorefError as exc:
            raise GeorefError(str(exc), "crs") from None
        if not metric:
            raise GeorefError(f"crs {named} is not a projected CRS in metres (map coordinates are metres): "
                              "name one such as a UTM zone, e.g. \"EPSG:32632\"", "crs")
    positions = []
    for _, geometry, _ in _geometries(data):
        positions += _geometry_positions(geometry)
    if not all(len(p) in (2, 3) for p in positions):
        return data, None  # a position of 1 or 4+ numbers: milpdesign.model.maps refuses it with its own message
    try:
        xy = np.array([p[:2] for p in positions], float).reshape(-1, 2)
    except (TypeError, ValueError):
        xy = None
    if xy is None or not np.all(np.isfinite(xy)):
        return data, None  # malformed coordinates: milpdesign.model.maps refuses them with its own message
    source = _source_crs(data, xy, named)
    if source is None:
        return data, None
    source_name = crs_name(source)
    if source.is_geographic:
        def lonlat_of(pts):
            return np.array([p[:2] for p in pts], float).reshape(-1, 2)
    else:
        def lonlat_of(pts):
            arr = np.array([p[:2] for p in pts], float).reshape(-1, 2)
            return np.column_stack(_transformer(source_name, WGS84).transform(arr[:, 0], arr[:, 1]))
    if source.is_geographic:
        _check_lonlat(data, lonlat_of)
    if named is not None:
        target = crs_name(_crs(named))
    elif _is_metric_projection(source):
        target = source_name
    else:
        target = _local_crs(lonlat_of(positions))
    if target == source_name:
        return data, target
    _check_rings_have_area(data)  # before the projection bends a straight line into a sliver
    x, y = _transformer(source_name, target).transform(xy[:, 0], xy[:, 1])
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise GeorefError(f"coordinates cannot be projected from {source_name} to {target}")
    values = iter(zip(np.asarray(x, float).tolist(), np.asarray(y, float).tolist()))
    return _with_coordinates(data, values), target


def _with_coordinates(data: dict, values) -> dict:
    """A copy of ``data`` (FeatureCollection, Feature or geometry) with positions from ``values``,
    in the order of :func:`_geometries`, and no ``crs`` members (the result is in the target CRS)."""
    def geometry(g):
        out = {k: v for k, v in g.items() if k != "crs"}
        if g.get("type") == "GeometryCollection":
            out["geometries"] = [geometry(s) for s in g.get("geometries") or []]
        elif "coordinates" in g:
            out["coordinates"] = _rebuild(g["coordinates"], values)
        return out

    def feature(f):
        out = {k: v for k, v in f.items() if k != "crs"}
        if isinstance(f.get("geometry"), dict):
            out["geometry"] = geometry(f["geometry"])
        return out

    top = {k: v for k, v in data.items() if k != "crs"}
    if data.get("type") == "FeatureCollection":
        top["features"] = [feature(f) if isinstance(f, dict) else f for f in data.get("features") or []]
        return top
    if data.get("type") == "Feature":
        return feature(data)
    return geometry(data)


# --------------------------------------------------------------------------------------------
# KML
# --------------------------------------------------------------------------------------------
def _tag(element) -> str:
    return element.tag.rsplit("}", 1)[-1]


def _child(element, name: str):
    return next((c for c in element if _tag(c) == name), None)


def _children(element, name: str):
    return [c for c in element if _tag(c) == name]


def _kml_coordinates(element, where: str) -> list[list[float]]:
    text = (element.text or "") if element is not None else ""
    out = []
    for token in text.split():
        parts = token.split(",")
        try:
            lon, lat = float(parts[0]), float(parts[1])
        except (IndexError, ValueError):
            raise GeorefError(f"{where}: bad KML coordinate {token!r} (expected lon,lat[,alt])") from None
        out.append([lon, lat])
    if not out:
        raise GeorefError(f"{where}: KML coordinates are empty")
    return out


def _ring(linear_ring, where: str) -> list[list[float]]:
    return _kml_coordinates(_child(linear_ring, "coordinates") if linear_ring is not None else None, where)


def _kml_geometry(element, where: str) -> dict | None:
    tag = _tag(element)
    if tag == "Point":
        return {"type": "Point", "coordinates": _kml_coordinates(_child(element, "coordinates"), where)[0]}
    if tag == "Polygon":
        outer = _child(element, "outerBoundaryIs")
        if outer is None:
            raise GeorefError(f"{where}: KML Polygon without outerBoundaryIs")
        rings = [_ring(_child(outer, "LinearRing"), where)]
        for inner in _children(element, "innerBoundaryIs"):
            rings += [_ring(r, where) for r in _children(inner, "LinearRing")]
        return {"type": "Polygon", "coordinates": rings}
    if tag == "LineString":
        return {"type": "LineString", "coordinates": _kml_coordinates(_child(element, "coordinates"), where)}
    if tag == "MultiGeometry":
        parts = [g for g in (_kml_geometry(c, where) for c in element) if g is not None]
        if parts and all(p["type"] == "Polygon" for p in parts):
            return {"type": "MultiPolygon", "coordinates": [p["coordinates"] for p in parts]}
        return {"type": "GeometryCollection", "geometries": parts}
    return None


def _extended_data(placemark) -> dict[str, str]:
    data = _child(placemark, "ExtendedData")
    out: dict[str, str] = {}
    if data is None:
        return out
    for item in data.iter():
        if _tag(item) == "Data" and item.get("name"):
            value = _child(item, "value")
            out[item.get("name")] = (value.text or "").strip() if value is not None else ""
        elif _tag(item) == "SimpleData" and item.get("name"):
            out[item.get("name")] = (item.text or "").strip()
    return out


def _kinds(text: str) -> list[str]:
    return [k for k in re.split(r"[\s,;+]+", text.strip()) if k]


def kml_to_geojson(text: str) -> dict:
    """The placemarks of a KML document as a GeoJSON FeatureCollection in WGS84 (see the module
    docstring for how folders and ExtendedData mark no-go zones and depots). Raises GeorefError."""
    try:
        root = ET.fromstring(text.encode() if isinstance(text, str) else text)
    except ET.ParseError as exc:
        raise GeorefError(f"not valid KML (XML): {exc}") from None
    if _tag(root) != "kml":
        raise GeorefError(f"not a KML document (root element <{_tag(root)}>, expected <kml>)")
    features: list[dict] = []

    def walk(element, no_go, depot):
        for child in element:
            tag = _tag(child)
            if tag in ("Document", "Folder"):
                name_el = _child(child, "name")
                name = (name_el.text or "").strip() if name_el is not None else ""
                inner_no_go, inner_depot = no_go, depot
                match = _NO_GO_FOLDER.match(name) if tag == "Folder" else None
                if match:
                    inner_no_go = _kinds(match.group(1))
                    if not inner_no_go:
                        raise GeorefError(f"KML folder {name!r} names no robot kinds: name it e.g. 'no_go: ground'")
                elif tag == "Folder" and _DEPOT_FOLDER.match(name):
                    inner_depot = True
                walk(child, inner_no_go, inner_depot)
            elif tag == "Placemark":
                name_el = _child(child, "name")
                where = f"KML placemark {(name_el.text or '').strip() if name_el is not None else len(features)!r}"
                geometry = next((g for g in (_kml_geometry(c, where) for c in child) if g is not None), None)
                if geometry is None:
                    continue
                extended = _extended_data(child)
                props = {"name": where}
                zone = _kinds(extended["no_go"]) if "no_go" in extended else no_go
                if zone:
                    props["no_go"] = zone
                if depot or extended.get("depot", "").lower() in _TRUE:
                    props["depot"] = True
                features.append({"type": "Feature", "properties": props, "geometry": geometry})

    walk(root, None, False)
    if not features:
        raise GeorefError("the KML document has no placemark with a geometry")
    return {"type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": WGS84}},
            "features": features}

