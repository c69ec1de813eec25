"""AGD planner: adaptive grid (channel formula, plain-grid limit, coverage, no worse than a
bounding-box grid) and the full plan (partition, shares, completeness, determinism, speed)."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from shapely.geometry import MultiPoint, Polygon, box
from shapely.prepared import prep

from simulation.geometry import default_starts_xy, free_area_m2
from simulation.model import MapSpec
from simulation.planners import get_planner
from simulation.planners.agd import agd_cells, area_shares, boustrophedon_order, footprint_side_m, plan
from tests.support.fleets import robot
from tests.support.planner_checks import assert_regions_partition, swept_coverage_fraction

MIXED = [("aerial_l", "V1"), ("ground", "V1"), ("aerial_m", "V2"), ("aerial_l", "V2"), ("aerial_m", "V1"),
         ("ground", "V2"), ("aerial_m", "V2"), ("ground", "V1"), ("aerial_l", "V1")]


def _fleet(n):
    return [robot(*MIXED[k % len(MIXED)]) for k in range(n)]


def _max_gap_m(region: Polygon, centres: np.ndarray, spacing_m: float) -> float:
    """Largest distance from a sample point of the region to its nearest centre."""
    minx, miny, maxx, maxy = region.bounds
    xs, ys = np.meshgrid(np.arange(minx, maxx + spacing_m, spacing_m), np.arange(miny, maxy + spacing_m, spacing_m))
    pts = np.column_stack([xs.ravel(), ys.ravel()])
    ring = np.asarray(region.exterior.coords)
    # Boundary samples matter most: the worst points are on the region's edges and corners.
    edge_pts = np.concatenate([np.linspace(p, q, 50) for p, q in itertools.pairwise(ring)])
    inside = np.array([prep(region).covers(MultiPoint([p]).geoms[0]) for p in pts], dtype=bool)
    samples = np.vstack([pts[inside], edge_pts])
    d = np.min(np.hypot(samples[:, None, 0] - centres[None, :, 0], samples[:, None, 1] - centres[None, :, 1]), axis=1)
    return float(d.max())


def _bbox_grid_count(region: Polygon, side_m: float) -> int:
    """Cells of a plain grid anchored at the region's bounding-box corner that meet the region."""
    minx, miny, maxx, maxy = region.bounds
    count = 0
    for i in range(math.ceil((maxx - minx) / side_m - 1e-9)):
        for j in range(math.ceil((maxy - miny) / side_m - 1e-9)):
            cell = box(minx + i * side_m, miny + j * side_m, minx + (i + 1) * side_m, miny + (j + 1) * side_m)
            count += cell.intersection(region).area > 1e-9
    return count


def test_square_96m_matches_channel_formula():
    r_s = 12.0
    w = footprint_side_m(r_s)
    assert w == pytest.approx(16.97, abs=0.01)
    m = math.ceil(96.0 / w)  # channels
    h = 96.0 / m
    c = 2.0 * math.sqrt(r_s**2 - h**2 / 4.0)  # cell length in a channel of height h
    expected = m * math.ceil(96.0 / c)
    cells = agd_cells(box(0, 0, 96, 96), r_s)
    assert (m, expected) == (6, 36)
    assert len(cells.centres_xy) == expected
    assert _max_gap_m(box(0, 0, 96, 96), cells.centres_xy, 2.0) <= r_s + 1e-9


@pytest.mark.parametrize("nx, ny", [(5, 3), (1, 4), (7, 7)])
def test_rectangle_with_multiple_sides_is_the_plain_grid(nx, ny):
    r_s = 10.0
    w = footprint_side_m(r_s)
    cells = agd_cells(box(0, 0, nx * w, ny * w), r_s)
    grid = np.array([((i + 0.5) * w, (j + 0.5) * w) for i in range(nx) for j in range(ny)])
    got = cells.centres_xy[np.lexsort((cells.centres_xy[:, 1], cells.centres_xy[:, 0]))]
    want = grid[np.lexsort((grid[:, 1], grid[:, 0]))]
    assert got.shape == want.shape
    assert np.allclose(got, want, atol=1e-9)


@pytest.mark.parametrize("case", range(12))
def test_random_convex_region_is_covered_and_centres_inside(case):
    rng = np.random.default_rng(100 + case)
    region = MultiPoint(rng.uniform(0.0, 150.0, size=(8, 2))).convex_hull
    r_s = float(rng.uniform(8.0, 30.0))
    cells = agd_cells(region, r_s)
    assert _max_gap_m(region, cells.centres_xy, 2.0) <= r_s + 1e-7
    assert all(region.buffer(1e-7).covers(MultiPoint([p]).geoms[0]) for p in cells.centres_xy)


@pytest.mark.parametrize("region", [
    Polygon([(0, 0), (333, 0), (120, 517)]),  # triangle
    Polygon([(0, 0), (250, 40), (300, 310), (20, 200)]),  # tilted quadrilateral
    Polygon([(44.4, 0), (91.3, 0), (140.2, 800), (60.0, 800)]),  # partition-like wedge
    box(0, 0, 333, 517),  # sides not multiples of any footprint
])
@pytest.mark.parametrize("r_s", [12.0, 30.0, 40.0])
def test_no_more_waypoints_than_a_bounding_box_grid(region, r_s):
    assert len(agd_cells(region, r_s).centres_xy) <= _bbox_grid_count(region, footprint_side_m(r_s))


def test_agd_saves_cells_on_a_map_not_a_multiple_of_the_footprint():
    r_s = 12.0  # w = 16.97: 333 / w = 19.6, 517 / w = 30.5
    region = box(0, 0, 333, 517)
    assert len(agd_cells(region, r_s).centres_xy) < _bbox_grid_count(region, footprint_side_m(r_s))


def test_boustrophedon_starts_near_the_start_and_alternates():
    cells = agd_cells(box(0, 0, 100, 60), 10.0)
    order = boustrophedon_order(cells, (100.0, 0.0))
    first = cells.centres_xy[order[0]]
    assert np.hypot(*(first - (100.0, 0.0))) == pytest.approx(
        np.min(np.hypot(*(cells.centres_xy - (100.0, 0.0)).T)))
    steps = np.hypot(*np.diff(cells.centres_xy[order], axis=0).T)
    assert steps.max() <= 2 * footprint_side_m(10.0)  # no jumps across the region


def test_agd_cells_rejects_bad_input():
    with pytest.raises(ValueError):
        agd_cells(box(0, 0, 1, 1), 0.0)
    with pytest.raises(ValueError):
        agd_cells(Polygon(), 5.0)


@pytest.mark.parametrize("size", [(400.0, 800.0), (333.0, 517.0)])
@pytest.mark.parametrize("n", [1, 2, 5, 9])
def test_plan_heterogeneous_fleets(size, n):
    world = MapSpec("test", *size)
    fleet = _fleet(n)
    starts = default_starts_xy(world, n)
    result = plan(fleet, world, starts, seed=3)
    assert result.planner == "AGD"
    assert len(result.waypoints) == len(result.regions) == n
    assert_regions_partition(world, result.regions)
    shares = np.array([r.area for r in result.regions]) / free_area_m2(world)
    want = np.array([r.v_max_mps * r.sensing_radius_m for r in fleet])
    assert np.allclose(shares, want / want.sum(), rtol=0.01)
    assert swept_coverage_fraction(world, result, fleet) >= 0.99
    for wps, region in zip(result.waypoints, result.regions):
        assert wps.ndim == 2 and wps.shape[1] == 2 and len(wps) > 0
        assert all(region.buffer(1e-6).covers(MultiPoint([p]).geoms[0]) for p in wps)


def test_shares_follow_speed_times_sensing_radius():
    fleet = [robot("aerial_l", "V1"), robot("ground", "V1")]  # 20 * 40 = 800 vs 5 * 30 = 150
    assert area_shares(fleet) == pytest.approx([800 / 950, 150 / 950])


def test_plan_is_deterministic_and_registered():
    world = MapSpec("test", 400.0, 800.0)
    fleet = _fleet(5)
    starts = default_starts_xy(world, 5)
    a = get_planner("AGD")(fleet, world, starts, 7)
    b = plan(fleet, world, starts, 7)
    assert all(np.array_equal(x, y) for x, y in zip(a.waypoints, b.waypoints))
    assert all(r.equals_exact(s, 0.0) for r, s in zip(a.regions, b.regions))


def test_clustered_starts_trigger_the_sliver_guard():
    world = MapSpec("test", 400.0, 800.0)
    fleet = _fleet(9)
    result = plan(fleet, world, [(200.0, 0.0)] * 9, seed=0)
    assert "sliver guard" in result.notes
    assert_regions_partition(world, result.regions)
    assert swept_coverage_fraction(world, result, fleet) >= 0.99
    assert plan(fleet, world, default_starts_xy(world, 9), seed=0).notes == ""


@pytest.mark.parametrize("starts", [[(0.0, 0.0)], [(500.0, 0.0), (1.0, 1.0)], [(-1.0, 0.0), (1.0, 1.0)]])
def test_plan_rejects_bad_starts(starts):
    world = MapSpec("test", 400.0, 800.0)
    with pytest.raises(ValueError):
        plan(_fleet(2), world, starts, seed=0)


def test_plan_rejects_empty_fleet():
    with pytest.raises(ValueError):
        plan([], MapSpec("test", 10.0, 10.0), [], seed=0)


def test_finest_footprint_fleets_cover_the_map():
    """The most waypoints (runtime is measured by benchmarks/bench_planners.py, not here)."""
    world = MapSpec("test", 400.0, 800.0)
    for n in (1, 9):
        fleet = [robot("aerial_m", "V1")] * n  # the finest footprint: the most waypoints
        result = plan(fleet, world, default_starts_xy(world, n), seed=0)
        assert swept_coverage_fraction(world, result, fleet) >= 0.99
