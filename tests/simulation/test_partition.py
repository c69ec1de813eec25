"""Anchored area partition (Hert & Lumelsky): exact areas, exclusivity, anchors, convexity."""
from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import MultiPoint, Point, Polygon, box
from shapely.ops import unary_union

from simulation.planners.partition import anchored_area_partition, spread_anchors


def _random_convex(rng: np.random.Generator) -> Polygon:
    return MultiPoint(rng.uniform(0.0, 100.0, size=(12, 2))).convex_hull


def _boundary_points(poly: Polygon, rng: np.random.Generator, n: int) -> list[tuple[float, float]]:
    ring = poly.exterior
    return [tuple(ring.interpolate(s).coords[0]) for s in rng.uniform(0.0, ring.length, n)]


def _check_partition(poly, anchors, areas, parts):
    assert len(parts) == len(areas)
    for part, area, anchor in zip(parts, areas, anchors):
        assert part.is_valid
        assert abs(part.area - area) <= 1e-6 * area, (part.area, area)
        assert part.convex_hull.area - part.area <= 1e-9 * poly.area  # convex
        # The anchor, projected to the boundary, lies on its own piece's boundary.
        on_boundary = poly.exterior.interpolate(poly.exterior.project(Point(anchor)))
        assert part.exterior.distance(on_boundary) <= 1e-7 * math.sqrt(poly.area)
    assert unary_union(parts).symmetric_difference(poly).area <= 1e-9 * poly.area
    for i in range(len(parts)):
        for j in range(i + 1, len(parts)):
            assert parts[i].intersection(parts[j]).area <= 1e-9 * poly.area


# The fattest chord is found by golden section on a function that is flat (quadratic) at its
# minimum, so its position is exact only to ~sqrt(machine eps) of the polygon's size; areas
# stay exact regardless.
_CHORD_POS_TOL = 1e-6


def test_two_equal_sites_on_rectangle_cut_it_in_half():
    parts = anchored_area_partition(box(0, 0, 4, 2), [(1, 0), (3, 0)], [4.0, 4.0])
    assert parts[0].hausdorff_distance(box(0, 0, 2, 2)) < _CHORD_POS_TOL * 4
    assert parts[1].hausdorff_distance(box(2, 0, 4, 2)) < _CHORD_POS_TOL * 4
    assert [p.area for p in parts] == [pytest.approx(4.0, rel=1e-12)] * 2


def test_evenly_spaced_bottom_sites_give_vertical_strips():
    """Equal shares, sites at the strip centres: the fattest cuts are the strip boundaries."""
    width, height, n = 400.0, 800.0, 9
    anchors = [((i + 0.5) * width / n, 0.0) for i in range(n)]
    parts = anchored_area_partition(box(0, 0, width, height), anchors, [width * height / n] * n)
    for i, part in enumerate(parts):
        strip = box(i * width / n, 0.0, (i + 1) * width / n, height)
        assert part.hausdorff_distance(strip) <= _CHORD_POS_TOL * height
        assert part.area == pytest.approx(strip.area, rel=1e-12)


def test_unequal_shares_two_sites_exact():
    poly = box(0, 0, 400, 800)
    anchors, areas = [(100, 0), (300, 0)], [0.8 * poly.area, 0.2 * poly.area]
    _check_partition(poly, anchors, areas, anchored_area_partition(poly, anchors, areas))


@pytest.mark.parametrize("case", range(25))
def test_random_convex_polygons_sites_and_areas(case):
    rng = np.random.default_rng(case)
    poly = _random_convex(rng)
    n = int(rng.integers(1, 9))
    anchors = _boundary_points(poly, rng, n)
    weights = rng.uniform(0.05, 1.0, n)
    areas = (weights / weights.sum() * poly.area).tolist()
    _check_partition(poly, anchors, areas, anchored_area_partition(poly, anchors, areas))


def test_coincident_anchors_still_partition_exactly():
    poly = box(0, 0, 400, 800)
    anchors = [(0.0, 0.0)] * 6
    areas = [poly.area / 6] * 6
    _check_partition(poly, anchors, areas, anchored_area_partition(poly, anchors, areas))


def test_interior_anchor_is_projected_to_boundary():
    poly = box(0, 0, 10, 10)
    parts = anchored_area_partition(poly, [(1, 5), (9, 5)], [50.0, 50.0])
    assert parts[0].exterior.distance(Point(0, 5)) < 1e-12
    assert parts[1].exterior.distance(Point(10, 5)) < 1e-12


@pytest.mark.parametrize("polygon, anchors, areas", [
    (box(0, 0, 1, 1), [(0, 0)], [0.5]),  # areas do not sum to the polygon's
    (box(0, 0, 1, 1), [(0, 0), (1, 1)], [1.5, -0.5]),  # negative area
    (box(0, 0, 1, 1), [(0, 0)], [0.5, 0.5]),  # length mismatch
    (Polygon([(0, 0), (2, 0), (2, 2), (1, 0.5), (0, 2)]), [(0, 0)], [None]),  # non-convex
])
def test_bad_input_raises(polygon, anchors, areas):
    if areas == [None]:
        areas = [polygon.area]
    with pytest.raises(ValueError):
        anchored_area_partition(polygon, anchors, areas)


def test_spread_anchors_meets_gaps_and_keeps_order():
    poly = box(0, 0, 400, 800)
    anchors = [(200.0 + 0.5 * i, 0.0) for i in range(9)]
    areas = [poly.area / 9] * 9
    out = spread_anchors(poly, anchors, areas, gap_factor=0.1)
    need = 0.1 * math.sqrt(areas[0])
    xs = [p[0] for p in out]
    assert all(p[1] == pytest.approx(0.0, abs=1e-9) for p in out)
    assert xs == sorted(xs)  # counter-clockwise order kept
    assert min(np.diff(xs)) >= need - 1e-9
    # Least displacement: the cluster stays centred on its mean.
    assert np.mean(xs) == pytest.approx(np.mean([a[0] for a in anchors]), abs=1e-9)


def test_spread_anchors_leaves_separated_anchors_alone():
    poly = box(0, 0, 400, 800)
    anchors = [((i + 0.5) * 400 / 9, 0.0) for i in range(9)]
    out = spread_anchors(poly, anchors, [poly.area / 9] * 9, gap_factor=0.1)
    assert np.allclose(out, anchors, atol=1e-9)


def test_spread_anchors_rejects_gaps_longer_than_perimeter():
    poly = box(0, 0, 1, 1)
    with pytest.raises(ValueError):
        spread_anchors(poly, [(0, 0), (1, 0)], [0.5, 0.5], gap_factor=10.0)


def test_guard_removes_slivers_of_coincident_anchors():
    """All anchors at one corner: without the guard some piece is a sliver (tiny angle)."""
    poly = box(0, 0, 400, 800)
    weights = np.array([800, 150, 120, 130, 210, 640, 120, 150, 130], dtype=float)
    areas = (weights / weights.sum() * poly.area).tolist()
    anchors = [(0.0, 0.0)] * len(areas)

    def min_angle_deg(parts):
        worst = 180.0
        for part in parts:
            c = np.asarray(part.exterior.coords)[:-1]
            for k in range(len(c)):
                u, v = c[k - 1] - c[k], c[(k + 1) % len(c)] - c[k]
                cos = np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1.0, 1.0)
                worst = min(worst, math.degrees(math.acos(cos)))
        return worst

    plain = anchored_area_partition(poly, anchors, areas)
    spread = spread_anchors(poly, anchors, areas, gap_factor=0.1)
    guarded = anchored_area_partition(poly, spread, areas)
    _check_partition(poly, spread, areas, guarded)
    assert min_angle_deg(plain) < 5.0
    assert min_angle_deg(guarded) > 3.0 * min_angle_deg(plain)
