"""``milpdesign robot``: the least-cost battery for one robot carrying a given energy."""
from __future__ import annotations

import json
import sys

from milpdesign.cli import args as cli_args, common


def add_parser(subparsers) -> None:
    p = common.command(subparsers, "robot", "least-cost battery for one robot carrying a given energy")
    p.add_argument("type", help="a robot type of the catalog, e.g. aerial_m")
    p.add_argument("variant", help="actuation variant, e.g. V1")
    p.add_argument("--energy-wh", type=cli_args.finite_non_negative, required=True,
                   help="energy the robot must carry (Wh)")
    common.add_json(p, "the battery, cost and mass")
    common.add_data(p)
    p.set_defaults(func=handle)


def handle(args) -> int:
    from milpdesign.api import InfeasibleRobot, design_robot
    catalog = common.load_catalog(args)
    catalog.actuation_module(args.type, args.variant)  # InputError naming what the catalog has
    try:
        r = design_robot(catalog, args.type, args.variant, args.energy_wh)
    except InfeasibleRobot as exc:
        print(str(exc), file=sys.stderr)
        return 1
    result = {"robot_type": r.robot_type, "variant": r.variant, "battery": r.battery,
              "capacity_wh": r.capacity_wh, "cost_usd": r.cost_usd, "mass_kg": r.mass_kg, "m_max_kg": r.m_max_kg}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{r.robot_type} {r.variant} carrying {r.capacity_wh:g} Wh: battery {r.battery} "
              f"{r.capacity_wh:g} Wh, cost {r.cost_usd:.2f} USD, mass {r.mass_kg:.3f} kg (m_max {r.m_max_kg:g} kg)")
    return 0
