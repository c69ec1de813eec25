"""Mission files: a design's missions written for the tools operators fly with.

:func:`write_mission` writes into one folder (``robot<i>_<type>`` per robot, fleet order):

- ``robot<i>_<type>.plan`` (aerial robots): a QGroundControl plan (JSON; the documented Plan
  file format: ``fileType`` "Plan", ``version`` 1, ``groundStation``, ``mission`` {``version`` 2,
  ``firmwareType``, ``vehicleType``, ``cruiseSpeed``, ``hoverSpeed``, ``plannedHomePosition``
  [lat, lon, alt], ``items`` of SimpleItem}, ``geoFence`` (the zones that block aerial robots as
  exclusion polygons), ``rallyPoints``). NaN parameters ("no change") are written as null, as
  QGroundControl does.
- ``robot<i>_<type>.waypoints`` (aerial robots): the same mission as a MAVLink waypoint text file
  (``QGC WPL 110``: tab-separated ``seq current frame command p1 p2 p3 p4 lat lon alt
  autocontinue``; line 0 is the home position, as Mission Planner and pymavlink expect).
- ``mission.geojson``: every robot's path (the thinned waypoints as a LineString, with its stated
  deviation), launch point and region, and the area, holes, no-go zones and depots, in WGS84
  longitude/latitude (RFC 7946), for GIS and review on a map.
- ``waypoints.csv``: every robot's waypoints with x/y in map metres beside longitude/latitude,
  arrival time, leg speed and a reverse flag (ground robots: the waypoint list a navigation
  stack takes).

:func:`report_mission_lines` writes the missions of a study report's design into ``mission/``
beside the report and returns the README section describing them.

Longitudes and latitudes are written with 8 decimals (about 1 mm; autopilots store 1e-7 degree,
about 1 cm).
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from shapely.geometry import Polygon, mapping

from simulation.geometry import boundary_polygon

from milpdesign.decisions.mission import Mission, MissionItem, RobotMission
from milpdesign.model.front import FrontPoint
from milpdesign.model.text import csv_cell, md

MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_QUADROTOR = 2
CSV_COLUMNS = ("robot", "robot_type", "kind", "seq", "t_s", "x_m", "y_m", "lon_deg", "lat_deg", "alt_m",
               "speed_mps", "reverse")
_DEG = 8  # decimals of a degree


@dataclass
class MissionFiles:
    """A written mission: the values and the files, by role."""

    mission: Mission
    plans: list[Path]  # .plan per aerial robot
    waypoint_files: list[Path]  # QGC WPL 110 per aerial robot
    geojson: Path
    csv: Path

    @property
    def paths(self) -> list[Path]:
        return [*self.plans, *self.waypoint_files, self.geojson, self.csv]


def robot_stem(robot: RobotMission) -> str:
    return f"robot{robot.index}_{robot.robot_type}"


def _number(value: float):
    """A JSON number, or None for NaN (QGroundControl's null)."""
    return None if math.isnan(value) else round(float(value), _DEG)


def _simple_item(item: MissionItem, jump_id: int) -> dict:
    return {"autoContinue": True, "command": item.command, "doJumpId": jump_id, "frame": item.frame,
            "params": [_number(p) for p in item.params], "type": "SimpleItem"}


def _ring_latlon(mission: Mission, ring) -> list[list[float]]:
    lonlat = mission.lonlat(np.asarray(ring, float))
    return [[round(float(lat), _DEG), round(float(lon), _DEG)] for lon, lat in lonlat]


def plan_json(mission: Mission, robot: RobotMission) -> dict:
    """The QGroundControl plan of one aerial robot (see the module docstring for the fields)."""
    cruise = robot.cruise_mps
    fence = [{"inclusion": False, "polygon": _ring_latlon(mission, zone.polygon_xy), "version": 1}
             for zone in mission.world.no_go if robot.kind in zone.blocks]
    lon, lat = robot.launch_lonlat
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "milpdesign",
        "mission": {
            "version": 2,
            "firmwareType": MAV_AUTOPILOT_PX4,
            "vehicleType": MAV_TYPE_QUADROTOR,
            "cruiseSpeed": cruise,
            "hoverSpeed": cruise,
            "globalPlanAltitudeMode": 1,  # relative to home
            "plannedHomePosition": [round(lat, _DEG), round(lon, _DEG), 0],
            "items": [_simple_item(item, k + 1) for k, item in enumerate(robot.items)],
        },
        "geoFence": {"circles": [], "polygons": fence, "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def _wpl_value(value: float) -> str:
    return "nan" if math.isnan(value) else f"{value:.{_DEG}f}"


def wpl_text(robot: RobotMission) -> str:
    """The QGC WPL 110 text of one aerial robot: home (seq 0), then its items."""
    lon, lat = robot.launch_lonlat
    rows = [(0, 1, 0, 16, (0.0, 0.0, 0.0, 0.0, lat, lon, 0.0))]
    rows += [(k + 1, 0, item.frame, item.command, item.params) for k, item in enumerate(robot.items)]
    lines = ["QGC WPL 110"]
    for seq, current, frame, command, params in rows:
        lines.append("\t".join([str(seq), str(current), str(frame), str(command),
                                *(_wpl_value(p) for p in params), "1"]))
    return "\n".join(lines) + "\n"


def _lonlat_geometry(mission: Mission, geometry) -> dict:
    """A shapely geometry in map metres as a GeoJSON geometry in longitude/latitude."""
    import shapely

    def project(coords):
        lonlat = mission.lonlat(coords)
        return np.round(lonlat, _DEG)

    return mapping(shapely.transform(geometry, project))


def mission_geojson(mission: Mission) -> dict:
    """The FeatureCollection of the area, zones, depots and every robot's path, launch and region."""
    world = mission.world
    outer = boundary_polygon(world)
    area = Polygon(outer.exterior.coords, [h for h in world.holes_xy])
    features = [{"type": "Feature", "properties": {"role": "area", "map": world.name, "holes": len(world.holes_xy)},
                 "geometry": _lonlat_geometry(mission, area)}]
    for k, zone in enumerate(world.no_go):
        features.append({"type": "Feature", "properties": {"role": "no_go", "zone": k, "blocks": list(zone.blocks)},
                         "geometry": _lonlat_geometry(mission, Polygon(zone.polygon_xy))})
    for k, (x, y) in enumerate(world.starts_xy):
        lon, lat = mission.lonlat([(x, y)])[0]
        features.append({"type": "Feature", "properties": {"role": "depot", "depot": k},
                         "geometry": {"type": "Point", "coordinates": [round(lon, _DEG), round(lat, _DEG)]}})
    for robot in mission.robots:
        who = {"robot": robot.index, "robot_type": robot.robot_type, "variant": robot.variant, "kind": robot.kind}
        if robot.index < len(mission.regions) and mission.regions[robot.index] is not None \
                and not mission.regions[robot.index].is_empty:
            features.append({"type": "Feature", "properties": {"role": "region", **who},
                             "geometry": _lonlat_geometry(mission, mission.regions[robot.index])})
        lon, lat = robot.launch_lonlat
        features.append({"type": "Feature", "properties": {"role": "launch", **who},
                         "geometry": {"type": "Point", "coordinates": [round(lon, _DEG), round(lat, _DEG)]}})
        path = np.round(robot.lonlat, _DEG).tolist()
        features.append({"type": "Feature", "properties": {
            "role": "path", **who, "waypoints": len(robot.keep), "max_deviation_m": round(robot.max_deviation_m, 4),
            "tolerance_m": round(robot.tolerance_m, 4), "duration_s": round(robot.duration_s, 2),
            "length_m": round(robot.length_m, 2), "altitude_m": mission.altitude_m if robot.aerial else 0.0},
            "geometry": {"type": "LineString", "coordinates": path}})
    return {"type": "FeatureCollection", "name": f"{mission.study}: {mission.fleet.label} with {mission.planner} "
            f"on {world.name}", "features": features}


def csv_rows(mission: Mission):
    """One row per waypoint of every robot, columns as :data:`CSV_COLUMNS`."""
    for robot in mission.robots:
        alt = mission.altitude_m if robot.aerial else 0.0
        for seq, (k, (lon, lat)) in enumerate(zip(robot.keep, robot.lonlat)):
            x, y = robot.executed_xy[k]
            yield (robot.index, csv_cell(robot.robot_type), robot.kind, seq, f"{robot.t_s[seq]:.3f}", f"{x:.4f}",
                   f"{y:.4f}", f"{lon:.{_DEG}f}", f"{lat:.{_DEG}f}", f"{alt:g}", f"{robot.leg_speed_mps[seq]:.3f}",
                   int(robot.reverse[seq]))


def write_mission(mission: Mission, out_dir: Path | str) -> MissionFiles:
    """Write every file of the module docstring into ``out_dir`` (created); stale robot files of an
    earlier export with more robots are removed."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plans, wpls = [], []
    for robot in mission.robots:
        if not robot.aerial:
            continue
        plan = out / f"{robot_stem(robot)}.plan"
        plan.write_text(json.dumps(plan_json(mission, robot), indent=1, allow_nan=False) + "\n")
        wpl = out / f"{robot_stem(robot)}.waypoints"
        wpl.write_text(wpl_text(robot))
        plans.append(plan)
        wpls.append(wpl)
    for old in [*out.glob("robot*.plan"), *out.glob("robot*.waypoints")]:
        if old not in plans and old not in wpls:
            old.unlink()
    geojson = out / "mission.geojson"
    geojson.write_text(json.dumps(mission_geojson(mission), allow_nan=False) + "\n")
    table = out / "waypoints.csv"
    with table.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        writer.writerows(csv_rows(mission))
    return MissionFiles(mission, plans, wpls, geojson, table)


MISSION_FOLDER = "mission"


def report_mission_lines(mission: Mission, design: FrontPoint, out_dir: Path, role: str) -> list[str]:
    """Write ``design``'s ``mission`` into ``out_dir/mission`` (regenerated with the report) and
    return the README section: what was written and each robot's waypoints and deviation."""
    map_name = mission.world.name
    files = write_mission(mission, Path(out_dir) / MISSION_FOLDER)
    origin = mission.world.origin
    rows = ["| robot | type | waypoints | executed samples | within (m) of the executed path | files |",
            "| --- | --- | --- | --- | --- | --- |"]
    for robot in mission.robots:
        own = [f"`{robot_stem(robot)}.plan`", f"`{robot_stem(robot)}.waypoints`"] if robot.aerial else []
        rows.append(f"| {robot.index} | {md(robot.robot_type)} {md(robot.variant)} ({robot.kind}) | "
                    f"{len(robot.keep)} | "
                    f"{len(robot.executed_xy):,} | {robot.max_deviation_m:.2f} | {', '.join(own) or 'GeoJSON, CSV'} |")
    return [f"## Mission files ({MISSION_FOLDER}/)", "",
            f"{role[0].upper() + role[1:]} is {md(design.fleet_label)} with {design.planner}. Its missions on "
            f"map {md(map_name)} (an area given in longitude/latitude, projected to {origin.crs}) are in "
            f"`{MISSION_FOLDER}/`. "
            "Each aerial robot has a QGroundControl plan (`.plan`) and the same mission as a MAVLink waypoint file "
            f"(`.waypoints`, `QGC WPL 110`), with a takeoff to {mission.altitude_m:g} m above home, the planned "
            "speed, the waypoints and a return to launch. For the whole fleet, `mission.geojson` holds the paths, "
            "regions, area, zones and depots in WGS84, and `waypoints.csv` the waypoints with longitude/latitude "
            "beside the map's x/y metres, arrival times and leg speeds. Each path is the executed one (waypoints "
            "joined by Reeds-Shepp curves, detours round what blocks the robot) thinned to at most "
            f"{mission.max_waypoints} waypoints"
            + ("; ground robots' legs never cut into a hole or a zone that blocks them"
               if any(not r.aerial for r in mission.robots) else "")
            + ". The climb and the return leg are not part of the simulated run.", "", *rows, "",
            f"Run {mission.run_key[:12]}; {len(files.paths)} files."]
