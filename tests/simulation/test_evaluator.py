"""Analytic cases, invariants and a polygon cross-check for simulation.evaluator."""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.special import erf

from simulation.evaluator import (
    Evaluation,
    coverage_curve,
    evaluate,
    exact_coverage_fraction,
    exposure_curves,
    first_visit_times_s,
    raster_shape,
)
from simulation.geometry import free_area_m2
from simulation.model import MapSpec, Trajectory
from tests.support.fleets import robot

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


def path(x_m, y_m, speed_mps: float = 1.0, t0_s: float = 0.0) -> Trajectory:
    """A trajectory along the polyline (x, y) at constant speed; heading/accel/energy unused."""
    x_m, y_m = np.asarray(x_m, float), np.asarray(y_m, float)
    s_m = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x_m), np.diff(y_m)))])
    z = np.zeros_like(x_m)
    return Trajectory(t0_s + s_m / speed_mps, x_m, y_m, z, z + speed_mps, z, z)


def hover(x_m: float, y_m: float, duration_s: float, n: int = 11) -> Trajectory:
    t = np.linspace(0.0, duration_s, n)
    z = np.zeros(n)
    return Trajectory(t, z + x_m, z + y_m, z, z, z, z)


def line(x0, y0, x1, y1, step_m: float = 1.0, speed_mps: float = 1.0) -> Trajectory:
    n = max(2, math.ceil(math.hypot(x1 - x0, y1 - y0) / step_m) + 1)
    return path(np.linspace(x0, x1, n), np.linspace(y0, y1, n), speed_mps)


def cell_centres(world: MapSpec, cell_m: float):
    n_rows, n_cols, ch, cw = raster_shape(world, cell_m)
    return np.meshgrid((np.arange(n_cols) + 0.5) * cw, (np.arange(n_rows) + 0.5) * ch)


def segment_distance(cx, cy, x0, y0, x1, y1):
    dx, dy = x1 - x0, y1 - y0
    s = np.clip(((cx - x0) * dx + (cy - y0) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
    return np.hypot(cx - x0 - s * dx, cy - y0 - s * dy)


# ------------------------------------------------------------------------------ coverage
def test_straight_swath_matches_capsule_area_and_membership():
    world = MapSpec("m", 200.0, 100.0)
    r_m, length_m = 12.0, 120.0
    traj = line(40.0, 50.3, 40.0 + length_m, 50.3, step_m=1.0, speed_mps=5.0)
    first = first_visit_times_s(world, [traj], [r_m], cell_m=2.0)
    covered = np.isfinite(first)
    expected = (2 * r_m * length_m + math.pi * r_m**2) / free_area_m2(world)
    # raster error: about half a cell times the perimeter, far less on average; bound generously
    assert abs(covered.mean() - expected) < 0.2 * (2 * length_m + 2 * math.pi * r_m) * 2.0 / free_area_m2(world)
    # membership is exact: a centre is covered iff within r of the segment (up to 0.02 m slack)
    cx, cy = cell_centres(world, 2.0)
    dist = segment_distance(cx, cy, 40.0, 50.3, 40.0 + length_m, 50.3)
    assert np.all(covered[dist <= r_m - 0.02])
    assert not np.any(covered[dist > r_m])


def test_sparse_samples_are_densified_so_the_swath_has_no_gaps():
    world = MapSpec("m", 100.0, 60.0)
    traj = line(10.0, 30.0, 90.0, 30.0, step_m=20.0)  # 5 samples, 20 m apart
    first = first_visit_times_s(world, [traj], [5.0], cell_m=1.0)
    cx, cy = cell_centres(world, 1.0)
    dist = segment_distance(cx, cy, 10.0, 30.0, 90.0, 30.0)
    assert np.all(np.isfinite(first[dist <= 5.0 - 0.01]))
    assert not np.any(np.isfinite(first[dist > 5.0]))


@pytest.mark.parametrize("r_m, step_m", [(8.0, 0.7), (15.0, 0.4), (15.0, 7.0)])  # as is, thinned, densified
def test_first_entry_time_along_a_straight_segment_is_exact(r_m, step_m):
    world = MapSpec("m", 100.0, 40.0)
    v_mps = 4.0
    traj = line(0.0, 20.0, 100.0, 20.0, step_m=step_m, speed_mps=v_mps)
    first = first_visit_times_s(world, [traj], [r_m], cell_m=2.0)
    cx, cy = cell_centres(world, 2.0)
    dy = np.abs(cy - 20.0)
    inside = dy <= r_m - 0.01
    entry_x = np.maximum(cx - np.sqrt(np.maximum(r_m**2 - dy**2, 0.0)), 0.0)
    np.testing.assert_allclose(first[inside], entry_x[inside] / v_mps, atol=1e-9)


def test_disk_at_time_zero_covers_pi_r2():
    world = MapSpec("m", 100.0, 100.0)
    r_m = 20.0
    first = first_visit_times_s(world, [hover(50.2, 49.7, 30.0)], [r_m], cell_m=1.0)
    assert abs(np.isfinite(first).mean() - math.pi * r_m**2 / free_area_m2(world)) < 0.002
    assert np.all(first[np.isfinite(first)] == 0.0)
    single = Trajectory(*(np.array([v]) for v in (0.0, 50.2, 49.7, 0.0, 0.0, 0.0, 0.0)))
    np.testing.assert_array_equal(first_visit_times_s(world, [single], [r_m], cell_m=1.0), first)


def test_fleet_first_visit_is_the_minimum_over_robots():
    world = MapSpec("m", 120.0, 80.0)
    a = line(0.0, 30.0, 120.0, 30.0, speed_mps=2.0)
    b = line(120.0, 50.0, 0.0, 50.0, speed_mps=3.0)
    both = first_visit_times_s(world, [a, b], [12.0, 9.0])
    only_a = first_visit_times_s(world, [a], [12.0])
    only_b = first_visit_times_s(world, [b], [9.0])
    np.testing.assert_array_equal(both, np.minimum(only_a, only_b))
    assert np.any(only_a < only_b) and np.any(only_b < only_a)


def test_robots_outside_the_map_cover_only_what_their_disk_reaches():
    world = MapSpec("m", 100.0, 100.0)
    far = first_visit_times_s(world, [hover(-100.0, -100.0, 5.0), line(-50.0, 300.0, 150.0, 300.0)], [20.0, 20.0])
    assert not np.any(np.isfinite(far))
    very_far = first_visit_times_s(world, [hover(1e12, -1e12, 5.0), hover(50.0, 50.0, 5.0)], [20.0, 0.0])
    assert not np.any(np.isfinite(very_far))  # no int overflow far away; a point sensor covers nothing
    edge = first_visit_times_s(world, [line(-30.0, -10.0, 130.0, -10.0, speed_mps=2.0)], [20.0], cell_m=1.0)
    assert abs(np.isfinite(edge).mean() - 10.0 * 100.0 / free_area_m2(world)) < 0.002
    assert np.all(np.isfinite(edge[:10])) and not np.any(np.isfinite(edge[10:]))


def curvy_fleet():
    """Three robots on loops, spirals and a zig-zag, with reversing and hovering stretches."""
    s = np.linspace(0.0, 1.0, 1500)
    loop = path(200 + 150 * np.cos(2 * np.pi * s), 400 + 300 * np.sin(4 * np.pi * s), 8.0)
    spiral_theta = np.linspace(0.0, 8 * np.pi, 2500)
    rad = 10.0 + 18.0 * spiral_theta / (2 * np.pi)
    spiral = path(120 + rad * np.cos(spiral_theta), 600 + rad * np.sin(spiral_theta), 12.0)
    zz_x = np.concatenate([np.linspace(20, 380, 360), np.linspace(380, 300, 80), np.full(20, 300.0),
                           np.linspace(300, 40, 260)])
    zz_y = np.concatenate([100 + 60 * np.sin(np.linspace(0, 6 * np.pi, 360)), np.full(80, 100.0),
                           np.full(20, 100.0), np.linspace(100, 250, 260)])
    zigzag = path(zz_x, zz_y, 4.0)
    zigzag.v_mps[360:440] *= -1.0  # reversing stretch
    robots = [robot("aerial_m"), robot("aerial_l"), robot("ground")]
    return MapSpec("curvy", 400.0, 800.0, targets_xy=((200.0, 400.0), (120.0, 600.0), (390.0, 790.0),
                                                      (300.0, 100.0))), robots, [loop, spiral, zigzag]


def test_raster_agrees_with_shapely_union_on_curvy_fleet():
    world, robots, trajs = curvy_fleet()
    radii = [r.sensing_radius_m for r in robots]
    raster = np.isfinite(first_visit_times_s(world, trajs, radii, cell_m=2.0)).mean()
    exact = exact_coverage_fraction(world, trajs, radii)
    assert 0.2 < exact < 0.9
    assert abs(raster - exact) < 0.005


def test_coverage_curve_is_a_non_decreasing_step_function():
    t_s, fraction = coverage_curve(np.array([[3.0, np.inf], [1.0, 1.0]]))
    np.testing.assert_array_equal(t_s, [1.0, 1.0, 3.0])
    np.testing.assert_array_equal(fraction, [0.25, 0.5, 0.75])
    world, robots, trajs = curvy_fleet()
    t_s, fraction = coverage_curve(first_visit_times_s(world, trajs, [r.sensing_radius_m for r in robots]))
    assert np.all(np.diff(t_s) >= 0) and np.all(np.diff(fraction) > 0)


# ------------------------------------------------------------------------------ detection
def test_hovering_robot_accumulates_lambda_f_d_times_t():
    rob = robot("aerial_l")  # r_s 40, sigma 30, lambda 0.98
    duration_s = 120.0
    for d_m in (0.0, 17.0, 39.5):
        traj = hover(100.0 + d_m, 100.0, duration_s)
        e = exposure_curves([(100.0, 100.0)], [rob], [traj], np.array([0.0, 60.0, 120.0, 200.0]))
        rate = rob.lambda_base_per_s * math.exp(-d_m**2 / (2 * rob.sigma_d_m**2))
        np.testing.assert_allclose(e[0], [0.0, 60 * rate, 120 * rate, 120 * rate], rtol=1e-12)
    beyond = exposure_curves([(100.0, 100.0)], [rob], [hover(140.5, 100.0, duration_s)], np.array([200.0]))
    assert beyond[0, 0] == 0.0


def test_moving_robot_exposure_includes_speed_degradation():
    rob = robot("ground")  # r_s 30, sigma 26, beta 0.02
    d_m, v_mps = 15.0, 5.0
    theta = np.linspace(0.0, 2 * np.pi, 400)  # circle of radius d around the target, 0.24 m steps
    circle = path(50 + d_m * np.cos(theta), 50 + d_m * np.sin(theta), v_mps)
    duration_s = circle.duration_s
    e = exposure_curves([(50.0, 50.0)], [rob], [circle], np.array([duration_s]))[0, 0]
    expected = (rob.lambda_base_per_s * math.exp(-d_m**2 / (2 * rob.sigma_d_m**2))
                * math.exp(-rob.beta_v_s_per_m * v_mps) * duration_s)
    assert e == pytest.approx(expected, rel=1e-12)
    reversing = Trajectory(circle.t_s, circle.x_m, circle.y_m, circle.heading_rad, -circle.v_mps,
                           circle.a_mps2, circle.energy_wh)
    assert exposure_curves([(50.0, 50.0)], [rob], [reversing], np.array([duration_s]))[0, 0] == pytest.approx(e)


@pytest.mark.parametrize("step_m", [1.0, 0.37])
def test_straight_pass_matches_closed_form_with_disk_edge(step_m):
    rob = robot("aerial_m")  # r_s 12, sigma 8: f jumps from 0.32 to 0 at the edge
    b_m, v_mps = 5.0, 10.0
    traj = line(0.0, 50.0 + b_m, 100.0, 50.0 + b_m, step_m=step_m, speed_mps=v_mps)
    e = exposure_curves([(50.3, 50.0)], [rob], [traj], np.array([traj.duration_s]))[0, 0]
    half_chord = math.sqrt(rob.sensing_radius_m**2 - b_m**2)
    sigma = rob.sigma_d_m
    along = sigma * math.sqrt(2 * math.pi) * erf(half_chord / (sigma * math.sqrt(2)))
    expected = (rob.lambda_base_per_s * math.exp(-b_m**2 / (2 * sigma**2)) * along
                * math.exp(-rob.beta_v_s_per_m * v_mps) / v_mps)
    assert e == pytest.approx(expected, rel=2e-3)


def test_time_to_detect_inverts_linear_exposure():
    rob = robot("ground")
    world = MapSpec("m", 100.0, 100.0, targets_xy=((50.0, 50.0), (60.0, 50.0), (99.0, 99.0)))
    ev = evaluate(world, [rob], [hover(50.0, 50.0, 300.0)], dt_s=1.0)
    for delta in (0.5, 0.9, 0.999):
        rate0 = rob.lambda_base_per_s
        rate1 = rob.lambda_base_per_s * math.exp(-100.0 / (2 * rob.sigma_d_m**2))
        assert ev.time_to_detect_s(1, delta) == pytest.approx(-math.log(1 - delta) / rate0, rel=1e-9)
        assert ev.time_to_detect_s(2, delta) == pytest.approx(-math.log(1 - delta) / rate1, rel=1e-9)
        assert ev.time_to_detect_s(3, delta) == math.inf  # the corner target is beyond r_s
    assert ev.time_to_detect_s(4, 0.5) == math.inf
    assert ev.time_to_detect_s(0, 0.5) == 0.0


def test_unreachable_detection_is_inf_and_counts_stay_zero():
    world = MapSpec("m", 400.0, 800.0, targets_xy=((390.0, 790.0),))
    ev = evaluate(world, [robot("aerial_m")], [line(0.0, 0.0, 200.0, 0.0, speed_mps=10.0)])
    assert ev.time_to_detect_s(1, 0.5) == math.inf
    assert not np.any(ev.detected_counts(0.5))
    assert ev.exposure.shape == (1, len(ev.exposure_t_s))


def test_map_without_targets():
    world = MapSpec("empty", 100.0, 50.0)
    ev = evaluate(world, [robot("ground")], [line(0.0, 25.0, 100.0, 25.0, speed_mps=5.0)])
    assert ev.exposure.shape == (0, len(ev.exposure_t_s))
    assert ev.time_to_detect_s(1, 0.9) == math.inf and ev.time_to_detect_s(0, 0.9) == 0.0
    assert np.all(ev.detected_counts(0.9) == 0)
    back = Evaluation.from_dict(json.loads(json.dumps(ev.to_dict(), allow_nan=False)))
    assert back.exposure.shape == ev.exposure.shape


# ------------------------------------------------------------------------------ evaluate
def test_evaluate_curves_are_monotone_and_consistent():
    world, robots, trajs = curvy_fleet()
    ev = evaluate(world, robots, trajs)
    finite = np.isfinite(ev.coverage_times_s)
    assert np.all(np.diff(ev.coverage_times_s[finite]) >= 0)
    assert np.all(finite[: int(ev.final_coverage * 1000)]) and not np.any(finite[int(ev.final_coverage * 1000) + 1:])
    assert np.all(np.diff(ev.exposure, axis=1) >= 0)
    for delta in (0.5, 0.95):
        assert np.all(np.diff(ev.detected_counts(delta)) >= 0)
    assert ev.exposure_t_s[0] == 0.0 and ev.exposure_t_s[-1] >= max(t.duration_s for t in trajs)
    assert ev.exposure_t_s[-2] < max(t.duration_s for t in trajs)
    # time_to_detect agrees with the counts on the grid: >= k at the next grid point, < k before
    counts = ev.detected_counts(0.9)
    assert counts[-1] >= 2
    for k in range(1, 5):
        t_k = ev.time_to_detect_s(k, 0.9)
        if math.isfinite(t_k):
            j = int(np.searchsorted(ev.exposure_t_s, t_k, side="left"))
            assert counts[j] >= k and (j == 0 or counts[j - 1] < k)
        else:
            assert counts[-1] < k


def test_time_to_coverage_is_exact_on_the_grid():
    world, robots, trajs = curvy_fleet()
    first = first_visit_times_s(world, trajs, [r.sensing_radius_m for r in robots])
    ev = evaluate(world, robots, trajs)
    t_sorted = np.sort(first[np.isfinite(first)])
    n_cells = first.size
    assert ev.final_coverage > 0.35
    for f in (0.001, 0.1, 0.25, 0.333, math.floor(ev.final_coverage * 1000) / 1000):
        assert ev.time_to_coverage_s(f) == t_sorted[math.ceil(round(f * n_cells, 6)) - 1]
    assert ev.time_to_coverage_s(0.0) == 0.0
    assert ev.time_to_coverage_s(min(1.0, ev.final_coverage + 0.002)) == math.inf
    # off-grid fractions round up (never an early answer)
    assert ev.time_to_coverage_s(0.2501) == ev.time_to_coverage_s(0.251)


def test_round_trip_through_json():
    world, robots, trajs = curvy_fleet()
    ev = evaluate(world, robots, trajs)
    text = json.dumps(ev.to_dict(), allow_nan=False)
    back = Evaluation.from_dict(json.loads(text))
    np.testing.assert_array_equal(back.coverage_times_s, ev.coverage_times_s)
    np.testing.assert_array_equal(back.exposure, ev.exposure)
    assert back.final_coverage == ev.final_coverage
    assert back.time_to_detect_s(2, 0.9) == ev.time_to_detect_s(2, 0.9)


def test_bad_input_raises_value_error():
    world = MapSpec("m", 100.0, 100.0)
    good = hover(10.0, 10.0, 5.0)
    with pytest.raises(ValueError):
        evaluate(world, [robot("ground")], [good, good])
    with pytest.raises(ValueError):
        evaluate(world, [], [])
    with pytest.raises(ValueError):
        first_visit_times_s(world, [good], [5.0], cell_m=0.0)
    with pytest.raises(ValueError):
        first_visit_times_s(world, [good], [-1.0])
    backwards = Trajectory(good.t_s[::-1].copy(), good.x_m, good.y_m, good.heading_rad, good.v_mps,
                           good.a_mps2, good.energy_wh)
    with pytest.raises(ValueError):
        evaluate(world, [robot("ground")], [backwards])
    ev = evaluate(world, [robot("ground")], [good])
    with pytest.raises(ValueError):
        ev.time_to_detect_s(1, 1.0)
    with pytest.raises(ValueError):
        ev.time_to_coverage_s(1.5)
    with pytest.raises(ValueError):
        Evaluation.from_dict({"coverage_fractions": [0.0]})
    blind = dataclasses.replace(robot("ground"), sigma_d_m=0.0)
    with pytest.raises(ValueError):
        exposure_curves([(0.0, 0.0)], [blind], [good], np.array([0.0]))


def brute_force_first_entry(world, traj, r_m, cell_m):
    """Reference: per cell centre, the earliest entry into the disk over every chord, exactly."""
    cx, cy = cell_centres(world, cell_m)
    cx, cy = cx.ravel()[:, None], cy.ravel()[:, None]
    x, y, t = traj.x_m, traj.y_m, traj.t_s
    if len(t) == 1:
        inside = np.hypot(cx - x[0], cy - y[0]).ravel() <= r_m
        return np.where(inside, t[0], np.inf)
    wx, wy = cx - x[None, :-1], cy - y[None, :-1]
    dx, dy = np.diff(x)[None, :], np.diff(y)[None, :]
    dd, wd, ww = dx * dx + dy * dy, wx * dx + wy * dy, wx * wx + wy * wy
    disc = wd * wd - dd * (ww - r_m * r_m)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = (wd - np.sqrt(disc)) / dd
    s = np.where(ww <= r_m * r_m, 0.0, np.where((disc >= 0) & (s >= 0) & (s <= 1) & (dd > 0), s, np.inf))
    entry = t[None, :-1] + s * np.diff(t)[None, :]
    return np.nan_to_num(entry, nan=np.inf).min(axis=1)


@pytest.mark.parametrize("seed", range(6))
def test_first_visit_matches_brute_force_on_random_paths(seed):
    rng = np.random.default_rng(seed)
    world = MapSpec("m", 60.0, 40.0)
    cell_m = [1.0, 2.0, 1.5][seed % 3]
    r_m = float(rng.uniform(1.5, 9.0))
    n = 120
    heading = np.cumsum(rng.normal(0.0, 0.6, n))
    step_m = rng.uniform(0.0, [0.5, 1.2, 4.0][seed % 3], n)  # includes hover-like and sparse steps
    step_m[rng.random(n) < 0.1] *= -1.0  # reversing
    x = np.cumsum(np.concatenate([[rng.uniform(0, 60)], step_m[:-1] * np.cos(heading[:-1])]))
    y = np.cumsum(np.concatenate([[rng.uniform(0, 40)], step_m[:-1] * np.sin(heading[:-1])]))
    t = np.cumsum(np.concatenate([[0.0], rng.uniform(0.05, 1.0, n - 1)]))  # non-uniform in time
    z = np.zeros(n)
    traj = Trajectory(t, x, y, z, z, z, z)
    ours = first_visit_times_s(world, [traj], [r_m], cell_m=cell_m).ravel()
    ref = brute_force_first_entry(world, traj, r_m, cell_m)
    cx, cy = cell_centres(world, cell_m)
    dist = np.min([segment_distance(cx.ravel(), cy.ravel(), x[i], y[i], x[i + 1], y[i + 1]) if
                   (x[i], y[i]) != (x[i + 1], y[i + 1]) else np.hypot(cx.ravel() - x[i], cy.ravel() - y[i])
                   for i in range(n - 1)], axis=0)
    tol_m = 0.01 * cell_m
    assert not np.any(np.isfinite(ours[dist > r_m]))
    sure = dist <= r_m - tol_m
    assert np.all(np.isfinite(ours[sure]))
    np.testing.assert_allclose(ours[sure], ref[sure], atol=2e-3)  # thinning's timing tolerance: 1 ms
