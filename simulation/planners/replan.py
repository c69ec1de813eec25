"""Replanning after a failure: the survivors re-plan the uncovered remainder and fly on.

A mission whose scenario has ``replan`` set (:class:`simulation.scenarios.Scenario`) is flown
by :func:`fly_with_replanning` instead of "everyone flies the nominal plan, a failed robot just
stops". At each failure time t (the earliest dropout among the robots still flying; robots
failing at the same t are handled together):

1. **Covered at t**: the evaluator's first-visit raster
   (:func:`simulation.evaluator.first_visit_times_s`) of every trajectory flown so far, the cells
   first seen at or before t (only the flown prefix decides that).
2. **The remainder** (:func:`remainder_world`): the run's map with every block of
   ``block`` x ``block`` raster cells whose free cells are all covered made a hole. Blocks are
   ``BLOCK_RADIUS_FRACTION`` of the smallest survivor's sensing radius (at least one raster
   cell), aligned with the raster, so a raster cell is in the remainder exactly when its block
   holds an uncovered free cell: the remainder holds everything still to cover, plus the covered
   cells of partly covered blocks. Holes are rectangles (runs of blocks in a row, merged with
   equal runs of the rows above), so a planner's polygon path meets simple, axis-aligned geometry.
3. **Survivors** (every robot whose dropout lies after t, robots that finished their part
   included: they wait where they stopped) are planned by the run's own planner on the
   remainder, from their positions at t (clipped to the map box), with the catalog robots (the
   planner knows no wind): DARP-W and AGD-W re-partition the remainder among them with their
   balancing and free disposal, DARP divides its grid's remainder cells, AGD the remainder's
   area, MRTA allocates it and runs its ergodic coverage. A planner that stops at a coverage
   target gets the run's target rescaled to the remainder (:meth:`Remainder.coverage_target`);
   when the target is already met, or nothing is left, nobody re-plans.
   Holes block ground robots, but covered ground does not: on a rectangle map ground survivors
   are planned as aerial (the kind changes nothing else there); on a polygon map they keep their
   kind and the blocks within ``GROUND_CLEARANCE_BLOCKS`` blocks of them stay open, so they are
   not walled in (conservative: elsewhere they plan round covered ground). A planner that refuses
   the remainder (ValueError, e.g. a share below one of its cells) leaves the survivors on their
   plans, as without replanning, and the run's notes say so.
4. **Flown on** from rest at their positions (the new trajectory starts at zero speed facing its
   first waypoint; the deceleration from the speed at t and the heading at t are not carried
   over), by the executor on the run's own map (covered ground is free to cross), with the
   scenario's speed and power factors; time and energy continue from t.

Then the next failure among the survivors, on the trajectories as now flown. The evaluator then
scores the stitched trajectories over the whole mission. A fleet of one robot has no survivors:
its failure ends the mission exactly as without replanning.

Cost per failure: one first-visit raster of the fleet plus one plan of the survivors on a
polygon map (the planner's cost on the remainder) plus their execution.
"""
from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from simulation.evaluator import first_visit_times_s, free_cell_mask, raster_shape
from simulation.executor import execute, truncate
from simulation.model import MapSpec, RobotSpec, Trajectory

BLOCK_RADIUS_FRACTION = 0.5  # remainder block side, in the smallest survivor's sensing radii
GROUND_CLEARANCE_BLOCKS = 2  # polygon maps: blocks kept open round a ground survivor


@dataclass(frozen=True)
class Remainder:
    """What is left to cover at a failure: the planning map, its share of the free raster cells
    (``cells``: free raster cells in it; ``covered_cells``: free cells covered by t over the whole
    map; ``free_cells``: the map's free cells)."""

    world: MapSpec
    cells: int
    covered_cells: int
    free_cells: int

    def coverage_target(self, run_target: float | None) -> float | None:
        """The run's coverage target as a fraction of the remainder (None: cover it all), or 0.0
        when the run's target is met already. Conservative: every uncovered free cell lies in
        the remainder, so covering a fraction f of it newly covers at least f R - (R - U) cells
        (R remainder cells, U uncovered ones); f = 1 - (1 - target) A / R (A free cells) brings
        the whole map to the target even if the planner re-covers the covered ones first. O(1)."""
        if run_target is None:
            return None
        if run_target * self.free_cells <= self.covered_cells or self.cells == 0:
            return 0.0
        return min(1.0, max(0.0, 1.0 - (1.0 - run_target) * self.free_cells / self.cells))


def _block_rectangles(covered_blocks: np.ndarray, edges_y: np.ndarray, edges_x: np.ndarray) -> list:
    """Rectangles (as rings) tiling the True blocks: runs along each row, a run merged into the
    rectangle above it when that one spans exactly the same columns. O(blocks)."""
    open_runs: dict = {}  # (i0, i1) -> row where the rectangle started
    rings = []

    def close(i0, i1, j0, j1):
        x0, x1, y0, y1 = float(edges_x[i0]), float(edges_x[i1]), float(edges_y[j0]), float(edges_y[j1])
        rings.append(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))

    for j, row in enumerate(covered_blocks):
        padded = np.concatenate(([False], row, [False]))
        change = np.flatnonzero(padded[1:] != padded[:-1])
        runs = set(zip(change[::2].tolist(), change[1::2].tolist(), strict=True))
        for run in [r for r in open_runs if r not in runs]:
            close(*run, open_runs.pop(run), j)
        for run in runs:
            open_runs.setdefault(run, j)
    for run, j0 in sorted(open_runs.items()):
        close(*run, j0, len(covered_blocks))
    return sorted(rings)


def remainder_world(world: MapSpec, covered: np.ndarray, cell_m: float, block_m: float,
                    open_xy: Sequence[tuple[float, float]] = ()) -> Remainder:
    """The map with its fully covered blocks as holes (module doc, 2). ``covered``: the raster
    (:func:`simulation.evaluator.raster_shape` of ``world`` and ``cell_m``) of cells covered so
    far; ``open_xy``: points whose neighbourhood (``GROUND_CLEARANCE_BLOCKS`` blocks) stays open.
    Targets are dropped (planners never read them). O(raster cells)."""
    n_rows, n_cols, ch, cw = raster_shape(world, cell_m)
    free = free_cell_mask(world, cell_m)
    b = max(1, int(block_m / max(ch, cw)))
    rows_b, cols_b = -(-n_rows // b), -(-n_cols // b)
    pad = np.zeros((rows_b * b, cols_b * b), bool)
    todo = free & ~covered
    pad[:n_rows, :n_cols] = todo
    open_blocks = ~pad.reshape(rows_b, b, cols_b, b).any(axis=(1, 3))  # no uncovered free cell
    pad[:] = False
    pad[:n_rows, :n_cols] = free
    has_free = pad.reshape(rows_b, b, cols_b, b).any(axis=(1, 3))
    holes_b = open_blocks & has_free
    edges_y = np.minimum(np.arange(rows_b + 1) * b, n_rows) * ch
    edges_x = np.minimum(np.arange(cols_b + 1) * b, n_cols) * cw
    for x, y in open_xy:
        ci, cj = min(int(x / (b * cw)), cols_b - 1), min(int(y / (b * ch)), rows_b - 1)
        g = GROUND_CLEARANCE_BLOCKS
        holes_b[max(0, cj - g):cj + g + 1, max(0, ci - g):ci + g + 1] = False
    in_remainder = np.repeat(np.repeat(~holes_b, b, axis=0), b, axis=1)[:n_rows, :n_cols] & free
    rings = _block_rectangles(holes_b, edges_y, edges_x)
    remainder = dataclasses.replace(world, name=f"{world.name} (remainder)", targets_xy=(),
                                    holes_xy=tuple(world.holes_xy) + tuple(rings), starts_xy=(), origin=None)
    return Remainder(remainder, int(in_remainder.sum()), int((free & covered).sum()), int(free.sum()))


@dataclass
class Flight:
    """The mission as flown: each robot's trajectory (fleet order), the waypoints it was given
    over the mission, one note per re-plan and the seconds spent re-planning (the planner's
    share of flying it)."""

    trajectories: list[Trajectory]
    waypoints: list[int]
    notes: list[str]
    replan_s: float = 0.0


def continued(prefix: Trajectory, suffix: Trajectory, t_s: float) -> Trajectory:
    """``prefix`` (cut at ``t_s``, or ended before it: the robot waited where it stopped) followed
    by ``suffix`` (starting where the prefix ends) shifted by ``t_s`` and by the prefix's energy;
    the suffix's first sample is dropped where the prefix already ends at ``t_s``. O(samples)."""
    first = 1 if prefix.t_s[-1] == t_s else 0
    energy_wh = float(prefix.energy_wh[-1])
    return Trajectory(*(np.concatenate((getattr(prefix, name), getattr(suffix, name)[first:] + shift))
                        for name, shift in (("t_s", t_s), ("x_m", 0.0), ("y_m", 0.0), ("heading_rad", 0.0),
                                            ("v_mps", 0.0), ("a_mps2", 0.0), ("energy_wh", energy_wh))))


def _position(traj: Trajectory, t_s: float, world: MapSpec) -> tuple[float, float]:
    cut = truncate(traj, t_s)
    x = min(max(float(cut.x_m[-1]), 0.0), world.width_m)
    y = min(max(float(cut.y_m[-1]), 0.0), world.height_m)
    return x, y


def fly_with_replanning(planner: str, world: MapSpec, robots: Sequence[RobotSpec], flown: Sequence[RobotSpec],
                        trajectories: Sequence[Trajectory], waypoints: Sequence[int], power_factors: Sequence[float],
                        dropout_s: Sequence[float], *, cell_m: float, ds_m: float, seed: int,
                        coverage_target: float | None) -> Flight:
    """The mission with re-plans at every failure (module doc). ``robots``: the catalog robots
    (the planner's), ``flown``: as they fly (speed factors applied); ``trajectories``: the nominal
    plan as flown (power factors applied, not yet cut at the dropouts), ``waypoints`` their
    waypoint counts. Returns the flight with every failed robot's trajectory cut at its dropout.
    O(failures x (raster + plan + execution))."""
    from simulation.planners import get_planner

    trajs = list(trajectories)
    given = list(waypoints)
    notes: list[str] = []
    replan_s = 0.0
    radii = [r.sensing_radius_m for r in robots]
    done = -math.inf  # failures at or before this time are handled
    while True:
        pending = [j for j, d in enumerate(dropout_s) if done < d < trajs[j].duration_s]
        if not pending:
            break
        t = min(dropout_s[j] for j in pending)
        failed = [j for j, d in enumerate(dropout_s) if d <= t]
        for j in failed:
            trajs[j] = truncate(trajs[j], dropout_s[j])
        done = t
        survivors = [j for j in range(len(robots)) if dropout_s[j] > t]
        if not survivors:
            continue
        covered = first_visit_times_s(world, trajs, radii, cell_m) <= t
        ground = [j for j in survivors if robots[j].kind == "ground"]
        positions = [_position(trajs[j], t, world) for j in survivors]
        walled = () if world.is_rectangle else [p for j, p in zip(survivors, positions, strict=True) if j in ground]
        rest = remainder_world(world, covered, cell_m, BLOCK_RADIUS_FRACTION * min(radii[j] for j in survivors), walled)
        target = rest.coverage_target(coverage_target)
        lost = ", ".join(str(j) for j in failed if dropout_s[j] == t)
        if rest.cells == 0 or target == 0.0:
            notes.append(f"robot {lost} failed at {t:.1f} s: nothing left to re-plan")
            continue
        planned = [dataclasses.replace(robots[j], kind="aerial") if world.is_rectangle and j in ground else robots[j]
                   for j in survivors]
        options = {} if target is None else {"coverage_target": target}
        tic = time.perf_counter()
        try:
            plan = get_planner(planner)(planned, rest.world, positions, seed, **options)
        except ValueError as error:  # a planner refusing the remainder: the fleet keeps its plan
            notes.append(f"robot {lost} failed at {t:.1f} s: the re-plan failed ({type(error).__name__}: {error}); "
                         "the survivors fly on as planned")
            continue
        finally:
            replan_s += time.perf_counter() - tic
        for j, wp in zip(survivors, plan.waypoints, strict=True):
            wp = np.asarray(wp, float).reshape(-1, 2)
            cut = truncate(trajs[j], t)
            here = (float(cut.x_m[-1]), float(cut.y_m[-1]))
            suffix = execute(flown[j], here, wp, ds_m=ds_m, world=world)
            if power_factors[j] != 1.0:
                suffix = dataclasses.replace(suffix, energy_wh=suffix.energy_wh * power_factors[j])
            trajs[j] = continued(cut, suffix, t)
            given[j] += len(wp)
        share = rest.cells / rest.free_cells
        notes.append(f"robot {lost} failed at {t:.1f} s: {len(survivors)} survivors re-planned "
                     f"{share:.1%} of the map" + (f" ({plan.notes})" if plan.notes else ""))
    return Flight(trajs, given, notes, replan_s)
