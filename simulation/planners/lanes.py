"""Boustrophedon lanes over any region at one robot's own footprint.

The heterogeneity-aware planners (DARP-W, AGD-W) let every robot sweep its own region with lanes
spaced by its own swath, instead of the fleet's smallest footprint (the paper's DARP grid) or
the square inscribed in its sensing disk (AGD's cells, side sqrt(2) r_s).

Construction, in coordinates (u along the lanes, v across) for the sweep axis chosen below:

* the region's v-extent is cut into m = ceil(extent / (2 r)) bands of equal height h <= 2 r,
  where r = ``LANE_FILL`` x r_s (slack for the evaluator's coverage raster and the executor's
  waypoint merge, which moves a path by up to 2 % of r_s);
* in each band, each connected piece of region x band has a u-interval [lo, hi] (overlapping
  intervals merged); it is swept by the segment at the band's middle from lo + d to hi - d with
  d = min(sqrt(r^2 - h^2 / 4), (hi - lo) / 2). Every point of the piece is then within r of the
  segment: points with u in [lo + d, hi - d] are at most h / 2 away across, the others at most
  sqrt(d^2 + h^2 / 4) <= r from an endpoint. So the region is covered completely, whatever its
  shape (non-convex and multi-part regions included);
* the segments are chained as a snake (bands in order, alternating direction); of the four
  variants (first band lowest or highest, first direction forward or backward) the one with the
  shortest polyline from the robot's start is returned.

Sweep direction: among the map axes and the sides of the region's minimum-area bounding
rectangle, the one needing the fewest bands plus lane segments (fewest turns). A lane endpoint
is within r of the region, so on a tilted sweep it can lie just outside the map; directions
whose waypoints leave ``bounds`` (the map's box) are used only when no direction stays inside,
and then the waypoints are clipped into it. On an axis-aligned rectangular map the axis sweeps
always stay inside (every endpoint has u within the region's u-range, v within its v-range), so
the coverage guarantee above holds for every region of such a map.

Complexity: O(m) shapely intersections per candidate direction for m bands.

Example:
    >>> from shapely.geometry import box
    >>> lane_waypoints(box(0, 0, 36, 400), 20.0, (18.0, 0.0)).round(2).tolist()
    [[18.0, 6.08], [18.0, 393.92]]
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import box

LANE_FILL = 0.95  # lane half-spacing and end inset use this fraction of the sensing radius


def _intervals(pieces) -> list[tuple[float, float]]:
    """Sorted, merged u-intervals [lo, hi] of the polygons in ``pieces`` (x already = u)."""
    spans = sorted((p.bounds[0], p.bounds[2]) for p in pieces if p.area > 0.0)
    merged: list[list[float]] = []
    for lo, hi in spans:
        if merged and lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return [(lo, hi) for lo, hi in merged]


def _band_layout(extent_m: float, reach_m: float) -> tuple[int, float, float]:
    """(bands, band height, lane-end inset) for ``extent_m`` swept by lanes ``reach_m`` either
    side: the fewest bands of height <= 2 reach, and how far inside a band's ends the disk still
    covers the band's corners."""
    n_bands = max(1, math.ceil(extent_m / (2.0 * reach_m) - 1e-9))
    height = extent_m / n_bands
    return n_bands, height, math.sqrt(max(reach_m * reach_m - 0.25 * height * height, 0.0))


def _band_segments(region, reach_m: float) -> list[list[tuple[float, float, float]]]:
    """Per band across y: the segments (v, u_start, u_end) sweeping it along x, in increasing u."""
    x0, y0, x1, y1 = region.bounds
    n_bands, height, inset = _band_layout(y1 - y0, reach_m)
    bands = []
    for k in range(n_bands):
        lo_v = y0 + k * height
        part = region.intersection(box(x0 - 1.0, lo_v, x1 + 1.0, lo_v + height))
        pieces = getattr(part, "geoms", [part])
        v = lo_v + 0.5 * height
        segs = []
        for lo, hi in _intervals([p for p in pieces if p.geom_type == "Polygon"]):
            d = min(inset, 0.5 * (hi - lo))
            segs.append((v, lo + d, hi - d))
        bands.append(segs)
    return bands


def sweep_angles(region) -> list[float]:
    """Candidate sweep directions: the map axes, then the sides of the region's minimum-area bounding
    rectangle (duplicates modulo pi dropped). AGD's cells and the weighted planners' lanes use them."""
    corners = np.asarray(region.minimum_rotated_rectangle.exterior.coords)
    edge = corners[1] - corners[0]
    theta = math.atan2(edge[1], edge[0]) % math.pi
    angles: list[float] = []
    for a in (0.0, math.pi / 2, theta, (theta + math.pi / 2) % math.pi):
        if all(abs(math.remainder(a - b, math.pi)) > 1e-9 for b in angles):
            angles.append(a)
    return angles


def _rotate(xy: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return xy @ np.array([[c, s], [-s, c]])  # row vectors rotated by +angle


def _chain(bands, reverse_bands: bool, first_forward: bool) -> list[tuple[float, float]]:
    points: list[tuple[float, float]] = []
    order = bands[::-1] if reverse_bands else bands
    forward = first_forward
    for segs in order:
        if not segs:
            continue
        for v, a, b in (segs if forward else [(v, b, a) for v, a, b in segs[::-1]]):
            points.append((a, v))
            if b != a:
                points.append((b, v))
        forward = not forward
    return points


def lane_waypoints(region, sensing_radius_m: float, start_xy, bounds=None) -> np.ndarray:
    """Waypoints (k, 2) of a snake of lanes covering ``region`` (shapely (Multi)Polygon) within
    ``LANE_FILL`` x ``sensing_radius_m``; empty (0, 2) for an empty region. ``bounds`` (x0, y0,
    x1, y1), when given, clips the waypoints into that box (the map). See the module doc."""
    if not sensing_radius_m > 0.0:
        raise ValueError(f"sensing_radius_m must be positive, got {sensing_radius_m}")
    if region.is_empty or region.area <= 0.0:
        return np.empty((0, 2))
    reach_m = LANE_FILL * sensing_radius_m
    layouts = []
    for angle in sweep_angles(region):
        local = shapely.transform(region, lambda xy, a=angle: _rotate(xy, -a))
        bands = _band_segments(local, reach_m)
        n_segments = sum(len(b) for b in bands)
        pts = _rotate(np.asarray(_chain(bands, False, True), dtype=float), angle)
        leaves = bounds is not None and bool(np.any(pts < np.asarray(bounds[:2]) - 1e-9)
                                             or np.any(pts > np.asarray(bounds[2:]) + 1e-9))
        layouts.append((leaves, len(bands) + n_segments, len(bands), angle, bands))
    _, _, _, angle, bands = min(layouts, key=lambda x: x[:3])
    return _shortest_snake(bands, lambda pts: _rotate(pts, angle), start_xy, bounds)


def _shortest_snake(bands, to_xy, start_xy, bounds=None) -> np.ndarray:
    """Of the four snakes through ``bands``, the one with the shortest polyline from the start;
    ``to_xy`` maps (u, v) points to map coordinates."""
    start = np.asarray(start_xy, dtype=float)
    best, best_len = None, math.inf
    for reverse_bands in (False, True):
        for first_forward in (True, False):
            pts = to_xy(np.asarray(_chain(bands, reverse_bands, first_forward), dtype=float).reshape(-1, 2))
            if bounds is not None:
                pts = np.clip(pts, bounds[:2], bounds[2:])
            seq = np.vstack([start[None, :], pts])
            length = float(np.sum(np.hypot(*np.diff(seq, axis=0).T)))
            if length < best_len:
                best, best_len = pts, length
    return best


def _runs(occupied: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True values."""
    padded = np.concatenate([[False], occupied, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return list(zip(edges[0::2], edges[1::2] - 1))


def _mask_bands(mask: np.ndarray, cell_u_m: float, cell_v_m: float, reach_m: float):
    """Bands across v of a cell mask whose rows run along u (mask[v_index, u_index])."""
    rows = np.flatnonzero(mask.any(axis=1))
    v0, v1 = rows[0] * cell_v_m, (rows[-1] + 1) * cell_v_m
    n_bands, height, inset = _band_layout(v1 - v0, reach_m)
    bands = []
    for k in range(n_bands):
        lo_v = v0 + k * height
        first = math.floor(lo_v / cell_v_m + 1e-9)
        last = math.ceil((lo_v + height) / cell_v_m - 1e-9) - 1
        occupied = mask[first:last + 1].any(axis=0)
        segs = []
        for a, b in _runs(occupied):
            lo, hi = a * cell_u_m, (b + 1) * cell_u_m
            d = min(inset, 0.5 * (hi - lo))
            segs.append((lo_v + 0.5 * height, lo + d, hi - d))
        bands.append(segs)
    return bands


def grid_lane_waypoints(mask: np.ndarray, cell_size_m: tuple[float, float], sensing_radius_m: float,
                        start_xy) -> np.ndarray:
    """:func:`lane_waypoints` for a region given as a boolean cell mask (rows along y, columns
    along x, cells of ``cell_size_m`` = (width, height) from the origin), swept along x or y
    (the axis with fewer bands plus segments). Same lanes as on the mask's polygon with axis
    sweeps, without building the polygon: O(cells) instead of a shapely union per region."""
    if not sensing_radius_m > 0.0:
        raise ValueError(f"sensing_radius_m must be positive, got {sensing_radius_m}")
    if not mask.any():
        return np.empty((0, 2))
    reach_m = LANE_FILL * sensing_radius_m
    cell_w, cell_h = cell_size_m
    along_x = _mask_bands(mask, cell_w, cell_h, reach_m)  # bands across y, lanes along x
    along_y = _mask_bands(mask.T, cell_h, cell_w, reach_m)  # bands across x, lanes along y
    cost = [len(b) + sum(len(s) for s in b) for b in (along_x, along_y)]
    if cost[1] <= cost[0]:  # ties: lanes along y
        return _shortest_snake(along_y, lambda pts: pts[:, ::-1], start_xy)
    return _shortest_snake(along_x, lambda pts: pts, start_xy)
