"""Executor: analytic straight and arc cases, cusps, feasibility invariants, energy, truncation,
and agreement of the two speed-profile backends."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from simulation.executor import energy_at_wh, execute, truncate, waypoint_poses
from simulation.speed_profile import forward_backward, max_speed_sq_profile
from tests.support.fleets import robot

ROBOT = robot("aerial_m", "V2")  # v 13, a_lat 1.5, a_lon 2, r 1, turn rate 1


def hand_energy_wh(spec, cruise_mps, accel_s, cruise_s):
    """Two constant-acceleration phases of accel_s each around a cruise phase."""
    total_s = 2 * accel_s + cruise_s
    a = cruise_mps / accel_s
    joules = ((spec.p_idle_w + spec.p_req_w) * total_s
              + spec.c_vel_ws2_per_m2 * (2 * a * a * accel_s ** 3 / 3 + cruise_mps ** 2 * cruise_s)
              + spec.c_acc_ws2_per_m * 2 * cruise_mps)
    return joules / 3600.0


def check_feasible(traj, spec, ds_m, rel=1e-9):
    dt = np.diff(traj.t_s)
    assert (dt > 0).all()
    step = np.hypot(np.diff(traj.x_m), np.diff(traj.y_m))
    assert (step <= ds_m + 1e-9).all()
    speed = np.abs(traj.v_mps)
    assert speed.max() <= spec.v_max_mps * (1 + rel)
    assert np.abs(traj.a_mps2).max() <= spec.a_lon_max_mps2 * (1 + rel)
    np.testing.assert_allclose(np.diff(traj.v_mps), traj.a_mps2[:-1] * dt, atol=1e-9)
    arc_m = 0.5 * (speed[:-1] + speed[1:]) * dt
    kappa = np.abs(np.diff(traj.heading_rad)) / arc_m
    fastest = np.maximum(speed[:-1], speed[1:])
    assert (fastest ** 2 * kappa <= spec.a_lat_max_mps2 * (1 + 1e-6 + rel) + 1e-9).all()
    assert (fastest * kappa <= spec.turn_rate_max_radps * (1 + 1e-6 + rel) + 1e-9).all()
    assert (np.diff(traj.energy_wh) >= 0).all() and traj.energy_wh[0] == 0.0
    assert traj.v_mps[0] == 0.0 and traj.v_mps[-1] == 0.0


@pytest.mark.parametrize("length_m", [300.0, 200.0, 100.0])
def test_long_straight_is_bang_coast_bang(length_m):
    traj = execute(ROBOT, (5.0, 5.0), np.array([[5.0 + length_m, 5.0]]))
    v, a = ROBOT.v_max_mps, ROBOT.a_lon_max_mps2
    accel_s, cruise_s = v / a, length_m / v - v / a
    assert cruise_s > 0
    assert traj.duration_s == pytest.approx(length_m / v + v / a, rel=1e-9)
    assert traj.energy_wh[-1] == pytest.approx(hand_energy_wh(ROBOT, v, accel_s, cruise_s), rel=1e-9)
    assert np.abs(traj.v_mps).max() == pytest.approx(v, rel=1e-12)
    np.testing.assert_allclose(traj.y_m, 5.0, atol=1e-12)
    check_feasible(traj, ROBOT, 1.0)


@pytest.mark.parametrize("length_m", [5.0, 42.0, 84.0])
def test_short_straight_is_triangular(length_m):
    traj = execute(ROBOT, (0.0, 0.0), np.array([[0.0, length_m]]), ds_m=0.7)
    a = ROBOT.a_lon_max_mps2
    peak = np.sqrt(a * length_m)
    assert peak < ROBOT.v_max_mps
    assert traj.duration_s == pytest.approx(2 * np.sqrt(length_m / a), rel=1e-9)
    assert np.abs(traj.v_mps).max() == pytest.approx(peak, rel=1e-9)
    assert traj.energy_wh[-1] == pytest.approx(hand_energy_wh(ROBOT, peak, peak / a, 0.0), rel=1e-9)


@pytest.mark.parametrize("radius_m, a_lat, expected", [
    (1.0, 1.5, "turn_rate"), (20.0, 1.5, "lateral"), (20.0, 50.0, "v_max")])
def test_circle_arc_cruise_speed(radius_m, a_lat, expected):
    spec = replace(ROBOT, r_turn_m=radius_m, a_lat_max_mps2=a_lat)
    limits = {"v_max": spec.v_max_mps, "lateral": np.sqrt(a_lat * radius_m),
              "turn_rate": spec.turn_rate_max_radps * radius_m}
    cruise = min(limits.values())
    assert limits[expected] == cruise
    angles = np.arange(1, 301) * 0.1 - np.pi / 2  # 30 rad of circle (600 m at R = 20 m), CCW
    centre = np.array([0.0, radius_m])
    waypoints = centre + radius_m * np.column_stack([np.cos(angles), np.sin(angles)])
    traj = execute(spec, (0.0, 0.0), waypoints)
    middle = (traj.t_s > 0.3 * traj.duration_s) & (traj.t_s < 0.7 * traj.duration_s)
    np.testing.assert_allclose(np.hypot(traj.x_m[middle] - centre[0], traj.y_m[middle] - centre[1]),
                               radius_m, rtol=1e-9)
    np.testing.assert_allclose(traj.v_mps[middle], cruise, rtol=1e-9)
    check_feasible(traj, spec, 1.0)


def test_cusp_stops_and_reverses():
    """Back and forth along a line: the robot must stop where it changes gear."""
    traj = execute(ROBOT, (0.0, 0.0), np.array([[30.0, 0.0], [20.0, 0.0], [40.0, 0.0]]))
    reverse = traj.v_mps < 0
    assert reverse.any() and (traj.v_mps > 0).any()
    sign = np.sign(traj.v_mps)
    nonzero = np.flatnonzero(sign != 0)
    flips = nonzero[1:][sign[nonzero[1:]] != sign[nonzero[:-1]]]
    assert len(flips) >= 2
    for k in flips:  # a zero-speed sample sits between every change of direction
        assert (traj.v_mps[nonzero[np.searchsorted(nonzero, k) - 1]:k] == 0).any()
    first_at_30 = np.flatnonzero(np.hypot(traj.x_m - 30.0, traj.y_m) < 1e-9)[0]
    assert traj.v_mps[first_at_30] == 0.0  # the first visit of (30, 0) is where it reverses
    check_feasible(traj, ROBOT, 1.0)


def test_random_tour_is_feasible_and_energy_monotone():
    rng = np.random.default_rng(11)
    waypoints = rng.uniform(0, 200, size=(40, 2))
    for spec in (robot("ground", "V1"), robot("aerial_l", "V1")):
        traj = execute(spec, (100.0, 0.0), waypoints, ds_m=0.8)
        check_feasible(traj, spec, 0.8)
        for wp in waypoints:  # passes through every waypoint
            assert np.hypot(traj.x_m - wp[0], traj.y_m - wp[1]).min() < 1e-6


@pytest.mark.parametrize("waypoints", [np.zeros((0, 2)), np.array([[3.0, 4.0], [3.0, 4.0]])])
def test_no_motion_gives_one_sample(waypoints):
    traj = execute(ROBOT, (3.0, 4.0), waypoints)
    assert len(traj.t_s) == 1 and traj.duration_s == 0.0 and traj.energy_wh[-1] == 0.0
    assert (traj.x_m[0], traj.y_m[0]) == (3.0, 4.0)
    assert energy_at_wh(traj, 10.0) == 0.0 and len(truncate(traj, 1.0).t_s) == 1


def test_duplicate_waypoints_are_ignored():
    base = execute(ROBOT, (0.0, 0.0), np.array([[10.0, 0.0], [10.0, 10.0]]))
    dup = execute(ROBOT, (0.0, 0.0), np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [10.0, 10.0]]))
    assert dup.duration_s == pytest.approx(base.duration_s, rel=1e-12)


def test_heading_rules():
    poses = waypoint_poses((0.0, 0.0), np.array([[10.0, 0.0], [10.0, 10.0]]))
    np.testing.assert_allclose(poses[:, 2], [0.0, np.pi / 4, np.pi / 2])
    poses = waypoint_poses((0.0, 0.0), np.array([[10.0, 0.0], [10.0, 10.0]]), "towards_next")
    np.testing.assert_allclose(poses[:, 2], [0.0, np.pi / 2, np.pi / 2])
    reversal = waypoint_poses((0.0, 0.0), np.array([[10.0, 0.0], [5.0, 0.0]]))
    assert reversal[1, 2] == 0.0  # exact reversal keeps the incoming heading


def tour():
    rng = np.random.default_rng(12)
    return execute(ROBOT, (0.0, 0.0), rng.uniform(0, 60, size=(12, 2)))


def test_truncation_consistency():
    traj = tour()
    rng = np.random.default_rng(13)
    for tau in np.concatenate([rng.uniform(0, traj.duration_s, 50), traj.t_s[[5, 100]]]):
        cut = truncate(traj, tau)
        assert cut.t_s[-1] == pytest.approx(tau, abs=1e-12)
        assert cut.energy_wh[-1] == energy_at_wh(traj, tau)
        assert traj.energy_wh[0] <= cut.energy_wh[-1] <= traj.energy_wh[-1]
        assert len(cut.t_s) == np.searchsorted(traj.t_s, tau, side="left") + 1 or tau in traj.t_s
    assert energy_at_wh(traj, 0.0) == 0.0
    assert energy_at_wh(traj, 2 * traj.duration_s) == traj.energy_wh[-1]  # powered down when done
    assert truncate(traj, 2 * traj.duration_s) is traj
    with pytest.raises(ValueError):
        energy_at_wh(traj, -1.0)
    with pytest.raises(ValueError):
        truncate(traj, float("nan"))


def test_truncated_state_is_exact_on_the_continuous_motion():
    """The cut sample must not depend on the sampling: compare ds = 1 m with ds = 0.37 m."""
    waypoints = np.random.default_rng(14).uniform(0, 60, size=(12, 2))
    coarse = execute(ROBOT, (0.0, 0.0), waypoints, ds_m=1.0)
    fine = execute(ROBOT, (0.0, 0.0), waypoints, ds_m=0.37)
    assert fine.duration_s == pytest.approx(coarse.duration_s, rel=1e-9)
    for tau in np.linspace(0.1, coarse.duration_s - 0.1, 37):
        a, b = truncate(coarse, tau), truncate(fine, tau)
        for field in ("x_m", "y_m", "heading_rad", "v_mps"):
            assert getattr(a, field)[-1] == pytest.approx(getattr(b, field)[-1], abs=1e-6)
        # energy between samples is interpolated linearly: off by <= c_vel a^2 dt^3 / 12 (dt <= 1 s)
        bound_wh = ROBOT.c_vel_ws2_per_m2 * ROBOT.a_lon_max_mps2 ** 2 / 12 / 3600
        assert a.energy_wh[-1] == pytest.approx(b.energy_wh[-1], abs=2 * bound_wh)


def test_forward_backward_is_the_maximal_feasible_profile():
    rng = np.random.default_rng(15)
    ds = rng.uniform(0.2, 1.0, 300)
    b_max = rng.uniform(0.0, 50.0, 301)
    b_max[[0, -1]] = 0.0
    b = forward_backward(ds, b_max, 1.5)
    assert (b <= b_max + 1e-12).all() and (np.abs(np.diff(b)) <= 3.0 * ds + 1e-9).all()
    # maximal: raising any sample breaks a constraint
    tight_limit = b >= b_max - 1e-9
    tight_up = np.append(np.diff(b) <= -3.0 * ds + 1e-9, False)  # next sample is a ramp end
    tight_down = np.insert(np.diff(b) >= 3.0 * ds - 1e-9, 0, False)
    assert (tight_limit | tight_up | tight_down).all()


SHAPES = {
    "straight": np.array([[150.0, 0.0]]),
    "curved": np.array([[20.0, 0.0], [25.0, 8.0], [15.0, 20.0], [30.0, 35.0]]),
    "cusped": np.array([[30.0, 0.0], [18.0, 0.0], [25.0, 6.0]]),
}


@pytest.mark.parametrize("backend", ["casadi", "cvxpy"])
@pytest.mark.parametrize("shape", SHAPES)
def test_backends_agree(shape, backend):
    fb = execute(ROBOT, (0.0, 0.0), SHAPES[shape], backend="forward_backward")
    convex = execute(ROBOT, (0.0, 0.0), SHAPES[shape], backend=backend)
    assert convex.duration_s == pytest.approx(fb.duration_s, rel=5e-3)
    assert convex.energy_wh[-1] == pytest.approx(fb.energy_wh[-1], rel=1e-2)
    assert convex.duration_s >= fb.duration_s * (1 - 1e-6)  # forward-backward is optimal
    # Clarabel's answer, projected onto the feasible set, keeps ~1e-9 relative float noise in a_lon
    # on the sub-millimetre intervals the kink insertion creates.
    check_feasible(convex, ROBOT, 1.0, rel=1e-9 if backend == "casadi" else 1e-8)


def test_bad_inputs():
    with pytest.raises(ValueError):
        execute(ROBOT, (0.0, 0.0), np.zeros((3, 3)))
    with pytest.raises(ValueError):
        execute(ROBOT, (0.0, 0.0), np.array([[np.nan, 1.0]]))
    with pytest.raises(ValueError):
        execute(ROBOT, (0.0, 0.0), np.array([[1.0, 1.0]]), backend="topp")
    with pytest.raises(ValueError):
        execute(ROBOT, (0.0, 0.0), np.array([[1.0, 1.0]]), ds_m=0.0)
    with pytest.raises(ValueError):
        execute(replace(ROBOT, r_turn_m=0.0), (0.0, 0.0), np.array([[1.0, 1.0]]))
    with pytest.raises(ValueError):
        max_speed_sq_profile(np.ones(3), np.ones(3), 1.0)


def test_nearly_collinear_lane_is_flown_straight():
    """A lane of cells along a slightly slanted edge (0.2 m over 300 m): merged into one straight
    leg, it takes the bang-coast-bang time; joined waypoint by waypoint it stops at every one."""
    x = np.arange(0.0, 301.0, 16.7)
    lane = np.column_stack([x, 0.2 * x / 300.0 + 0.01 * np.sin(x)])
    merged = execute(ROBOT, (0.0, 0.0), lane[1:])
    end = lane[-1]
    straight = execute(ROBOT, (0.0, 0.0), end[None, :])
    assert merged.duration_s == pytest.approx(straight.duration_s, rel=1e-9)
    joined = execute(ROBOT, (0.0, 0.0), lane[1:], merge_tolerance_m=0.0)
    assert joined.duration_s > 2.0 * merged.duration_s


def test_merge_keeps_turns_and_revisits():
    from simulation.executor import merge_collinear
    zigzag = np.array([[10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 20.0]])  # 90-degree turns
    assert np.array_equal(merge_collinear((0.0, 0.0), zigzag, 1.0), zigzag)
    back = np.array([[30.0, 0.0], [20.0, 0.05], [40.0, 0.0]])  # doubling back inside the tolerance
    assert np.array_equal(merge_collinear((0.0, 0.0), back, 1.0), back)
    assert np.array_equal(merge_collinear((0.0, 0.0), zigzag, 0.0), zigzag)
