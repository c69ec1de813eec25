"""Shared core of the heterogeneity-aware planners (DARP-W, AGD-W): measured coverage rates,
finish-time balancing and free disposal.

A planner built on this module supplies ``partition(active, weights) -> (regions, notes)``: a
region per active robot (any value with an ``area`` in m^2) with area shares proportional to
``weights``; ``cover(region, robot, start) -> waypoints`` (its lanes, :mod:`.lanes`); and
``geometry(region)``, the shapely geometry reported in the plan (built for the final plan only).
Everything else is common:

1. **Effective rate** (:func:`effective_rate_m2ps`). A robot's coverage rate is measured, not
   assumed: its own lanes (:mod:`.lanes`) over a ``REFERENCE_STRIP_M`` rectangle, flown by the
   real executor (Reeds-Shepp turns, speed profile), give area / duration. Cached per robot
   spec (one executor call, ~5 ms). The paper's v_max x r_s ignores turns and acceleration:
   measured on the catalog's robots, the strip rate is 0.58 (aerial_l V1) to 0.71 (ground V1)
   of 2 r_s v_max, so weights by v_max r_s overload the fast aerial_l.
2. **Balancing** (:func:`balance`). Shares start at the effective rates; each round partitions,
   plans every region's lanes, executes them (the executor's duration includes the transit
   from the start) and sets each robot's next weight to its measured rate on its own region,
   area / finish time, the fixed point of which is equal finish times. ``BALANCE_ROUNDS`` rounds
   at most, stopping once the finish times are within ``BALANCE_TOLERANCE``; the round with the
   shortest makespan is kept.
3. **Free disposal** (:func:`plan_with_free_disposal`). Giving a robot a region can make the
   mission slower (a slow robot far from its region, a share too small for a lane). Greedy
   backward elimination: from the whole fleet, try removing one robot of each (type, variant)
   group (its last in fleet order) or the whole group, and move to the best of these subsets;
   descend while that subset's balanced makespan is within ``DISPOSAL_LOOKAHEAD`` of the best
   plan seen (a removal that does not pay can still open one that does: dropping a second slow
   robot can free a better partition), and return the best plan seen (a subset replaces it only
   when faster by more than ``DISPOSAL_GAIN``). Each candidate is balanced
   from scratch exactly as that robot subset alone would be (memoised per subset), so when the
   subset is a smaller fleet's robots at their starts, the candidate *is* that fleet's balanced
   plan: appending a robot to a fleet cannot lose more than ``DISPOSAL_GAIN`` against the
   smaller fleet's first balancing. Idle robots stay at their depot (no
   waypoints, no energy; they still count in the fleet's cost) and are named in the notes.
   Cost: at most groups x robots balancings, in practice 1 + groups (no removal pays).

The planning objective is the makespan of full coverage (the planners do not know the task's
coverage level); the design table's time is the time to the task's coverage, which with
balanced finish times is close to a fixed fraction of the makespan.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from shapely.geometry import Polygon, box

from simulation.executor import execute
from simulation.model import Plan, RobotSpec
from simulation.planners.lanes import lane_waypoints

REFERENCE_STRIP_M = (150.0, 400.0)  # width x length: about one robot's piece of a 400 m x 800 m map
BALANCE_ROUNDS = 3
BALANCE_TOLERANCE = 0.02  # stop balancing when (max - min) / max finish time is below this
DISPOSAL_GAIN = 0.002  # a subset replaces the best plan only if it is faster by more than this fraction
DISPOSAL_LOOKAHEAD = 0.05  # the descent goes on while its best subset is within this of the best plan

Partition = Callable[[Sequence[int], np.ndarray], tuple[list, str]]


@functools.lru_cache(maxsize=None)
def effective_rate_m2ps(robot: RobotSpec) -> float:
    """Area per second the robot achieves sweeping its own lanes over the reference strip."""
    width_m, length_m = REFERENCE_STRIP_M
    start = (0.5 * width_m, 0.0)
    waypoints = lane_waypoints(box(0.0, 0.0, width_m, length_m), robot.sensing_radius_m, start)
    return width_m * length_m / execute(robot, start, waypoints).duration_s


@dataclass
class Trial:
    """One candidate plan: the active robots (fleet indices) and, per fleet robot, its region
    (empty when idle), waypoints and executed finish time (0 when idle)."""

    active: tuple[int, ...]
    regions: list
    waypoints: list[np.ndarray]
    finish_s: np.ndarray
    notes: str

    @property
    def makespan_s(self) -> float:
        return float(self.finish_s.max())

    def measured_rates(self) -> np.ndarray:
        """Area / finish time per active robot (m^2/s), in ``active`` order."""
        return np.array([self.regions[j].area / max(self.finish_s[j], 1e-9) for j in self.active])


def _trial(fleet, starts, active, weights, partition: Partition, cover) -> Trial:
    regions, notes = partition(active, weights)
    all_regions: list = [Polygon() for _ in fleet]
    waypoints = [np.empty((0, 2)) for _ in fleet]
    finish = np.zeros(len(fleet))
    for j, region in zip(active, regions):
        robot = fleet[j]
        all_regions[j] = region
        waypoints[j] = cover(region, robot, starts[j])
        finish[j] = execute(robot, starts[j], waypoints[j]).duration_s
    return Trial(tuple(active), all_regions, waypoints, finish, notes)


def balance(fleet: Sequence[RobotSpec], starts, active: Sequence[int], partition: Partition, cover) -> Trial:
    """Partition among ``active`` robots with shares iterated to equal executed finish times."""
    weights = np.array([effective_rate_m2ps(fleet[j]) for j in active])
    best = None
    for _ in range(BALANCE_ROUNDS):
        trial = _trial(fleet, starts, active, weights, partition, cover)
        if best is None or trial.makespan_s < best.makespan_s:
            best = trial
        finish = trial.finish_s[list(active)]
        if (finish.max() - finish.min()) <= BALANCE_TOLERANCE * finish.max():
            break
        weights = trial.measured_rates()
    return best


def plan_with_free_disposal(planner: str, fleet: Sequence[RobotSpec], starts, partition: Partition,
                            cover, geometry=lambda region: region) -> Plan:
    """The balanced plan of the best robot subset found by greedy elimination (module doc, 3)."""
    memo: dict = {}

    def balanced(active: tuple[int, ...]) -> Trial:
        if active not in memo:
            memo[active] = balance(fleet, starts, active, partition, cover)
        return memo[active]

    current = best_seen = balanced(tuple(range(len(fleet))))
    while len(current.active) > 1:
        groups: dict = {}  # (type, variant) -> active members, in fleet order
        for j in current.active:
            groups.setdefault((fleet[j].robot_type, fleet[j].variant), []).append(j)
        # One robot of a group (its last in fleet order, as in a sub-fleet with one robot fewer), or all.
        removals = [{members[-1]} for members in groups.values()]
        removals += [set(members) for members in groups.values() if 1 < len(members) < len(current.active)]
        candidates = [balanced(tuple(k for k in current.active if k not in gone)) for gone in removals]
        current = min(candidates, key=lambda t: t.makespan_s)
        if current.makespan_s < (1.0 - DISPOSAL_GAIN) * best_seen.makespan_s:
            best_seen = current
        elif current.makespan_s > (1.0 + DISPOSAL_LOOKAHEAD) * best_seen.makespan_s:
            break
    current = best_seen
    idle = [j for j in range(len(fleet)) if j not in current.active]
    notes = [current.notes] if current.notes else []
    if idle:
        notes.append("idle at depot (free disposal): " + ", ".join(f"robot {j} ({fleet[j].label})" for j in idle))
    regions = [geometry(r) if j in current.active else r for j, r in enumerate(current.regions)]
    return Plan(planner=planner, waypoints=current.waypoints, regions=regions, notes="; ".join(notes))


def share_anchor_params(start_params: np.ndarray, active: Sequence[int], shares: np.ndarray,
                        vertex_params: np.ndarray, perimeter_m: float) -> np.ndarray:
    """Boundary parameters (arc length) of the ``active`` robots' anchors, in ``active`` order.

    The arc is the run of whole boundary edges holding the fleet's starts (``start_params``, one
    per fleet robot; ``vertex_params`` are the boundary's vertices, the cycle is opened at the
    largest gap between starts): the bottom edge for the default starts. The active robots, kept
    in the order of their starts, divide it in proportion to ``shares`` (in ``active`` order),
    each anchor in the middle of its part. The arc depends on neither which robots are active nor
    how many start on it, so a subset plans the same pieces as a sub-fleet starting on the same
    edge, and appending a robot moves the others' anchors only by the change of shares.

    >>> vertices = np.array([0.0, 800.0, 1200.0, 2000.0])   # box(0, 0, 400, 800): bottom edge 2000-2400
    >>> share_anchor_params(np.array([2050.0, 2150.0, 2250.0, 2350.0]), [0, 1, 2, 3],
    ...                     np.array([0.1, 0.1, 0.4, 0.4]), vertices, 2400.0).round(6).tolist()
    [2020.0, 2060.0, 2160.0, 2320.0]
    """
    n = len(start_params)
    params = start_params % perimeter_m
    order = np.argsort(params, kind="stable")
    gaps = np.diff(np.append(params[order], params[order][0] + perimeter_m))
    origin = params[order][(int(np.argmax(gaps)) + 1) % n]  # the first start after the largest gap
    unwrapped = (params - origin) % perimeter_m
    vertices = np.sort((np.asarray(vertex_params, float) - origin) % perimeter_m)
    vertices = np.concatenate([vertices - perimeter_m, vertices, vertices + perimeter_m])
    lo = vertices[np.searchsorted(vertices, 0.0, side="right") - 1]  # the edge start at or before the first start
    hi = vertices[np.searchsorted(vertices, unwrapped.max(), side="left")]  # edge end at or after the last
    if hi - lo <= 1e-9 * perimeter_m:  # every start on one vertex: the edge after it
        hi = vertices[np.searchsorted(vertices, lo, side="right")]
    active = np.asarray(active)
    rank = np.argsort(unwrapped[active], kind="stable")
    ordered = np.asarray(shares, float)[rank]
    out = np.empty(len(active))
    out[rank] = (origin + lo + (hi - lo) * (np.cumsum(ordered) - 0.5 * ordered)) % perimeter_m
    return out


def idle_robots(notes: str) -> list[int]:
    """Fleet indices of the robots a plan's (or run's) notes report idle; [] when none."""
    marker = "idle at depot (free disposal): "
    if marker not in notes:
        return []
    listed = notes.split(marker, 1)[1].split(";")[0]
    return [int(part.split()[1]) for part in listed.split(", ")]


def shares_error(regions: Sequence, weights: Sequence[float]) -> float:
    """Largest relative deviation of the regions' area shares from the weights' shares."""
    areas = np.array([r.area for r in regions])
    target = np.asarray(weights, float) / np.sum(weights)
    return float(np.max(np.abs(areas / areas.sum() - target) / target))
