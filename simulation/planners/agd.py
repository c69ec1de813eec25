"""AGD planner: anchored area partition, adaptive grid per subregion, Christofides ordering.

Paper, Section 6 (AGD planner): the map is split into exclusive subregions by the anchored
area decomposition of Hert & Lumelsky (1998), robot i receiving an area share proportional to
v_max,i * r_s,i (:mod:`simulation.planners.partition`); each subregion is tiled with the adaptive
grid of Kazemdehbashi et al. (2024, arXiv 2412.00899, "AGD"); each robot's waypoints are
ordered from its start (:mod:`simulation.planners.tour`).

The adaptive grid (:func:`agd_cells`). A cell is the square inscribed in the sensing disk, side
w = sqrt(2) r_s, so every point of a cell is within r_s of its centre. AGD's idea is to place
cells channel by channel instead of on a global grid anchored at the bounding box: the region
is cut into m = ceil(H / w) parallel channels across its extent H in the sweep's normal
direction; in each channel the region's own extent l along the channel (between y_b and y_t
in the paper's notation) is covered by n = ceil(l / c) cells, the excess n c - l being spread
evenly (the paper's e and Delta), so cells hug the region channel by channel.

Our adaptations, and why:
- Channels share the extent evenly, height h = H / m <= w, and a channel of height h admits
  cells of length c(h) = 2 sqrt(r_s^2 - h^2 / 4) >= w (the rectangle h x c(h) still has its
  half-diagonal equal to r_s). With h = w this is the paper's square cell; on a rectangle whose
  sides are multiples of w the result is exactly the plain grid of w-squares.
- Sweep direction: among the region's axes and the sides of its minimum-area bounding
  rectangle, the one needing the fewest waypoints (ties: fewest channels, i.e. turns). The
  paper sweeps a fixed direction; for the long, thin and tilted pieces of an area partition
  the best direction differs per piece.
- A cell centre falling outside the (convex) region is moved to its nearest point in the
  region. Projection onto a convex set never increases the distance to points of the set, so
  coverage is preserved and all waypoints stay in the robot's own region.

Polygon maps (holes, no-go zones): see ``_plan_polygon``; the area partition is then the convex
decomposition and walk of :mod:`simulation.planners.polygon_partition`.

Complexity of plan(): partition O(n^3 V) for n robots; grid O(k) per region of k cells; tour
see :mod:`simulation.planners.tour`.

Example:
    >>> from shapely.geometry import box
    >>> len(agd_cells(box(0, 0, 96, 96), sensing_radius_m=12.0).centres_xy)
    36
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from simulation.geometry import INSIDE_MARGIN_M, free_area, move_inside, reachable_area
from simulation.model import MapSpec, Plan, RobotSpec
from simulation.planners import check_plan_inputs
from simulation.planners.lanes import sweep_angles
from simulation.planners.partition import anchored_area_partition, spread_anchors
from simulation.planners.polygon_partition import convex_cells, sequential_area_partition
from simulation.planners.tour import order_tour, path_lengths_m

ANCHOR_GAP_FACTOR = 0.1  # sliver guard: min anchor gap = this x mean sqrt(area) of the two neighbours (see plan)
_TOL = 1e-9  # relative slack in ceil() so exact multiples of the cell size do not gain a cell


def footprint_side_m(sensing_radius_m: float) -> float:
    """Side of the square inscribed in the sensing disk, sqrt(2) r_s."""
    return math.sqrt(2.0) * sensing_radius_m


@dataclass(frozen=True)
class AgdCells:
    """Adaptive grid of one region: cell centres (waypoints) grouped by sweep channel.

    ``channel[k]`` is the channel of centre k (0 = lowest along the sweep normal); within a
    channel, centres are sorted along the sweep direction ``angle_rad``.
    """

    centres_xy: np.ndarray  # (k, 2)
    channel: np.ndarray  # (k,) int
    angle_rad: float
    channel_height_m: float


def _channel_extents(uv: np.ndarray, v_edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min and max u of a convex polygon (vertices uv) within each band v_edges[k]..v_edges[k+1]:
    the compiled :func:`simulation.kernels.agd.channel_extents`, or :func:`_channel_extents_numpy`
    on the signed-zero ties whose zero only numpy's order of comparisons decides."""
    from simulation.kernels.agd import channel_extents  # numba: loaded only when planning

    lo, hi, ok = channel_extents(np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1]), v_edges)
    return (lo, hi) if ok else _channel_extents_numpy(uv, v_edges)


def _channel_extents_numpy(uv: np.ndarray, v_edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_channel_extents` as numpy array operations."""
    p, q = uv, np.roll(uv, -1, axis=0)
    lo = np.full(len(v_edges) - 1, np.inf)
    hi = np.full(len(v_edges) - 1, -np.inf)
    # Edge crossings with every band boundary line contribute to both adjacent bands.
    dv = q[:, 1] - p[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (v_edges[:, None] - p[None, :, 1]) / dv[None, :]
    hit = (lam >= 0.0) & (lam <= 1.0) & (dv[None, :] != 0.0)
    u_hit = p[None, :, 0] + np.where(hit, lam, 0.0) * (q[None, :, 0] - p[None, :, 0])
    line_lo = np.min(np.where(hit, u_hit, np.inf), axis=1)
    line_hi = np.max(np.where(hit, u_hit, -np.inf), axis=1)
    lo = np.minimum(lo, np.minimum(line_lo[:-1], line_lo[1:]))
    hi = np.maximum(hi, np.maximum(line_hi[:-1], line_hi[1:]))
    # Vertices inside a band.
    band = np.clip(np.searchsorted(v_edges, uv[:, 1], side="right") - 1, 0, len(v_edges) - 2)
    np.minimum.at(lo, band, uv[:, 0])
    np.maximum.at(hi, band, uv[:, 0])
    return lo, hi


def _layout(vertices_xy: np.ndarray, r_s: float, angle: float):
    """Channel layout for sweep direction ``angle``: (u_lo, u_hi, counts, v_edges, rotation)."""
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])  # columns: sweep direction u, normal v
    uv = vertices_xy @ rot
    v_min, v_max = uv[:, 1].min(), uv[:, 1].max()
    height = v_max - v_min
    w = footprint_side_m(r_s)
    m = max(1, math.ceil(height / w * (1.0 - _TOL)))
    v_edges = v_min + height * np.arange(m + 1) / m
    h = height / m
    cell_len = 2.0 * math.sqrt(r_s * r_s - 0.25 * h * h)
    u_lo, u_hi = _channel_extents(uv, v_edges)
    counts = np.maximum(1, np.ceil((u_hi - u_lo) / cell_len * (1.0 - _TOL))).astype(int)
    return u_lo, u_hi, counts, v_edges, rot


def agd_cells(region: Polygon, sensing_radius_m: float) -> AgdCells:
    """AGD adaptive grid of a convex region for a robot with sensing radius r_s.

    Every point of ``region`` is within r_s of some returned centre; all centres lie in the
    region. See the module docstring for the construction. O(V m) for V vertices, m channels.
    """
    if not sensing_radius_m > 0.0:
        raise ValueError(f"sensing_radius_m must be positive, got {sensing_radius_m}")
    if region.is_empty or region.area <= 0.0:
        raise ValueError("region must be a polygon with positive area")
    vertices = np.asarray(region.exterior.coords)[:-1]
    layouts = []
    for angle in sweep_angles(region):
        u_lo, u_hi, counts, v_edges, rot = _layout(vertices, sensing_radius_m, angle)
        layouts.append((int(counts.sum()), len(counts), angle, u_lo, u_hi, counts, v_edges, rot))
    total, n_channels, angle, u_lo, u_hi, counts, v_edges, rot = min(layouts, key=lambda x: (x[0], x[1]))
    channel = np.repeat(np.arange(n_channels), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    k_in_channel = np.arange(total) - first
    cell = (u_hi - u_lo)[channel] / counts[channel]
    u = u_lo[channel] + (k_in_channel + 0.5) * cell
    v = 0.5 * (v_edges[:-1] + v_edges[1:])[channel]
    xy = np.column_stack([u, v]) @ rot.T
    outside = ~shapely.contains_xy(region, xy[:, 0], xy[:, 1])
    if outside.any():
        ring = region.exterior
        points = shapely.points(xy[outside])
        nearest = shapely.line_interpolate_point(ring, shapely.line_locate_point(ring, points))
        xy[outside] = shapely.get_coordinates(nearest)
    return AgdCells(xy, channel, angle, float(v_edges[1] - v_edges[0]))


def boustrophedon_order(cells: AgdCells, start_xy: Sequence[float]) -> np.ndarray:
    """Lawnmower order over the channels (alternating sense), of the four variants (channel
    order up/down, first sense forward/backward) the one with the shortest path from the start
    (the first of them on a tie)."""
    n_channels = int(cells.channel.max()) + 1
    members = [np.flatnonzero(cells.channel == ch) for ch in range(n_channels)]
    orders = []
    for channels in (range(n_channels), range(n_channels - 1, -1, -1)):
        for first_forward in (True, False):
            orders.append(np.concatenate([members[ch] if (rank % 2 == 0) == first_forward else members[ch][::-1]
                                          for rank, ch in enumerate(channels)]))
    lengths = path_lengths_m(cells.centres_xy, start_xy, orders)
    return orders[lengths.index(min(lengths))]


def area_shares(fleet: Sequence[RobotSpec]) -> np.ndarray:
    """Area fractions proportional to v_max * r_s (paper, Section 6)."""
    weights = np.array([r.v_max_mps * r.sensing_radius_m for r in fleet], dtype=float)
    return weights / weights.sum()


def plan(fleet: Sequence[RobotSpec], world: MapSpec, starts: Sequence[tuple[float, float]], seed: int) -> Plan:
    """AGD plan: one region and one ordered waypoint array per robot, in fleet order.

    Anchors are the starts projected to the map boundary; if neighbouring anchors are closer
    than ``ANCHOR_GAP_FACTOR`` x the mean square-root area of the two pieces, they are spread
    along the boundary (:func:`~simulation.planners.partition.spread_anchors`) and ``notes``
    says so. Tours begin at the true starts. The factor 0.1 was chosen on a 9-robot mixed
    fleet on 400 m x 800 m: with all starts at one point (or one corner) it raised the smallest
    piece angle from 2.7 to 15 degrees (2.4 to 20) and cut the worst cell overhead (cells x
    cell area / piece area) from 2.06 to 1.60 (1.81), while the default starts stay untouched.
    """
    check_plan_inputs("AGD", fleet, world, starts)
    if not world.is_rectangle:
        return _plan_polygon(fleet, world, starts, seed)
    world_box = box(0.0, 0.0, world.width_m, world.height_m)
    areas = area_shares(fleet) * world_box.area
    ring = world_box.exterior  # anchors: the starts' nearest boundary points (GEOS project, interpolate)
    anchors = [tuple(xy) for xy in shapely.get_coordinates(shapely.line_interpolate_point(
        ring, shapely.line_locate_point(ring, shapely.points([tuple(map(float, s)) for s in starts])))).tolist()]
    notes = ""
    spread = spread_anchors(world_box, anchors, areas, ANCHOR_GAP_FACTOR)
    moved = sum(math.dist(a, b) > 1e-9 * world_box.length for a, b in zip(anchors, spread))
    if moved:
        notes = f"sliver guard: {moved} clustered anchors spread along the boundary"
        anchors = spread
    regions = anchored_area_partition(world_box, anchors, areas)
    waypoints = []
    for k, (robot, region, start) in enumerate(zip(fleet, regions, starts)):
        cells = agd_cells(region, robot.sensing_radius_m)
        order = order_tour(cells.centres_xy, start, seed + k, initial_order=boustrophedon_order(cells, start))
        waypoints.append(cells.centres_xy[order])
    return Plan(planner="AGD", waypoints=waypoints, regions=regions, notes=notes)


def _assign_zones(fleet: Sequence[RobotSpec], world: MapSpec, area, shares_m2: np.ndarray):
    """No-go zones given whole to a robot that may enter them: (area left to divide, shares left
    to divide, convex zone pieces per robot). A zone goes to the robot with the largest remaining
    share among those whose kind it does not block; zones no robot of the fleet may enter stay in
    the area to divide (covered by sensing from outside)."""
    kinds = [r.kind for r in fleet]
    shares = np.array(shares_m2, float)
    zone_pieces: list[list] = [[] for _ in fleet]
    for zone in world.no_go:
        allowed = [k for k, kind in enumerate(kinds) if kind not in zone.blocks]
        if not allowed or len(allowed) == len(fleet):
            continue
        part = area.intersection(shapely.Polygon(zone.polygon_xy))
        owner = max(allowed, key=lambda k: (shares[k], -k))
        if part.area <= 0 or part.area >= shares[owner]:
            continue  # a zone larger than its robot's share stays shared: the division keeps areas exact
        area = area.difference(part)
        shares[owner] -= part.area
        zone_pieces[owner] += convex_cells(part)
    return area, shares, zone_pieces


def _plan_polygon(fleet: Sequence[RobotSpec], world: MapSpec, starts: Sequence[tuple[float, float]], seed: int) -> Plan:
    """AGD on a polygon map. No-go zones first go whole to a robot that may enter them
    (:func:`_assign_zones`); the rest of the free area (boundary minus holes) is divided into
    regions of the robots' remaining area shares by
    :func:`~simulation.planners.polygon_partition.sequential_area_partition` (convex pieces walked
    from the first robot's start, robots in fleet order); each convex piece of a region is tiled by
    :func:`agd_cells`, the pieces' boustrophedon orders are chained and improved by
    :func:`~simulation.planners.tour.order_tour`. Cell centres a robot may not reach (in a zone
    no robot of the fleet may enter) move just inside the area it may reach."""
    free = free_area(world)
    area, shares, zone_pieces = _assign_zones(fleet, world, free, area_shares(fleet) * free.area)
    pieces_by_robot = sequential_area_partition(area, starts[0], shares)
    waypoints, regions = [], []
    for k, (robot, pieces, start) in enumerate(zip(fleet, pieces_by_robot, starts)):
        pieces = pieces + zone_pieces[k]
        centres, initial, here = [], [], np.asarray(start, float)
        for piece in pieces:
            if piece.area <= 1e-9 * free.area:
                continue
            cells = agd_cells(piece, robot.sensing_radius_m)
            offset = sum(len(c) for c in centres)
            order = boustrophedon_order(cells, here)
            initial.append(offset + order)
            centres.append(cells.centres_xy)
            here = cells.centres_xy[order[-1]]
        xy = move_inside(reachable_area(world, robot.kind), np.vstack(centres), INSIDE_MARGIN_M)
        order = order_tour(xy, start, seed + k, initial_order=np.concatenate(initial))
        waypoints.append(xy[order])
        regions.append(shapely.union_all(pieces))
    return Plan(planner="AGD", waypoints=waypoints, regions=regions)
