"""Polygon maps: parsing from TOML and GeoJSON, one-line geometry errors, run keys, depots."""
from __future__ import annotations

import json

import pytest
import shapely
from shapely.geometry import Polygon

from simulation.geometry import blocked_area, coverable_area, default_starts_xy, free_area, free_area_m2
from simulation.model import MapSpec
from simulation.run import RunSpec
from tests.support.fleets import robot

from milpdesign.model.errors import InputError
from milpdesign.model.study import load_study

HARBOUR_MAP = """
[[maps]]
name = "harbour"
boundary = [[0, 0], [600, 0], [600, 300], [300, 300], [300, 500], [0, 500]]
holes = [[[100, 100], [180, 100], [180, 160], [100, 160]]]
starts = [[10, 10]]
n_targets = 4
[[maps.no_go]]
polygon = [[400, 50], [500, 50], [500, 150], [400, 150]]
blocks = ["ground"]
"""

REST = """
[[tasks]]
name = "cover"
requirements = [{ map = "harbour", coverage = 0.9 }]

[fleet]
max_per_type = { aerial_m = 1, aerial_l = 1, ground = 1 }
"""


def study_with(tmp_path, map_toml: str, name: str = "s.toml"):
    path = tmp_path / name
    path.write_text('name = "t"\nplanners = ["DARP"]\n' + map_toml + REST)
    return load_study(path)


def test_polygon_map_parses_to_its_geometry(tmp_path):
    world = study_with(tmp_path, HARBOUR_MAP).maps["harbour"]
    assert (world.width_m, world.height_m) == (600.0, 500.0)
    assert not world.is_rectangle
    # L-shape 600 x 300 + 300 x 200 minus the 80 x 60 hole
    assert free_area_m2(world) == pytest.approx(600 * 300 + 300 * 200 - 80 * 60)
    assert blocked_area(world, "aerial").is_empty
    assert blocked_area(world, "ground").area == pytest.approx(100 * 100 + 80 * 60)
    assert coverable_area(world, "ground").area == pytest.approx(free_area_m2(world) - 100 * 100)
    assert default_starts_xy(world, 3) == [(10.0, 10.0)] * 3
    assert len(world.targets_xy) == 4
    assert all(free_area(world).covers(shapely.Point(t)) for t in world.targets_xy)


def test_rectangle_run_key_unchanged_and_polygon_data_in_key(tmp_path):
    rect = MapSpec("M1", 400.0, 800.0)
    spec = RunSpec.build(rect, "DARP", [robot("ground")])
    assert "boundary_xy" not in spec.canonical_json() and "starts_xy\":[[200.0,0.0]]" in spec.canonical_json()
    world = study_with(tmp_path, HARBOUR_MAP).maps["harbour"]
    moved = MapSpec(world.name, world.width_m, world.height_m, world.targets_xy, world.boundary_xy,
                    world.holes_xy, (), world.starts_xy)
    keys = {RunSpec.build(w, "DARP", [robot("ground")]).key for w in (world, moved)}
    assert len(keys) == 2  # dropping the no-go zone changes the key


def test_rectangle_with_depot(tmp_path):
    map_toml = '[[maps]]\nname = "harbour"\nwidth_m = 100\nheight_m = 50\nstarts = [[5, 5], [95, 5]]\n'
    world = study_with(tmp_path, map_toml).maps["harbour"]
    assert world.is_rectangle and default_starts_xy(world, 3) == [(5.0, 5.0), (95.0, 5.0), (5.0, 5.0)]


GEOJSON = {
    "type": "FeatureCollection",
    "features": [
        {"type": "Feature", "properties": {},
         "geometry": {"type": "Polygon", "coordinates": [
             [[1000, 2000], [1600, 2000], [1600, 2300], [1000, 2300], [1000, 2000]],
             [[1100, 2100], [1180, 2100], [1180, 2160], [1100, 2160], [1100, 2100]]]}},
        {"type": "Feature", "properties": {"no_go": ["aerial"]},
         "geometry": {"type": "Polygon", "coordinates": [
             [[1400, 2050], [1500, 2050], [1500, 2150], [1400, 2150], [1400, 2050]]]}},
        {"type": "Feature", "properties": {"depot": True},
         "geometry": {"type": "Point", "coordinates": [1010, 2010]}},
    ],
}


def test_geojson_map_is_shifted_to_the_origin(tmp_path):
    (tmp_path / "area.geojson").write_text(json.dumps(GEOJSON))
    world = study_with(tmp_path, '[[maps]]\nname = "harbour"\ngeojson = "area.geojson"\n').maps["harbour"]
    assert (world.width_m, world.height_m) == (600.0, 300.0)
    assert world.starts_xy == ((10.0, 10.0),)
    assert world.no_go[0].blocks == ("aerial",)
    assert Polygon(world.no_go[0].polygon_xy).bounds == (400.0, 50.0, 500.0, 150.0)
    assert free_area_m2(world) == pytest.approx(600 * 300 - 80 * 60)


BAD_MAPS = [
    # (map toml, field named, words of the message)
    ('boundary = [[0, 0], [100, 100], [100, 0], [0, 100]]', "maps[0].boundary", "intersects itself"),
    ('boundary = []', "maps[0].boundary", "empty"),
    ('boundary = [[0, 0], [100, 0], [100, 100], [0, 100]]\nholes = [[[150, 10], [180, 10], [180, 30]]]',
     "maps[0].holes[0]", "not inside the boundary"),
    ('boundary = [[0, 0], [100, 0], [100, 100], [0, 100]]\n'
     'holes = [[[10, 10], [50, 10], [50, 50], [10, 50]], [[40, 40], [60, 40], [60, 60], [40, 60]]]',
     "maps[0].holes[1]", "overlaps hole 0"),
    ('boundary = [[0, 0], [100, 0], [100, 100], [0, 100]]\nholes = [[[10, 10], [50, 10], [50, 50], [10, 50]]]\n'
     'starts = [[20, 20]]', "maps[0].starts[0]", "outside the free area"),
    ('boundary = [[0, 0], [100, 0], [100, 100], [0, 100]]\n[[maps.no_go]]\n'
     'polygon = [[200, 0], [300, 0], [300, 50]]\nblocks = ["ground"]', "maps[0].no_go[0].polygon", "outside the map"),
    ('boundary = [[0, 0], [100, 0], [100, 100], [0, 100]]\n[[maps.no_go]]\n'
     'polygon = [[0, 0], [100, 0], [100, 100], [0, 100]]\nblocks = ["ground"]',
     "maps[0].no_go", "no free area for ground"),
    ('boundary = [[0, 0], [100, 0], [100, 100], [0, 100]]\n[[maps.no_go]]\n'
     'polygon = [[0, 0], [10, 0], [10, 10]]\nblocks = ["boat"]',
     "maps[0].no_go[0]/blocks[0]", "unknown robot kind 'boat'"),
    ('geojson = "missing.geojson"', "maps[0].geojson", "cannot read"),
    ('geojson = "bad.geojson"', "maps[0].geojson", "not valid JSON"),
    ('geojson = "degrees.geojson"', "maps[0].geojson", "is geographic (degrees) but coordinates lie outside"),
]


@pytest.mark.parametrize("body,field,words", BAD_MAPS)
def test_bad_geometry_is_one_line_naming_map_and_field(tmp_path, body, field, words):
    (tmp_path / "bad.geojson").write_text("{not json")
    degrees = dict(GEOJSON, crs={"type": "name", "properties": {"name": "urn:ogc:def:crs:OGC:1.3:CRS84"}})
    (tmp_path / "degrees.geojson").write_text(json.dumps(degrees))
    with pytest.raises(InputError) as info:
        study_with(tmp_path, f'[[maps]]\nname = "harbour"\n{body}\n')
    message = str(info.value)
    key, _, sub = field.partition("/") if "/" in field else field.partition(".")  # "/": the schema's key form
    assert "\n" not in message and f"key '{key}', field '{sub}'" in message and "map 'harbour'" in message
    assert words in message


def _lane_trajectory(lanes_x, y0: float, y1: float):
    """A lawnmower through vertical lanes at ``lanes_x``, sampled every 1 m, at 5 m/s."""
    import numpy as np

    from simulation.model import Trajectory
    xs, ys = [], []
    for k, x in enumerate(lanes_x):
        y = np.arange(y0, y1 + 1e-9, 1.0)
        xs.append(np.full_like(y, x))
        ys.append(y if k % 2 == 0 else y[::-1])
    x, y = np.concatenate(xs), np.concatenate(ys)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    z = np.zeros_like(s)
    return Trajectory(s / 5.0, x, y, z, z + 5.0, z, z)


def test_polygon_coverage_matches_shapely(tmp_path):
    from simulation.evaluator import evaluate, exact_coverage_fraction
    world = study_with(tmp_path, HARBOUR_MAP).maps["harbour"]
    robots = [robot("ground"), robot("aerial_m")]
    # sparse lanes, so the answer is far from 0 and 1 and the hole and the L's notch both matter
    trajectories = [_lane_trajectory(range(30, 600, 90), 0.0, 300.0),
                    _lane_trajectory(range(20, 300, 60), 250.0, 500.0)]
    raster = evaluate(world, robots, trajectories, cell_m=2.0).final_coverage
    exact = exact_coverage_fraction(world, trajectories, [r.sensing_radius_m for r in robots])
    assert 0.4 < exact < 0.95
    assert raster == pytest.approx(exact, rel=0.005)
    # the same paths scored on the bounding rectangle differ: the free-area mask matters
    rect = MapSpec("box", world.width_m, world.height_m)
    assert abs(evaluate(rect, robots, trajectories, cell_m=2.0).final_coverage - exact) > 0.05


def test_harbour_geojson_example_is_the_harbour_toml_map(tmp_path):
    from pathlib import Path
    studies = Path(__file__).resolve().parents[2] / "data" / "studies"
    toml_map = load_study(studies / "harbour.toml").maps["harbour"]
    (tmp_path / "harbour.geojson").write_text((studies / "harbour.geojson").read_text())
    geo_map = study_with(tmp_path, '[[maps]]\nname = "harbour"\ngeojson = "harbour.geojson"\n').maps["harbour"]
    assert Polygon(geo_map.boundary_xy).equals(Polygon(toml_map.boundary_xy))
    assert [Polygon(h).equals(Polygon(t)) for h, t in zip(geo_map.holes_xy, toml_map.holes_xy)] == [True]
    assert Polygon(geo_map.no_go[0].polygon_xy).equals(Polygon(toml_map.no_go[0].polygon_xy))
    assert geo_map.no_go[0].blocks == toml_map.no_go[0].blocks and geo_map.starts_xy == toml_map.starts_xy


def test_harbour_run_avoids_the_yard_and_covers_the_free_area():
    """The study's done-when checks on one mixed fleet: ground samples never in the yard or the
    basin, and the sensing footprint (shapely) covers the task's share of the free area."""
    from simulation.evaluator import evaluate, exact_coverage_fraction
    from simulation.executor import execute
    from simulation.planners import get_planner

    from milpdesign.model.catalog import load_catalog
    study = load_study("harbour")
    world = study.maps["harbour"]
    catalog = load_catalog()
    robots = [catalog.robot_spec("aerial_m", "V2"), catalog.robot_spec("ground", "V1"),
              catalog.robot_spec("ground", "V2")]
    starts = default_starts_xy(world, len(robots))
    plan = get_planner("DARP")(robots, world, starts, study.simulation.seed)
    trajectories = [execute(r, s, w, world=world) for r, s, w in zip(robots, starts, plan.waypoints)]
    near_yard = Polygon(world.no_go[0].polygon_xy).buffer(40.0)
    ground = [t for r, t in zip(robots, trajectories) if r.robot_type == "ground"]
    for traj in ground:
        assert not shapely.contains_xy(blocked_area(world, "ground"), traj.x_m, traj.y_m).any()
    # ... and that means something: some ground robot did work next to the yard
    assert any(shapely.contains_xy(near_yard, t.x_m, t.y_m).any() for t in ground)
    exact = exact_coverage_fraction(world, trajectories, [r.sensing_radius_m for r in robots])
    raster = evaluate(world, robots, trajectories).final_coverage
    assert exact >= study.tasks[0].requirements[0].coverage
    assert raster == pytest.approx(exact, rel=0.005)


def test_cli_refuses_a_self_intersecting_boundary_with_one_line(tmp_path, capsys):
    from milpdesign.cli import main
    path = tmp_path / "bowtie.toml"
    path.write_text('name = "t"\nplanners = ["DARP"]\n[[maps]]\nname = "harbour"\n'
                    'boundary = [[0, 0], [100, 100], [100, 0], [0, 100]]\n' + REST)
    assert main(["simulate", str(path), "--cache", str(tmp_path / "cache")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "map 'harbour'" in err and "key 'maps[0]', field 'boundary'" in err
    assert "intersects itself" in err
