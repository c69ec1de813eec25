"""Mission export checked against real readers: pymavlink loads every QGC WPL 110 file with its
waypoints, every .plan holds QGroundControl's required fields, ground paths stay out of what blocks
them (shapely), and the thinned paths stay within their stated deviation of the executed ones."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from pymavlink import mavwp
from shapely.geometry import LineString

import milpdesign as md
from milpdesign.cli import main
from milpdesign.decisions.mission import (
    DO_CHANGE_SPEED,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    blocked_shrunk,
    fit_budget,
    thin_path,
)
from milpdesign.model.front import Front, FrontPoint, TypeDesign
from milpdesign.model.georef import from_lonlat
from milpdesign.report.mission_files import CSV_COLUMNS

SITE = Path(__file__).resolve().parents[2] / "data" / "studies" / "great-lawn.toml"
FLEET = "1 aerial_m V1 + 1 aerial_l V1 + 1 ground V2"

# QGroundControl's Plan file format (its developer guide, "Plan File Format"): the top level and the
# mission object's required keys, and a SimpleItem's keys.
PLAN_KEYS = {"fileType", "version", "groundStation", "mission", "geoFence", "rallyPoints"}
MISSION_KEYS = {"version", "firmwareType", "vehicleType", "cruiseSpeed", "hoverSpeed", "plannedHomePosition", "items"}
ITEM_KEYS = {"autoContinue", "command", "doJumpId", "frame", "params", "type"}


@pytest.fixture(scope="module", params=["DARP", "AGD", "MRTA"])
def exported(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"mission-{request.param}")
    return md.mission(SITE, request.param, FLEET, out=out), out


def test_files_per_robot_kind(exported):
    written, out = exported
    names = sorted(p.name for p in out.iterdir())
    assert names == ["mission.geojson", "robot0_aerial_m.plan", "robot0_aerial_m.waypoints", "robot1_aerial_l.plan",
                     "robot1_aerial_l.waypoints", "waypoints.csv"]  # the ground robot: GeoJSON and CSV only
    assert sorted(p.name for p in written.paths) == names


def test_pymavlink_reads_every_waypoint_file_back(exported):
    written, _ = exported
    for robot, path in zip([r for r in written.mission.robots if r.aerial], written.waypoint_files):
        loader = mavwp.MAVWPLoader()
        assert loader.load(str(path)) == len(robot.items) + 1  # home, then the items
        items = [loader.wp(i) for i in range(loader.count())]
        commands = [w.command for w in items]
        assert commands[:3] == [NAV_WAYPOINT, NAV_TAKEOFF, DO_CHANGE_SPEED] and commands[-1] == NAV_RETURN_TO_LAUNCH
        waypoints = [w for w in items[1:] if w.command == NAV_WAYPOINT]
        assert len(waypoints) == len(robot.keep) - 1  # every waypoint after the launch point
        lat_lon = np.array([[w.x, w.y] for w in waypoints])
        assert np.allclose(lat_lon, robot.lonlat[1:, ::-1], atol=1e-8, rtol=0)
        assert {w.z for w in waypoints} == {written.mission.altitude_m} and {w.frame for w in waypoints} == {3}
        assert items[2].param2 == robot.cruise_mps > 0 and [w.seq for w in items] == list(range(len(items)))


def test_every_plan_has_the_required_fields(exported):
    written, _ = exported
    for robot, path in zip([r for r in written.mission.robots if r.aerial], written.plans):
        plan = json.loads(path.read_text())  # valid JSON (NaN written as null)
        assert set(plan) >= PLAN_KEYS and plan["fileType"] == "Plan" and plan["version"] == 1
        mission = plan["mission"]
        assert set(mission) >= MISSION_KEYS and mission["version"] == 2
        assert len(mission["plannedHomePosition"]) == 3 and mission["cruiseSpeed"] == robot.cruise_mps
        items = mission["items"]
        assert items and all(set(i) >= ITEM_KEYS and i["type"] == "SimpleItem" and len(i["params"]) == 7
                             for i in items)
        assert [i["doJumpId"] for i in items] == list(range(1, len(items) + 1))
        assert [i["command"] for i in items] == [item.command for item in robot.items]
        assert items[1]["params"][3] == 0.0 and items[2]["params"][3] is None  # speed item, then yaw "no change"
        assert {"circles", "polygons", "version"} <= set(plan["geoFence"]) and "points" in plan["rallyPoints"]


def test_ground_paths_avoid_what_blocks_them_and_thinned_paths_stay_within_the_deviation(exported):
    written, out = exported
    mission = written.mission
    world = mission.world
    features = json.loads((out / "mission.geojson").read_text())["features"]
    paths = {f["properties"]["robot"]: f for f in features if f["properties"]["role"] == "path"}
    assert {f["properties"]["role"] for f in features} >= {"area", "no_go", "depot", "launch", "path"}
    for robot in mission.robots:
        lonlat = np.array(paths[robot.index]["geometry"]["coordinates"])
        x, y = from_lonlat(world.origin, lonlat[:, 0], lonlat[:, 1])
        exported_xy = np.column_stack([x, y])
        assert np.max(np.hypot(*(exported_xy - robot.waypoints_xy).T)) < 1e-3  # the file's lon/lat, to 1 mm
        assert 2 <= len(robot.keep) <= mission.max_waypoints
        line = LineString(exported_xy)
        executed = shapely.points(robot.executed_xy)
        stated = paths[robot.index]["properties"]["max_deviation_m"]
        assert stated == pytest.approx(robot.max_deviation_m, abs=1e-4) and stated <= robot.tolerance_m + 1e-4
        assert shapely.distance(executed, line).max() <= stated + 2e-3
        assert shapely.hausdorff_distance(line, LineString(robot.executed_xy), densify=0.05) <= stated + 2e-3
        if robot.kind == "ground":
            blocked = blocked_shrunk(world, "ground")
            assert blocked is not None and not shapely.intersects(blocked, line)
            assert not shapely.intersects(blocked, LineString(robot.executed_xy))


def test_csv_has_lonlat_beside_xy(exported):
    written, out = exported
    with (out / "waypoints.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == sum(len(r.keep) for r in written.mission.robots)
    xy = np.array([[float(r["x_m"]), float(r["y_m"])] for r in rows])
    x, y = from_lonlat(written.mission.world.origin, [float(r["lon_deg"]) for r in rows],
                       [float(r["lat_deg"]) for r in rows])
    assert np.max(np.hypot(x - xy[:, 0], y - xy[:, 1])) < 2e-3
    for robot in written.mission.robots:
        t = np.array([float(r["t_s"]) for r in rows if int(r["robot"]) == robot.index])
        assert t[0] == 0.0 and np.all(np.diff(t) > 0) and t[-1] == pytest.approx(robot.duration_s, abs=1e-3)


def test_thinning_keeps_corners_and_cusps_and_drops_straight_samples():
    s = np.linspace(0.0, 100.0, 101)
    straight = np.column_stack([s, 0.5 * s])
    assert thin_path(straight, 0.01)[0].tolist() == [0, 100]
    square = np.vstack([np.column_stack([s, 0 * s]), np.column_stack([0 * s + 100, s])[1:],
                        np.column_stack([100 - s, 0 * s + 100])[1:]])
    assert sorted(thin_path(square, 0.1)[0].tolist()) == [0, 100, 200, 300]
    # out and back along one line: the turnaround is 50 m from the chord's ends' segment
    cusp = np.column_stack([np.concatenate([s[:51], s[49::-1]]), np.zeros(101)])
    keep, deviation = thin_path(cusp, 1.0)
    assert keep.tolist() == [0, 50, 100] and deviation < 1e-12


def test_thinning_never_cuts_a_corner_into_a_blocked_area():
    """An L-shaped path round a zone: at 40 m tolerance plain Douglas-Peucker cuts the corner through it."""
    s = np.linspace(0.0, 50.0, 51)
    path = np.vstack([np.column_stack([s, 0 * s]), np.column_stack([0 * s + 50, s])[1:]])
    zone = shapely.box(30.0, 5.0, 49.0, 34.0).buffer(-1e-3)
    shapely.prepare(zone)
    plain, _ = thin_path(path, 40.0)
    assert plain.tolist() == [0, 100] and shapely.intersects(zone, LineString(path[plain]))
    keep, deviation = thin_path(path, 40.0, zone)
    assert 50 in keep.tolist() and not shapely.intersects(zone, LineString(path[keep])) and deviation <= 40.0


def test_a_tight_budget_raises_the_tolerance_and_states_it():
    t = np.linspace(0.0, 40 * math.pi, 4001)
    spiral = np.column_stack([t * np.cos(t), t * np.sin(t)])
    keep, tol, deviation = fit_budget(spiral, 60, 0.5)
    assert len(keep) <= 60 and tol > 0.5 and deviation <= tol
    assert len(thin_path(spiral, 0.98 * tol)[0]) > 60  # the smallest such tolerance, to 2 %


def test_api_from_a_front_point_and_cli(tmp_path, capsys):
    points = [FrontPoint(1000.0, 0.0, 900.0, "DARP", {"aerial_m": TypeDesign(1, "V2"), "ground": TypeDesign(0)}),
              FrontPoint(1500.0, 0.0, 800.0, "AGD", {"aerial_m": TypeDesign(1, "V2"), "ground": TypeDesign(0)})]
    front = Front(("cost_usd", "time_s"), points)
    assert front.point("1 aerial_m V2", "AGD") is points[1]
    with pytest.raises(ValueError, match="2 designs"):
        front.point("1 aerial_m V2")
    with pytest.raises(ValueError, match="no design with 1 ground V1"):
        front.point("1 ground V1")
    written = md.mission(SITE, point=front.point("1 aerial_m V2", "DARP"), out=tmp_path / "api", altitude_m=25.0,
                         max_waypoints=40)
    assert written.mission.planner == "DARP" and written.mission.robots[0].items[0].params[6] == 25.0
    assert [r.robot_type for r in written.mission.robots] == ["aerial_m"] and len(written.mission.robots[0].keep) <= 40
    assert main(["mission", str(SITE), "--planner", "DARP", "--fleet", "1 ground V1", "--out",
                 str(tmp_path / "cli")]) == 0
    assert "robot 0 ground V1" in capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / "cli").iterdir()) == ["mission.geojson", "waypoints.csv"]
    # a map in plain metres has no longitude/latitude to export: one line, exit 2
    assert main(["mission", "harbour", "--planner", "DARP", "--fleet", "1 ground V1", "--out",
                 str(tmp_path / "h")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "has no georeference" in err
    with pytest.raises(SystemExit) as info:
        main(["mission", str(SITE), "--planner", "DARP", "--out", str(tmp_path), "--max-waypoints", "1"])
    assert info.value.code == 2 and "at least 2" in capsys.readouterr().err


def test_report_section_writes_the_design_missions_beside_the_report(tmp_path):
    from tests.support.text_checks import check_report_text

    from milpdesign.decisions.mission import plan_mission
    from milpdesign.model.study import load_study
    from milpdesign.report.mission_files import report_mission_lines
    study = load_study(SITE)
    point = FrontPoint(0.0, 0.0, 0.0, "AGD", {"aerial_m": TypeDesign(1, "V1"), "ground": TypeDesign(1, "V1")})
    mission = plan_mission(study, md.load_catalog(), point.planner, point.fleet, "great-lawn")
    lines = report_mission_lines(mission, point, tmp_path, "the knee")
    assert sorted(p.name for p in (tmp_path / "mission").iterdir()) == [
        "mission.geojson", "robot0_aerial_m.plan", "robot0_aerial_m.waypoints", "waypoints.csv"]
    text = "\n".join(lines) + "\n"
    assert "EPSG:32618" in text and "| 1 | ground V1 (ground) |" in text and "never cut into a hole" in text
    assert check_report_text(text) == []


def test_map_figure_degree_ticks_sit_where_the_graticule_meets_the_edges():
    import matplotlib.pyplot as plt

    from milpdesign.model.georef import to_lonlat
    from milpdesign.model.study import load_study
    from milpdesign.report.map_figure import _lonlat_axes
    world = load_study(SITE).maps["great-lawn"]
    fig, ax = plt.subplots()
    ax.set_xlim(0, world.width_m)
    ax.set_ylim(0, world.height_m)
    _lonlat_axes(ax, world)
    xt, yt = ax.get_xticks(), ax.get_yticks()
    labels = [t.get_text() for t in ax.get_xticklabels()], [t.get_text() for t in ax.get_yticklabels()]
    plt.close(fig)
    assert len(xt) >= 2 and len(yt) >= 2 and all(s.endswith("\N{DEGREE SIGN}W") for s in labels[0])
    assert all(s.endswith("\N{DEGREE SIGN}N") for s in labels[1])
    lon = to_lonlat(world.origin, xt, np.zeros_like(xt))[0]
    lat = to_lonlat(world.origin, np.zeros_like(yt), yt)[1]
    assert np.allclose(-lon, [float(s[:-2]) for s in labels[0]], atol=1e-7)
    assert np.allclose(lat, [float(s[:-2]) for s in labels[1]], atol=1e-7)
