"""DARP planner: Divide Areas Algorithm partition of a grid, then STC coverage per robot.

Reference: Kapoutsis, Chatzichristofis & Kosmatopoulos 2017, "DARP: Divide Areas Algorithm for
Optimal Multi-Robot Coverage Path Planning", J. Intell. Robot. Syst. 86. Paper adaptation
(Section 6, DARP paragraph): the grid resolution is set by the smallest sensing footprint in
the fleet so every robot can cover any cell; standard DARP gives non-overlapping connected
subregions; each robot covers its subregion by Spanning Tree Coverage (:mod:`.stc`).

Grid. A DARP cell is 2x2 STC sub-cells; a waypoint at a sub-cell centre covers the whole
sub-cell when the sub-cell fits in the smallest sensing disk, side <= sqrt(2) r_s,min.
Deviation: instead of square cells that overhang the map's far edges, the cell counts are
rounded up (ceil(side / (2 sqrt(2) r_s,min))) and the cells shrunk to fit the map exactly, so the
sub-cells are rectangles no larger than the inscribed square. The grid then covers the whole map
with no cell outside it (no waypoint off the map, every cell of equal area, so equal cell counts
are equal areas); the price is at most one extra cell row/column per axis, as with overhang.
On a rectangle every cell is free and no obstacle mask is carried; on a polygon map the cells
outside the area a robot's kind may cover are its obstacle cells (see ``plan``).

DARP iteration (per robot i, on the flattened cell grid):
  E_i <- distance of each cell to robot i's start cell (cell units), A = argmin_i E_i, with each
  start cell forced to its robot; k_i = |{A = i}|, target_i = share_i * n_cells.
  E_i <- E_i * m_i * C_i * R_i each iteration, where
    m_i = 1 + c (k_i - target_i) / target_i  (over-assigned robots lose cells),
    C_i = 1 for a connected region; otherwise, with R the component holding the start and Q the
          rest of the region, C_i = (d(., R) - d(., Q)) rescaled to [1 - cc, 1 + cc] (Euclidean
          distance transforms), which favours cells near R and penalises the stray parts,
    R_i = uniform random in [1 - rl, 1 + rl] (breaks ties and cycles).
  Stop when every region is connected and max_i |k_i - target_i| <= threshold (cells).
Departures and guards:
  * Shares: unequal target shares are supported (``target_shares``); the planner uses equal
    shares, as the paper keeps DARP's equal division (DARP is for homogeneous teams).
  * Overflow: the products are kept as logarithms and shifted by one common constant per
    iteration, i.e. all E_i are renormalised by the same factor, so the argmin never changes.
  * Every matrix (m_i, C_i, R_i) is recomputed from the current assignment each iteration;
    none is reused stale.
  * Step size: c is the largest gain; a robot's gain halves whenever its share error changes
    sign and regrows by 1.2x per iteration up to c (Rprop-style). With adjacent starts the
    cell counts are extremely sensitive to the weights (near-equal weights put the far field on
    a knife edge), and a fixed gain oscillates by whole columns; this damps it.
  * Threshold relaxation: the imbalance threshold starts at 1 cell and grows by 1 cell every
    ``relax_every`` iterations without termination (robots in adjacent cells otherwise can
    stall for a very long time). The most balanced all-connected assignment seen so far is
    kept, and returned as soon as the threshold reaches its imbalance.
  * Starts: a robot whose start falls in a cell already taken by an earlier robot (fleet order)
    is moved to the nearest free cell (ties by row-major index); adjacent starts are kept and
    handled by the relaxation.
  * Never hang, never accept a lopsided split: the relaxation stops at max(2 cells, 25% of the
    smallest target). Crowded starts on coarse grids (e.g. 6 robots on the 5 bottom cells of the
    10 x 5 grid of a ground/aerial_l fleet) can leave no balanced connected partition in which
    every robot holds its start cell (a de-duplicated robot walls a neighbour into one cell);
    DARP would end there with 1 cell against 15. Then, or after ``max_iter`` iterations, a
    deterministic fallback partition is used (on a polygon map, over the free cells, each cell
    a strip's robot may not take then going to the allowed robot with the nearest cell): cells
    in boustrophedon (snake) order along the map's long axis, cut into consecutive runs of the
    target sizes (each run is 4-connected), assigned to robots in order of their start along
    the short axis. The fallback is reported in ``Plan.notes``.
Deterministic for a given seed (numpy ``default_rng(seed)`` drives R_i and the STC tie-breaks).
"""
from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely import box, union_all

from simulation.geometry import INSIDE_MARGIN_M, coverable_area, free_area, move_inside, reachable_area
from simulation.model import MapSpec, Plan, RobotSpec
from simulation.planners import check_plan_inputs, stc

PLANNER_NAME = "DARP"
MIN_CELL_SHARE = 0.01  # a cell is free for a robot when this share of it is area its kind covers


@dataclass(frozen=True)
class DarpGrid:
    """A DARP cell grid fitted to a rectangular map: ``n_rows`` x ``n_cols`` cells of
    ``cell_width_m`` x ``cell_height_m``; sub-cells are half as wide and half as tall."""

    n_rows: int
    n_cols: int
    cell_width_m: float
    cell_height_m: float

    @property
    def subcell_size_m(self) -> tuple[float, float]:
        return (self.cell_width_m / 2.0, self.cell_height_m / 2.0)

    def cell_of(self, xy: tuple[float, float]) -> tuple[int, int]:
        """(row, col) of the cell holding point ``xy`` (points on the far edges belong to the last
        row/column)."""
        col = min(max(math.floor(xy[0] / self.cell_width_m), 0), self.n_cols - 1)
        row = min(max(math.floor(xy[1] / self.cell_height_m), 0), self.n_rows - 1)
        return row, col


@dataclass(frozen=True)
class DarpPartition:
    """Result of :func:`darp_partition`.

    ``assignment`` is an (n_rows, n_cols) array of robot indices; ``start_cells`` the (row, col)
    start cells after de-duplication; ``threshold_cells`` the imbalance threshold in force when
    the iteration stopped; ``fallback`` is True when the snake-strip fallback replaced DARP.
    """

    assignment: np.ndarray
    start_cells: tuple[tuple[int, int], ...]
    iterations: int
    threshold_cells: float
    converged: bool
    fallback: bool
    target_cells: np.ndarray


def fit_grid(world: MapSpec, min_sensing_radius_m: float, min_cells: int = 1) -> DarpGrid:
    """The DARP grid for a map and the fleet's smallest sensing radius.

    Sub-cells are at most sqrt(2) r on a side (inscribed in the sensing disk), cells twice that;
    the cell counts are rounded up and the cells shrunk to tile the map exactly. A map too small
    to give every robot a cell (fewer than ``min_cells``) gets a finer grid (cell side halved until
    it does): a deviation from the paper's rule, which has no answer there. O(log min_cells).

    >>> g = fit_grid(MapSpec("m", 400.0, 800.0), 12.0)
    >>> (g.n_rows, g.n_cols, round(g.cell_width_m, 3))
    (24, 12, 33.333)
    """
    if not (world.width_m > 0 and world.height_m > 0):
        raise ValueError(f"map sides must be positive, got {world.width_m} x {world.height_m}")
    if not min_sensing_radius_m > 0:
        raise ValueError(f"sensing radius must be positive, got {min_sensing_radius_m}")
    cell_max_m = 2.0 * math.sqrt(2.0) * min_sensing_radius_m
    while True:
        n_cols = max(1, math.ceil(world.width_m / cell_max_m - 1e-9))
        n_rows = max(1, math.ceil(world.height_m / cell_max_m - 1e-9))
        if n_rows * n_cols >= min_cells:
            break
        cell_max_m /= 2.0
    return DarpGrid(n_rows, n_cols, world.width_m / n_cols, world.height_m / n_rows)


def _distinct_start_cells(shape: tuple[int, int], start_cells: Sequence[tuple[int, int]],
                          allowed: np.ndarray | None = None) -> list[int]:
    """Flat start cells, each robot moved to the nearest free cell if an earlier one holds it
    (or, with ``allowed`` (n_robots, n_cells), if the robot may not have its start cell)."""
    n_rows, n_cols = shape
    rows, cols = np.divmod(np.arange(n_rows * n_cols), n_cols)
    taken = np.zeros(n_rows * n_cols, dtype=bool)
    flat = []
    for robot, (row, col) in enumerate(start_cells):
        if not (0 <= row < n_rows and 0 <= col < n_cols):
            raise ValueError(f"start cell {(row, col)} is outside the {n_rows} x {n_cols} grid")
        dist = np.hypot(rows - row, cols - col)
        dist[taken] = np.inf
        if allowed is not None:
            dist[~allowed[robot]] = np.inf
            if not np.isfinite(dist).any():
                raise ValueError(f"robot {robot} has no free grid cell left to start in")
        cell = int(np.argmin(dist))  # first minimum: ties broken by row-major index
        taken[cell] = True
        flat.append(cell)
    return flat


def _target_cells(n_cells: int, n_robots: int, target_shares: Sequence[float] | None) -> np.ndarray:
    if target_shares is None:
        shares = np.ones(n_robots)
    else:
        shares = np.asarray(target_shares, dtype=float)
        if shares.shape != (n_robots,) or not np.all(np.isfinite(shares)) or np.any(shares <= 0):
            raise ValueError(f"target_shares must be {n_robots} positive numbers, got {target_shares}")
    targets = shares / shares.sum() * n_cells
    if np.any(targets < 1.0):
        raise ValueError(f"a target share below one cell ({targets.min():.2f} of {n_cells} cells)")
    return targets


def _snake_partition(shape: tuple[int, int], start_flat: Sequence[int], targets: np.ndarray,
                     free: np.ndarray | None = None) -> np.ndarray:
    """Fallback: consecutive runs of a boustrophedon cell order along the long axis (over the
    ``free`` cells only when given: runs are then not always connected, and obstacle cells get -1)."""
    n_rows, n_cols = shape
    grid = np.arange(n_rows * n_cols).reshape(n_rows, n_cols)
    lanes = grid.T if n_rows >= n_cols else grid  # one lane per column of a tall map
    lanes = [lane if k % 2 == 0 else lane[::-1] for k, lane in enumerate(lanes)]
    order = np.concatenate(lanes)
    if free is not None:
        order = order[free[order]]
    bounds = np.rint(np.concatenate([[0.0], np.cumsum(targets)])).astype(int)
    start_rows, start_cols = np.divmod(np.asarray(start_flat), n_cols)
    across = start_cols if n_rows >= n_cols else start_rows
    robots_in_order = np.lexsort((start_rows + start_cols, across))
    assignment = np.full(n_rows * n_cols, -1, dtype=np.int64)
    for k, robot in enumerate(robots_in_order):
        assignment[order[bounds[k]:bounds[k + 1]]] = robot
    return assignment.reshape(shape)


def darp_partition(shape: tuple[int, int], start_cells: Sequence[tuple[int, int]], rng: np.random.Generator,
                   target_shares: Sequence[float] | None = None, *, max_iter: int = 1500,
                   relax_every: int = 50, max_imbalance_fraction: float = 0.25, balance_gain: float = 0.02,
                   connectivity_variation: float = 0.01, random_level: float = 1e-4,
                   allowed: np.ndarray | None = None) -> DarpPartition:
    """Divide a free grid of ``shape`` (n_rows, n_cols) cells among robots starting at
    ``start_cells`` into connected regions of the target sizes (DARP, see the module docstring).

    ``target_shares`` (positive, any scale) default to equal shares. The threshold is relaxed up to
    max(2 cells, ``max_imbalance_fraction`` x the smallest target); beyond that, or after
    ``max_iter`` iterations, the snake fallback is returned. ``balance_gain`` is c,
    ``connectivity_variation`` cc, ``random_level`` rl. The iteration runs compiled
    (:func:`simulation.kernels.darp.darp_iterate`, the array program's operations element by
    element, the noise drawn from ``rng`` as ``rng.uniform`` would). Each iteration is O(n N) for
    n robots and N cells (argmin, counts, one connected-components pass over all regions, the
    three terms' ``log1p`` per pair), plus O(N x region) per disconnected region (exact distances
    to its home and stray parts). At most ``max_iter`` iterations.

    Obstacles: ``allowed`` (n_robots, n_rows * n_cols) bool marks the cells each robot may take
    (its kind's obstacles are False); a cell no robot may take is an obstacle, assigned -1, and
    only the other cells are divided (as in Kapoutsis et al., whose grid carries obstacle cells;
    per-robot obstacles extend it to robots of different kinds). A disallowed pair has E = inf.
    Deviation: cells that some robots may not take (a no-go zone for ground robots) can only go
    to the others, so a region may have, besides the component holding its start, components
    holding such restricted cells (the robot transits between them); only components with
    neither count as disconnected. Without it a zone reachable by one aerial robot would have to
    join that robot's home component through cells the ground robots compete for.

    >>> p = darp_partition((2, 4), [(0, 0), (0, 3)], np.random.default_rng(0))
    >>> p.assignment.tolist(), p.converged
    ([[0, 0, 1, 1], [0, 0, 1, 1]], True)
    """
    from simulation.kernels.darp import darp_iterate  # numba: loaded only when planning
    from simulation.kernels.numeric import log  # the C library's log on every CPU

    n_rows, n_cols = shape
    n_cells = n_rows * n_cols
    n_robots = len(start_cells)
    if n_robots == 0:
        raise ValueError("DARP needs at least one robot")
    if max_iter < 0 or relax_every < 1:
        raise ValueError(f"need max_iter >= 0 and relax_every >= 1, got {max_iter} and {relax_every}")
    free = None if allowed is None else allowed.any(axis=0)
    restricted = None if allowed is None else (free & ~allowed.all(axis=0)).astype(float)
    n_free = n_cells if free is None else int(free.sum())
    if n_robots > n_free:
        raise ValueError(f"{n_robots} robots but only {n_free} free grid cells")
    targets = _target_cells(n_free, n_robots, target_shares)
    start_flat = np.asarray(_distinct_start_cells(shape, start_cells, allowed))
    start_cells_used = tuple(tuple(int(v) for v in divmod(int(c), n_cols)) for c in start_flat)
    rows, cols = np.divmod(np.arange(n_cells), n_cols)
    start_rows, start_cols = np.divmod(start_flat, n_cols)
    distance = np.hypot(rows[None, :] - start_rows[:, None], cols[None, :] - start_cols[:, None])
    # log E_i; the own start cell (distance 0) is forced below, so flooring it is harmless.
    log_eval = log(np.maximum(distance, 1e-3).ravel()).reshape(distance.shape)
    if allowed is not None:
        log_eval[~allowed] = np.inf
    # Links between 4-neighbour cells that may join one region (both free).
    free_grid = np.ones(shape, bool) if free is None else free.reshape(shape)
    link_h = np.ascontiguousarray(free_grid[:, :-1] & free_grid[:, 1:])
    link_v = np.ascontiguousarray(free_grid[:-1, :] & free_grid[1:, :])
    free_flat = free_grid.ravel()
    restricted_flat = np.zeros(n_cells) if restricted is None else restricted
    polygon = allowed is not None
    max_threshold = max(2.0, max_imbalance_fraction * float(targets.min()))
    converged, iteration, threshold, assignment = darp_iterate(
        log_eval, np.ones_like(log_eval, dtype=bool) if allowed is None else allowed, start_flat, free_flat,
        link_h, link_v, restricted_flat, n_cols, polygon, targets, max_iter, relax_every, max_threshold,
        balance_gain, connectivity_variation, random_level, rng)
    if converged:
        return DarpPartition(assignment.reshape(shape), start_cells_used, iteration, threshold, True, False, targets)
    assignment = _snake_partition(shape, start_flat, targets, free)
    if allowed is not None:
        assignment = _respect_allowed(assignment, allowed, n_cols)
    return DarpPartition(assignment, start_cells_used, iteration, threshold, False, True, targets)


def _respect_allowed(assignment: np.ndarray, allowed: np.ndarray, n_cols: int) -> np.ndarray:
    """The fallback strips ignore which robot may take a cell: give each cell its robot may not
    take to the allowed robot holding the nearest cell (grid distance). O(bad cells x cells)."""
    flat = assignment.ravel().copy()
    rows, cols = np.divmod(np.arange(len(flat)), n_cols)
    for cell in np.flatnonzero(flat >= 0):
        if allowed[flat[cell], cell]:
            continue
        d = np.hypot(rows - rows[cell], cols - cols[cell])
        owners = flat >= 0
        owners &= allowed[np.maximum(flat, 0), cell]  # cells whose robot may take this cell
        owners[cell] = False
        if owners.any():
            flat[cell] = flat[np.flatnonzero(owners)[np.argmin(d[owners])]]
        else:  # no robot of an allowed kind holds any cell yet: the first allowed robot takes it
            flat[cell] = int(np.flatnonzero(allowed[:, cell])[0])
    return flat.reshape(assignment.shape)


def _region_geometry(grid: DarpGrid, cells_rc: np.ndarray, world: MapSpec):
    """Union of the region's cells (row runs merged first, in row-major order), clipped to the
    map's free area."""
    rows, cols = cells_rc[np.lexsort((cells_rc[:, 1], cells_rc[:, 0]))].T
    first = np.flatnonzero(np.r_[True, (rows[1:] != rows[:-1]) | (cols[1:] != cols[:-1] + 1)])
    last = np.r_[first[1:], len(rows)] - 1  # each run's last cell
    row, lo, hi = rows[first], cols[first], cols[last]
    boxes = shapely.box(lo * grid.cell_width_m, row * grid.cell_height_m,
                        (hi + 1) * grid.cell_width_m, (row + 1) * grid.cell_height_m)
    if world.is_rectangle:
        return union_all(boxes).intersection(box(0.0, 0.0, world.width_m, world.height_m))
    return union_all(boxes).intersection(free_area(world))


def cell_boxes(grid: DarpGrid):
    """Shapely boxes of every DARP cell, flat row-major."""
    rows, cols = np.divmod(np.arange(grid.n_rows * grid.n_cols), grid.n_cols)
    return shapely.box(cols * grid.cell_width_m, rows * grid.cell_height_m,
                       (cols + 1) * grid.cell_width_m, (rows + 1) * grid.cell_height_m)


def allowed_cells(grid: DarpGrid, world: MapSpec, fleet: Sequence[RobotSpec]) -> np.ndarray | None:
    """(n_robots, n_cells) bool: the cells robot i may take, None on a rectangle (all cells).

    A cell is allowed for a robot when at least ``MIN_CELL_SHARE`` of it lies in the area its
    kind can cover (free area minus the zones blocking the kind); cells that are (nearly) all
    hole, outside the boundary or blocked for the kind are its obstacle cells.
    """
    if world.is_rectangle:
        return None
    return np.array([_allowed_for_kind(grid, world, r.kind) for r in fleet])


@functools.lru_cache(maxsize=128)
def _allowed_for_kind(grid: DarpGrid, world: MapSpec, kind: str) -> np.ndarray:
    """The cells of ``grid`` a robot of ``kind`` may take (read-only: shared by the runs on one
    map). Only the cells the coverable area partly covers need their share measured (an
    intersection each): a cell inside it has share 1, a cell apart from it share 0, whatever
    the threshold, and the prepared predicates that tell them apart cost far less."""
    boxes = cell_boxes(grid)
    area = coverable_area(world, kind)
    shapely.prepare(area)
    allowed = shapely.contains(area, boxes)
    edge = shapely.intersects(area, boxes) & ~allowed
    cell_area = grid.cell_width_m * grid.cell_height_m
    allowed[edge] = shapely.area(shapely.intersection(area, boxes[edge])) >= MIN_CELL_SHARE * cell_area
    allowed.flags.writeable = False
    return allowed


def _components(cells_rc: np.ndarray) -> list[np.ndarray]:
    """The 4-connected components of a set of cells (one, unless the fallback split a region),
    in the order of their first cell."""
    from simulation.kernels.darp import cell_components  # numba: loaded only when planning
    label, n = cell_components(np.ascontiguousarray(cells_rc))  # C layout, as the STC kernels get: one compiled copy
    return [cells_rc[label == k] for k in range(n)]


def _stc_waypoints(cells_rc: np.ndarray, grid: DarpGrid, start_xy, rng) -> np.ndarray:
    """STC loop waypoints of a region; a region split into several components (fallback on a
    polygon map only) is covered component by component, nearest next."""
    parts = _components(cells_rc) if len(cells_rc) > 1 else [cells_rc]
    out, here = [], np.asarray(start_xy, float)
    while parts:
        if len(parts) > 1:
            centres = [stc.subcell_centres_xy(2 * p, grid.subcell_size_m) for p in parts]
            k = int(np.argmin([np.min(np.hypot(*(c - here).T)) for c in centres]))
        else:
            k = 0
        loop_rc = stc.stc_path(parts.pop(k), grid.subcell_size_m, tuple(here), rng)
        out.append(stc.subcell_centres_xy(stc.compress_collinear(loop_rc), grid.subcell_size_m))
        here = out[-1][-1]
    return np.vstack(out)


def plan(fleet: Sequence[RobotSpec], world: MapSpec, starts: Sequence[tuple[float, float]], seed: int) -> Plan:
    """DARP partition of the map on the finest-footprint grid, then an STC loop per robot.

    Waypoints are sub-cell centres in STC loop order from the sub-cell nearest the robot's start,
    with straight runs compressed to their endpoints (coverage unchanged). The start position
    itself is not a waypoint. Regions are shapely (Multi)Polygons of each robot's cells.
    Cost: O(I n C) for I DARP iterations (at most ``max_iter`` of :func:`darp_partition`), n robots
    and C cells, plus GEOS's union of each region's cells; the iteration (a ``log1p`` of fresh
    noise per robot, cell and iteration) and the union dominate (measured per fleet size:
    docs/performance.md, benchmarks/bench_run_cpu.py).

    Polygon maps: the grid spans the map's box and carries obstacle cells per robot kind
    (:func:`allowed_cells`); a sub-cell centre a robot may not reach (in a hole for a ground
    robot, in a zone blocking its kind, outside the boundary) is moved to the nearest point
    ``INSIDE_MARGIN_M`` inside the area it may reach, so every waypoint is reachable; the
    executor routes the links between waypoints around what blocks the robot.
    """
    check_plan_inputs("DARP", fleet, world, starts)
    allowed = None
    grid = fit_grid(world, min(robot.sensing_radius_m for robot in fleet), min_cells=len(fleet))
    if not world.is_rectangle:
        allowed = allowed_cells(grid, world, fleet)
        while allowed.any(axis=0).sum() < len(fleet):  # too few free cells: refine, as fit_grid does
            grid = DarpGrid(2 * grid.n_rows, 2 * grid.n_cols, grid.cell_width_m / 2, grid.cell_height_m / 2)
            allowed = allowed_cells(grid, world, fleet)
    rng = np.random.default_rng(seed)
    partition = darp_partition((grid.n_rows, grid.n_cols), [grid.cell_of(xy) for xy in starts], rng,
                               allowed=allowed)
    waypoints, regions = [], []
    for robot, start_xy in enumerate(starts):
        cells_rc = np.argwhere(partition.assignment == robot)
        if allowed is None:
            loop_rc = stc.stc_path(cells_rc, grid.subcell_size_m, start_xy, rng)
            waypoints.append(stc.subcell_centres_xy(stc.compress_collinear(loop_rc), grid.subcell_size_m))
        else:
            reach = reachable_area(world, fleet[robot].kind)
            waypoints.append(move_inside(reach, _stc_waypoints(cells_rc, grid, start_xy, rng), INSIDE_MARGIN_M))
        regions.append(_region_geometry(grid, cells_rc, world))
    notes = ""
    if partition.fallback:
        notes = (f"DARP found no connected partition within {partition.threshold_cells:.0f} cells of the "
                 f"targets in {partition.iterations} iterations; used the snake-order strip fallback")
    return Plan(planner=PLANNER_NAME, waypoints=waypoints, regions=regions, notes=notes)
