"""Georeferenced maps: WGS84 GeoJSON and KML projected to metres, the origin kept, one-line refusals,
and the front of an area in longitude/latitude equal to that of the same area in projected metres."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyproj
import pytest

from simulation.geometry import free_area
from simulation.run import RunSpec
from tests.support.fleets import robot

import milpdesign as md
from milpdesign.model.errors import InputError
from milpdesign.model.front import fronts_equal
from milpdesign.model.georef import from_lonlat, to_lonlat, utm_crs
from milpdesign.model.study import load_study

STUDIES = Path(__file__).resolve().parents[2] / "data" / "studies"
SITE = json.loads((STUDIES / "great-lawn.geojson").read_text())
GEOD = pyproj.Geod(ellps="WGS84")

REST = """
[[tasks]]
name = "cover"
requirements = [{ map = "site", coverage = 0.9 }]

[fleet]
max_per_type = { aerial_m = 1, aerial_l = 0, ground = 1 }
"""


def study_with(tmp_path, map_lines: str, name: str = "s.toml"):
    path = tmp_path / name
    path.write_text('name = "t"\nplanners = ["DARP"]\n[[maps]]\nname = "site"\n' + map_lines + "\n" + REST)
    return load_study(path)


def write(tmp_path, name: str, data) -> str:
    (tmp_path / name).write_text(data if isinstance(data, str) else json.dumps(data))
    return name


def projected(data: dict, crs: str, decimals: int | None = None) -> dict:
    """``data`` (WGS84) with every position projected to ``crs`` (optionally rounded), and that crs named."""
    to = pyproj.Transformer.from_crs("OGC:CRS84", crs, always_xy=True)

    def convert(coords):
        if coords and isinstance(coords[0], (int, float)):
            x, y = to.transform(*coords[:2])
            return [round(x, decimals), round(y, decimals)] if decimals is not None else [x, y]
        return [convert(c) for c in coords]

    features = [dict(f, geometry=dict(f["geometry"], coordinates=convert(f["geometry"]["coordinates"])))
                for f in data["features"]]
    return dict(data, features=features, crs={"type": "name", "properties": {"name": crs}})


def ring_lonlat(feature) -> np.ndarray:
    return np.asarray(feature["geometry"]["coordinates"][0], float)[:-1]


def test_wgs84_geojson_is_projected_to_its_utm_zone_with_the_origin_kept(tmp_path):
    world = study_with(tmp_path, f'geojson = "{write(tmp_path, "a.geojson", SITE)}"').maps["site"]
    assert world.origin.crs == "EPSG:32618" == utm_crs(-73.966, 40.78)
    assert len(world.holes_xy) == 1 and world.no_go[0].blocks == ("ground",) and len(world.starts_xy) == 1
    # the boundary's corners go back to the file's longitudes/latitudes (to 1e-9 degree)
    boundary = np.asarray(world.boundary_xy)
    lon, lat = to_lonlat(world.origin, boundary[:, 0], boundary[:, 1])
    assert np.allclose(np.column_stack([lon, lat]), ring_lonlat(SITE["features"][0])[::-1], atol=1e-9) or \
        np.allclose(np.column_stack([lon, lat]), ring_lonlat(SITE["features"][0]), atol=1e-9)
    # the area agrees with the ellipsoidal (geodesic) area of the file's rings to 0.1 % (UTM scale ~0.9997)
    outer = ring_lonlat(SITE["features"][0])
    pond = np.asarray(SITE["features"][0]["geometry"]["coordinates"][1], float)[:-1]
    geodesic = abs(GEOD.polygon_area_perimeter(outer[:, 0], outer[:, 1])[0]) - \
        abs(GEOD.polygon_area_perimeter(pond[:, 0], pond[:, 1])[0])
    assert free_area(world).area == pytest.approx(geodesic, rel=1e-3)


@pytest.mark.parametrize("lon,lat", [(-73.9665, 40.7812), (9.99, 53.54), (151.21, -33.86), (-0.0005, 51.4779),
                                     (11.9999, 47.0), (-179.9, -16.5)])
def test_round_trip_lonlat_metres_lonlat_within_a_millimetre(lon, lat):
    from simulation.model import MapOrigin
    crs = utm_crs(lon, lat)
    x0, y0 = pyproj.Transformer.from_crs("OGC:CRS84", crs, always_xy=True).transform(lon, lat)
    origin = MapOrigin(crs, x0 - 250.0, y0 - 300.0)
    grid_lon = lon + np.linspace(-0.004, 0.004, 9)
    grid_lat = lat + np.linspace(-0.003, 0.003, 9)
    x, y = from_lonlat(origin, grid_lon, grid_lat)
    back_lon, back_lat = to_lonlat(origin, x, y)
    _, _, error_m = GEOD.inv(grid_lon, grid_lat, back_lon, back_lat)
    assert np.max(error_m) < 1e-3
    assert x[4] == pytest.approx(250.0, abs=1e-6) and y[4] == pytest.approx(300.0, abs=1e-6)


def test_the_same_area_in_projected_metres_is_the_same_map_and_run_key(tmp_path):
    geo = study_with(tmp_path, f'geojson = "{write(tmp_path, "a.geojson", SITE)}"', "a.toml").maps["site"]
    utm = study_with(tmp_path, f'geojson = "{write(tmp_path, "b.geojson", projected(SITE, "EPSG:32618"))}"',
                     "b.toml").maps["site"]
    # the same map (the georeference is not part of its value), and the same stored runs
    assert geo == utm and geo.origin.crs == utm.origin.crs
    assert geo.origin.x_m == pytest.approx(utm.origin.x_m, abs=1e-6)
    keys = {RunSpec.build(w, "DARP", [robot("ground")]).key for w in (geo, utm)}
    assert len(keys) == 1 and "origin" not in RunSpec.build(geo, "DARP", [robot("ground")]).canonical_json()
    # a metre file without crs (coordinates outside the lon/lat range) stays unreferenced, as before
    bare = projected(SITE, "EPSG:32618")
    del bare["crs"]
    plain = study_with(tmp_path, f'geojson = "{write(tmp_path, "c.geojson", bare)}"', "c.toml").maps["site"]
    assert plain == geo and plain.origin is None
    named = study_with(tmp_path, 'geojson = "c.geojson"\ncrs = "EPSG:32618"', "d.toml").maps["site"]
    assert named.origin == utm.origin


def test_a_named_crs_is_the_local_one(tmp_path):
    """The neighbouring zone, named: the same area in another transverse Mercator, 7 degrees from its
    central meridian, so larger by the ratio of the two projections' areal scale factors there (~0.85 %)."""
    name = write(tmp_path, "a.geojson", SITE)
    own = study_with(tmp_path, f'geojson = "{name}"', "a.toml").maps["site"]
    other = study_with(tmp_path, f'geojson = "{name}"\ncrs = "EPSG:32617"', "b.toml").maps["site"]
    assert other.origin.crs == "EPSG:32617"
    scale = [pyproj.Proj(crs).get_factors(-73.966, 40.780).areal_scale for crs in ("EPSG:32617", "EPSG:32618")]
    assert free_area(other).area / free_area(own).area == pytest.approx(scale[0] / scale[1], rel=1e-4)


KML = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><name>site</name>
  <Placemark><name>area</name><Polygon>
    <outerBoundaryIs><LinearRing><coordinates>{outer}</coordinates></LinearRing></outerBoundaryIs>
    <innerBoundaryIs><LinearRing><coordinates>{pond}</coordinates></LinearRing></innerBoundaryIs>
  </Polygon></Placemark>
  <Folder><name>{folder}</name>
    <Placemark><name>theatre</name><Polygon><outerBoundaryIs><LinearRing><coordinates>{zone}</coordinates>
    </LinearRing></outerBoundaryIs></Polygon></Placemark>
  </Folder>
  <Folder><name>Depots</name><Placemark><name>east drive</name><Point><coordinates>{depot},0</coordinates>
  </Point></Placemark></Folder>
</Document></kml>
"""


def kml_text(folder: str = "no_go: ground") -> str:
    def coords(ring):
        return " ".join(f"{lon!r},{lat!r},0" for lon, lat in ring)
    area, zone, depot = SITE["features"]
    return KML.format(outer=coords(area["geometry"]["coordinates"][0]), pond=coords(area["geometry"]["coordinates"][1]),
                      zone=coords(zone["geometry"]["coordinates"][0]), folder=folder,
                      depot=",".join(map(repr, depot["geometry"]["coordinates"])))


def test_kml_with_a_no_go_folder_and_depots_is_the_geojson_map(tmp_path):
    geo = study_with(tmp_path, f'geojson = "{write(tmp_path, "a.geojson", SITE)}"', "a.toml").maps["site"]
    kml = study_with(tmp_path, f'kml = "{write(tmp_path, "a.kml", kml_text())}"', "b.toml").maps["site"]
    assert kml == geo and kml.origin == geo.origin
    both = study_with(tmp_path, f'kml = "{write(tmp_path, "c.kml", kml_text("No-go: aerial, ground"))}"',
                      "c.toml").maps["site"]
    assert both.no_go[0].blocks == ("aerial", "ground")


def test_kml_extended_data_marks_zones_and_depots(tmp_path):
    """The same map when the zone and the depot carry ExtendedData instead of sitting in folders."""
    text = kml_text().replace("<Folder><name>no_go: ground</name>", "<Folder><name>zones</name>")
    text = text.replace("<Folder><name>Depots</name>", "<Folder><name>points</name>")
    text = text.replace("<Placemark><name>theatre</name>", '<Placemark><name>theatre</name><ExtendedData>'
                        '<Data name="no_go"><value>ground</value></Data></ExtendedData>')
    text = text.replace("<Placemark><name>east drive</name>", '<Placemark><name>east drive</name><ExtendedData>'
                        '<Data name="depot"><value>true</value></Data></ExtendedData>')
    geo = study_with(tmp_path, f'geojson = "{write(tmp_path, "a.geojson", SITE)}"', "a.toml").maps["site"]
    kml = study_with(tmp_path, f'kml = "{write(tmp_path, "a.kml", text)}"', "b.toml").maps["site"]
    assert kml == geo and kml.starts_xy == geo.starts_xy


def _mixed():
    data = json.loads(json.dumps(SITE))
    data["features"][1]["crs"] = {"type": "name", "properties": {"name": "EPSG:32618"}}
    return data


def _shifted(dlon: float):
    data = json.loads(json.dumps(SITE))

    def move(coords):
        return [coords[0] + dlon, coords[1]] if isinstance(coords[0], float) else [move(c) for c in coords]
    for f in data["features"]:
        f["geometry"]["coordinates"] = move(f["geometry"]["coordinates"])
    return data


def _antimeridian():
    ring = [[179.999, -16.5], [-179.999, -16.5], [-179.999, -16.49], [179.999, -16.49], [179.999, -16.5]]
    return {"type": "Polygon", "coordinates": [ring]}


BAD = [
    # (map lines, file name, content, field, words)
    ('geojson = "f.geojson"', "f.geojson", _mixed(), "geojson", "mixed CRSs: feature 1 names EPSG:32618"),
    # the Great Lawn moved 1.9 degrees east straddles 72 W, the edge of zones 18 and 19
    ('geojson = "f.geojson"', "f.geojson", _shifted(1.9653), "geojson", "spans UTM zones 18 and 19"),
    ('geojson = "f.geojson"', "f.geojson", _antimeridian(), "geojson", "crosses the antimeridian"),
    ('geojson = "f.geojson"\ncrs = "EPSG:4326"', "f.geojson", SITE, "crs", "not a projected CRS in metres"),
    ('geojson = "f.geojson"\ncrs = "EPSG:999999"', "f.geojson", SITE, "crs", "unknown coordinate reference system"),
    ('boundary = [[0, 0], [10, 0], [10, 10]]\ncrs = "EPSG:32618"', "f.geojson", SITE, "crs", "TOML coordinates"),
    ('geojson = "f.geojson"\nkml = "f.kml"', "f.geojson", SITE, "kml", "not both"),
    ('kml = "f.kml"', "f.kml", kml_text("no_go"), "kml", "names no robot kinds"),
    ('kml = "f.kml"', "f.kml", "<kml><Document>", "kml", "not valid KML"),
    ('kml = "f.kml"', "f.kml", kml_text("no_go: boat"), "kml.features[1].no_go", "unknown robot kind 'boat'"),
]


@pytest.mark.parametrize("lines,name,content,field,words", BAD)
def test_georeference_refusals_are_one_line_naming_map_and_field(tmp_path, lines, name, content, field, words):
    write(tmp_path, name, content)
    with pytest.raises(InputError) as info:
        study_with(tmp_path, lines)
    message = str(info.value)
    assert "\n" not in message and f"key 'maps[0]', field '{field}'" in message and "map 'site'" in message
    assert words in message


def test_bundled_site_front_equals_the_same_area_in_projected_metres(tmp_path):
    """The done-when check: the Great Lawn from its WGS84 GeoJSON runs end to end (simulate, solve), and
    the same area given in projected metres (UTM 18 N, as pyproj writes it: full float precision, the
    projection's own) is the same map to the last bit, so it reuses every stored run and its front is
    equal, every design. (Coordinates rounded to a micrometre are other maps: run keys change and the
    planners' discrete choices move mission times by up to 10 % for AGD, 0.2 % for DARP; measured.)"""
    body = ('name = "site"\nplanners = ["DARP", "AGD"]\n[[maps]]\nname = "site"\ngeojson = "{}"\nn_targets = 3\n'
            '[[tasks]]\nname = "cover"\nrequirements = [{{ map = "site", coverage = 0.9 }}]\n'
            '[fleet]\nmax_per_type = {{ aerial_m = 1, aerial_l = 0, ground = 1 }}\n')
    write(tmp_path, "geo.geojson", SITE)
    write(tmp_path, "utm.geojson", projected(SITE, "EPSG:32618"))
    (tmp_path / "geo.toml").write_text(body.format("geo.geojson"))
    (tmp_path / "utm.toml").write_text(body.format("utm.geojson"))
    geo, utm = load_study(tmp_path / "geo.toml"), load_study(tmp_path / "utm.toml")
    assert geo.maps["site"].origin is not None and utm.maps["site"].origin == geo.maps["site"].origin
    first = md.simulate(geo, cache=tmp_path / "cache", workers=1, progress=False)
    second = md.simulate(utm, cache=tmp_path / "cache", workers=1, progress=False)
    assert first.done == first.runs_total == 16 and first.failed == 0
    assert second.done == 0 and second.skipped == 16
    fronts = [md.solve(s, cache=tmp_path / "cache").fronts["cover"] for s in (geo, utm)]
    assert len(fronts[0].points) >= 2 and fronts_equal(fronts[0], fronts[1], rel_tol=0.0) == []
