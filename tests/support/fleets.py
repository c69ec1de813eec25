"""Robot specs straight from the paper's catalog tables, for simulation tests.

Kept independent of milpdesign's catalog loader so that simulation tests stay simulation-only.
"""
from __future__ import annotations

from simulation.model import RobotSpec

_SENSING = {  # r_s, lambda_base, sigma_d, beta_v, P_req
    "aerial_m": (12.0, 0.95, 8.0, 0.004, 20.0),
    "aerial_l": (40.0, 0.98, 30.0, 0.02, 68.0),
    "ground": (30.0, 0.99, 26.0, 0.02, 35.0),
}
_ACTUATION = {  # v_max, a_lat, a_lon, r_turn, turn_rate, c_vel, c_acc, P_idle
    ("aerial_m", "V1"): (10.0, 1.5, 2.0, 1.0, 1.0, 4.0, 7.0, 50.0),
    ("aerial_m", "V2"): (13.0, 1.5, 2.0, 1.0, 1.0, 5.0, 9.0, 70.0),
    ("aerial_l", "V1"): (20.0, 2.0, 4.0, 3.0, 1.5, 10.0, 20.0, 250.0),
    ("aerial_l", "V2"): (16.0, 1.5, 3.0, 3.0, 1.5, 8.0, 14.0, 200.0),
    ("ground", "V1"): (5.0, 1.5, 1.0, 1.0, 1.0, 1.0, 3.0, 150.0),
    ("ground", "V2"): (7.0, 1.5, 1.0, 1.0, 1.0, 3.0, 5.0, 200.0),
}


def robot(robot_type: str, variant: str = "V1") -> RobotSpec:
    v, a_lat, a_lon, r_turn, w, c_vel, c_acc, p_idle = _ACTUATION[(robot_type, variant)]
    r_s, lam, sigma, beta, p_req = _SENSING[robot_type]
    return RobotSpec(robot_type, variant, v, a_lat, a_lon, r_turn, w, c_vel, c_acc, p_idle, p_req,
                     r_s, lam, sigma, beta)

