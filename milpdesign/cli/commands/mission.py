"""``milpdesign mission``: one design's missions as QGroundControl .plan, QGC WPL 110, GeoJSON and CSV."""
from __future__ import annotations

from milpdesign.cli import args as cli_args, common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "mission", "one design's missions: QGroundControl .plan, QGC WPL 110, GeoJSON, CSV")
    p.add_argument("study", help="a study whose map is georeferenced (an area in longitude/latitude)")
    p.add_argument("--planner", type=cli_args.planner, required=True, help="one of the study's planners")
    common.add_fleet(p)
    p.add_argument("--map", default=None, help="map name (default: the first task map)")
    p.add_argument("--out", type=cli_args.output_dir, required=True, metavar="DIR", help="folder for the files")
    p.add_argument("--altitude-m", type=cli_args.positive, default=40.0, help="flight altitude above home (aerial)")
    p.add_argument("--max-waypoints", type=cli_args.waypoint_budget, default=500, help="waypoint budget per robot")
    p.add_argument("--tolerance-m", type=cli_args.positive, default=0.5,
                   help="deviation from the executed path the thinning starts from")
    common.add_data(p)
    common.add_force(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import mission
    study, catalog = common.load_study(args), common.load_catalog(args)
    fleet = common.catalog_fleet(args, study, catalog)
    robots = [f"robot{i}_{t}.{ext}" for i, (t, _) in enumerate(fleet.robots()) for ext in ("plan", "waypoints")]
    common.guard(args, study, files=[args.out / n for n in ("mission.geojson", "waypoints.csv", *robots)])
    written = mission(study, args.planner, fleet, out=args.out, map=args.map,
                      altitude_m=args.altitude_m, max_waypoints=args.max_waypoints, tolerance_m=args.tolerance_m,
                      catalog=catalog, force=args.force)
    for robot in written.mission.robots:
        print(f"robot {robot.index} {robot.robot_type} {robot.variant}: {len(robot.keep)} waypoints, within "
              f"{robot.max_deviation_m:.2f} m of the executed path ({len(robot.executed_xy)} samples)")
    print(f"wrote {len(written.paths)} files to {args.out} (run {written.mission.run_key[:12]})")
    return 0
