"""Area files and polygon rings that were accepted or crashed: GeoJSON positions of 1 or 4+ numbers,
rings without their closing position (GeoJSON and KML), rings whose points lie on one line (in
longitude/latitude, where projection would bend them into a sliver, and in metres), files in
Latin-1 or UTF-16, and ``crs`` on a rectangle. Each is one line naming the study file, the map's
key and field, and the reason, exit 2, before any simulation.
"""
from __future__ import annotations

import json

import pytest

from tests.support.cli_errors import assert_one_line_error, run_cli

from milpdesign.model.georef import flat_ring
from milpdesign.model.study import load_study

STUDY = """\
name = "t"
planners = ["AGD"]

[[maps]]
name = "M"
{map}

[fleet]
max_per_type = {{ aerial_m = 1, ground = 1 }}
max_total = 2

[[tasks]]
name = "cover"
requirements = [{{ map = "M", coverage = 0.9 }}]
"""
# Central Park, New York (longitude, latitude): projected to UTM 18 N
LONLAT = [[-73.968, 40.780], [-73.964, 40.780], [-73.964, 40.783], [-73.968, 40.783], [-73.968, 40.780]]
POND = [[-73.967, 40.781], [-73.966, 40.781], [-73.966, 40.782], [-73.967, 40.781]]
LINE = [[-73.968, 40.780], [-73.966, 40.781], [-73.964, 40.782], [-73.968, 40.780]]  # on one line
METRES = [[0, 0], [100, 0], [100, 100], [0, 100], [0, 0]]


def polygon(*rings) -> dict:
    return {"type": "Polygon", "coordinates": [list(r) for r in rings]}


def feature(geometry: dict, **props) -> dict:
    return {"type": "Feature", "properties": props, "geometry": geometry}


def collection(*features) -> dict:
    return {"type": "FeatureCollection", "features": list(features)}


def table(tmp_path, capsys, map_body: str) -> tuple[int, str]:
    path = tmp_path / "s.toml"
    path.write_text(STUDY.format(map=map_body))
    return run_cli(["table", path, "--cache", tmp_path / "store"], capsys)


GEOJSON_CASES = [
    ("1-D positions (the StopIteration)", polygon([[10], [10], [10], [11]]), "the position [10]"),
    ("1-D positions in metres", polygon([[0], [100], [100], [0]]), "the position [0]"),
    ("4-D positions", polygon([[0, 0, 1, 2], [100, 0], [100, 100], [0, 0]]), "the position [0, 0, 1, 2]"),
    ("an unclosed exterior", polygon(METRES[:-1]), "ring 0 (the exterior) is not closed"),
    ("an unclosed exterior in degrees", polygon(LONLAT[:-1]), "ring 0 (the exterior) is not closed"),
    ("an unclosed hole", polygon(LONLAT, POND[:-1]), "ring 1 is not closed"),
    ("an unclosed no-go zone", collection(feature(polygon(LONLAT)), feature(polygon(POND[:-1]), no_go=["ground"])),
     "feature 1 ring 0 (the exterior) is not closed"),
    ("three positions", polygon([[0, 0], [500, 0], [0, 0]]), "has 3 positions: a closed ring has at least 4"),
    ("a flat exterior in degrees", polygon(LINE), "ring 0 (the exterior) has no area (its points lie on one line)"),
    ("a flat hole in degrees", polygon(LONLAT, [[-73.967, 40.781], [-73.966, 40.7815], [-73.965, 40.782],
                                                 [-73.967, 40.781]]), "ring 1 has no area"),
    ("a flat exterior in metres", polygon([[0, 0], [100, 0], [200, 0], [0, 0]]), "boundary has no area"),
]


@pytest.mark.parametrize("geometry, words", [c[1:] for c in GEOJSON_CASES], ids=[c[0] for c in GEOJSON_CASES])
def test_bad_geojson_is_one_line_naming_the_map_and_the_reason(tmp_path, capsys, geometry, words):
    (tmp_path / "a.geojson").write_text(json.dumps(geometry))
    code, err = table(tmp_path, capsys, 'geojson = "a.geojson"')
    assert_one_line_error(code, err, "s.toml", "key 'maps[0]', field 'geojson'", "map 'M'", words)


def test_a_closed_area_in_degrees_is_accepted_and_projected(tmp_path):
    (tmp_path / "a.geojson").write_text(json.dumps(polygon(LONLAT, POND)))
    (tmp_path / "s.toml").write_text(STUDY.format(map='geojson = "a.geojson"'))
    world = load_study(tmp_path / "s.toml").maps["M"]
    assert world.origin.crs == "EPSG:32618" and len(world.boundary_xy) == 4 and len(world.holes_xy) == 1
    # 0.004 deg x 0.003 deg at 40.78 N (337 m x 334 m), its bounding box a little wider on the UTM grid
    assert 335 < world.width_m < 345 and 333 < world.height_m < 340


KML = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><Placemark><name>area</name><Polygon>
<outerBoundaryIs><LinearRing><coordinates>{ring}</coordinates></LinearRing></outerBoundaryIs>
</Polygon></Placemark></Document></kml>
"""


@pytest.mark.parametrize("ring, words", [
    (LONLAT[:-1], "ring 0 (the exterior) is not closed"),
    (LINE, "has no area (its points lie on one line)"),
], ids=["unclosed", "flat"])
def test_bad_kml_rings_are_refused_alike(tmp_path, capsys, ring, words):
    (tmp_path / "a.kml").write_text(KML.format(ring=" ".join(f"{x},{y},0" for x, y in ring)))
    code, err = table(tmp_path, capsys, 'kml = "a.kml"')
    assert_one_line_error(code, err, "s.toml", "field 'kml'", words)
    if words.endswith("not closed"):
        assert "KML 2.2" in err


@pytest.mark.parametrize("data, words", [
    ("caf\xe9".encode("latin-1"), "it looks like Latin-1 or Windows-1252"),
    ("caf\xe9".encode("cp1252"), "it looks like Latin-1 or Windows-1252"),
    ("caf\xe9".encode("utf-16"), "it looks like UTF-16"),
], ids=["latin-1", "windows-1252", "utf-16"])
def test_a_geojson_file_not_in_utf8_is_named_by_its_likely_encoding(tmp_path, capsys, data, words):
    text = json.dumps(feature(polygon(METRES), name="@@")).encode()
    at = text.index(b"@@")
    (tmp_path / "a.geojson").write_bytes(data if data.startswith(b"\xff\xfe") else text[:at] + data + text[at + 2:])
    code, err = table(tmp_path, capsys, 'geojson = "a.geojson"')
    assert_one_line_error(code, err, "field 'geojson'", "not UTF-8 text", words, "save the file as UTF-8")


@pytest.mark.parametrize("body, field, words", [
    ('boundary = [[0, 0], [100, 0], [200, 0]]', "boundary", "boundary has no area (its points lie on one line)"),
    ('width_m = 100\nheight_m = 100\nholes = [[[10, 10], [20, 20], [30, 30]]]', "holes[0]", "hole 0 has no area"),
    ('width_m = 100\nheight_m = 100\nno_go = [{ polygon = [[10, 10], [20, 10], [30, 10]], blocks = "ground" }]',
     "no_go[0].polygon", "no-go zone 0 has no area"),
    ('boundary = [[0, 0], [100, 0], [100, 0], [0, 0]]', "boundary", "needs at least 3 distinct points, got 2"),
    ('boundary = [[0, 0], [100, 100], [100, 0], [0, 100]]', "boundary", "intersects itself"),  # a bow tie is not flat
    ('width_m = 100\nheight_m = 100\ncrs = "EPSG:32632"', "crs", "crs names the local CRS of a geojson or kml area"),
], ids=["flat boundary", "flat hole", "flat zone", "two distinct points", "bow tie", "crs on a rectangle"])
def test_bad_toml_rings_and_crs_on_a_rectangle(tmp_path, capsys, body, field, words):
    code, err = table(tmp_path, capsys, body)
    assert_one_line_error(code, err, "s.toml", f"key 'maps[0]', field '{field}'", words)


@pytest.mark.parametrize("ring, flat", [
    ([(0, 0), (100, 0), (200, 0)], True),
    ([(10.0, 45.0), (10.01, 45.01), (10.02, 45.02), (10.0, 45.0)], True),  # degrees, rounding included
    ([(0, 0), (100, 100), (100, 0), (0, 100)], False),  # self-intersecting, zero signed area
    ([(0, 0), (10_000, 0), (10_000, 0.01), (0, 0.01)], False),  # 1 cm wide over 10 km: thin, not flat
], ids=["metres", "degrees", "bow tie", "thin strip"])
def test_flat_ring_means_on_one_line(ring, flat):
    assert flat_ring(ring) is flat
