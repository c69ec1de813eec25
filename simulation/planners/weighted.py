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
2. **Score** (:func:`coverage_time_scorer`). A plan is judged by what the design table measures:
   the time at which the executed trajectories reach the run's coverage target (the task's
   required coverage, passed as ``coverage_target`` like MRTA's; ``simulation.planners``), by the
   evaluator's own first-visit raster at ``SCORE_CELL_M`` (~15 ms for 9 robots); the makespan
   when the target is full coverage or not given. Why not the makespan: with lanes, the time to
   95 % and the makespan rank plans differently (measured, DARP-W on Case Study I, 1 aerial_l V2 +
   2 ground V1: makespans 314 s and 317 s, times to 95 % 222 s and 298 s).
3. **Balancing** (:func:`balance`). Areas start proportional to the effective rates; each round
   partitions, plans every region's lanes and executes them, measures each robot's transit
   (straight-line time to its first waypoint, :func:`straight_time_s`) and sweep rate (area /
   (finish - transit)), and sets the next areas to equal finish times with these
   (:func:`balanced_areas`: F = (area + sum rate x transit) / sum rate; a robot whose transit
   alone is at least F keeps only ``MIN_SHARE``, so no robot is given a region it cannot reach
   before the others finish). ``BALANCE_ROUNDS`` rounds at most, stopping once the finish times
   are within ``BALANCE_TOLERANCE``; then ``SHRINK_FACTORS`` trials move area from the robots
   finishing last to the others (a robot's time is a step function of its area, one lane more
   past a multiple of its swath, so the fixed point can oscillate around a lane boundary). The
   trial with the best score is kept.
4. **Free disposal** (:func:`plan_with_free_disposal`). Giving a robot a region can make the
   mission slower (a slow robot far from its region, a share too small for a lane). The starts
   of a run are fixed (an idle robot still occupies its start), but the planner chooses which
   robots to idle. Greedy backward elimination from the whole fleet: each step considers
   removing the ``DISPOSAL_VERIFY`` single robots whose removal is predicted best (finish time
   of the rest from the current plan's measured rates and transits, :func:`predicted_finish_s`;
   which member of a group is idled matters, their starts differ), each (type, variant) group's
   last robot (the sub-fleet with one robot fewer) and whole groups; each such subset is
   *screened* by two executed and scored trials, at its predicted balanced areas and at its
   effective-rate shares (the first round of that sub-fleet planned alone: measured on Case Study
   I, a sub-fleet's best plan is often its first round), and only the best is balanced (3.). The descent goes on while that subset's score is within
   ``DISPOSAL_LOOKAHEAD`` of the best plan seen (a removal that does not pay can open one that
   does), and the best plan seen is returned (a subset replaces it only when faster by more than
   ``DISPOSAL_GAIN``). Idle robots stay at their depot (no waypoints, no energy; they still count
   in the fleet's cost) and are named in the notes. Cost: one balancing (<= 4 trials) plus, per
   descent step, two trials per candidate subset and one balancing; in practice 1-2 steps.

Deviation from an exact sub-fleet comparison: the design table's smaller fleet starts at other
positions (the default starts are spaced over the whole fleet), which no subset of the larger
fleet can reproduce; the screening compares the subsets this run's starts allow. Its measured
effect is in ``benchmarks/bench_hetero.py``.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from shapely.geometry import Polygon, box

from simulation.evaluator import first_visit_times_s, free_cell_mask
from simulation.executor import execute
from simulation.model import MapSpec, Plan, RobotSpec
from simulation.planners.lanes import lane_waypoints

REFERENCE_STRIP_M = (150.0, 400.0)  # width x length: about one robot's piece of a 400 m x 800 m map
BALANCE_ROUNDS = 3
SHRINK_FACTORS = (0.94,)  # area kept by the robots finishing last, in the shrink trials
SHRINK_BAND = 0.05  # robots finishing within this fraction of the makespan count as last
BALANCE_TOLERANCE = 0.02  # stop balancing when (max - min) / max finish time is below this
DISPOSAL_GAIN = 0.002  # a subset replaces the best plan only if it is faster by more than this fraction
DISPOSAL_LOOKAHEAD = 0.05  # the descent goes on while its best subset is within this of the best plan
DISPOSAL_VERIFY = 1  # single-robot removals screened per descent step (best predicted first)
SCORE_CELL_M = 4.0  # raster of the planner's time-to-coverage score (the evaluator's at 2 m: 2x the CPU, no better front)
MIN_SHARE = 1e-3  # a robot whose transit alone outlasts the others' finish keeps only this share

Partition = Callable[[Sequence[int], np.ndarray], tuple[list, str]]


@functools.lru_cache(maxsize=None)
def effective_rate_m2ps(robot: RobotSpec) -> float:
    """Area per second the robot achieves sweeping its own lanes over the reference strip."""
    width_m, length_m = REFERENCE_STRIP_M
    start = (0.5 * width_m, 0.0)
    waypoints = lane_waypoints(box(0.0, 0.0, width_m, length_m), robot.sensing_radius_m, start)
    return width_m * length_m / execute(robot, start, waypoints).duration_s


def makespan_score(active, trajectories) -> float:
    """The plan score for full coverage: the last robot's finish time."""
    return max(t.duration_s for t in trajectories)


def coverage_time_scorer(world: MapSpec, fleet: Sequence[RobotSpec], coverage_target: float | None):
    """``score(active, trajectories) -> s``: the time at which the executed trajectories of the
    ``active`` robots (fleet indices) reach
    ``coverage_target`` of the map's free area, by the evaluator's own first-visit raster
    (:func:`simulation.evaluator.first_visit_times_s`) at ``SCORE_CELL_M``; the makespan when
    the target is None or 1 (full coverage: a raster time would ignore the last sliver)."""
    if coverage_target is None or coverage_target >= 1.0:
        return makespan_score
    free = free_cell_mask(world, SCORE_CELL_M)
    rank = max(0, math.ceil(coverage_target * int(free.sum()) - 1e-9) - 1)
    radii = [r.sensing_radius_m for r in fleet]

    def score(active, trajectories) -> float:
        times = first_visit_times_s(world, trajectories, [radii[j] for j in active], SCORE_CELL_M)[free]
        return float(np.partition(times, rank)[rank])

    return score


@dataclass
class Trial:
    """One candidate plan: the active robots (fleet indices) and, per fleet robot, its region
    (empty when idle), waypoints, executed finish time and transit time (time to its first
    waypoint; 0 when idle), and ``score_s``, the time to the run's coverage target."""

    active: tuple[int, ...]
    regions: list
    waypoints: list[np.ndarray]
    finish_s: np.ndarray
    transit_s: np.ndarray
    score_s: float
    notes: str

    @property
    def makespan_s(self) -> float:
        return float(self.finish_s.max())

    def sweep_rates(self) -> np.ndarray:
        """Area / sweep time (finish minus transit) per active robot (m^2/s), in ``active`` order."""
        idx = list(self.active)
        sweep = np.maximum(self.finish_s[idx] - self.transit_s[idx], 1e-9)
        return np.array([self.regions[j].area for j in idx]) / sweep


def balanced_areas(rates: np.ndarray, transit_s: np.ndarray, total_m2: float) -> np.ndarray:
    """Areas giving equal finish times F = transit + area / rate with the areas summing to
    ``total_m2``: F = (total + sum rate transit) / sum rate. A robot whose transit alone is
    at least F would get no area: it keeps ``MIN_SHARE`` of the total and F is re-solved
    without it (so the others are not balanced against a robot that cannot arrive in time).

    >>> balanced_areas(np.array([1.0, 1.0]), np.array([0.0, 10.0]), 100.0).tolist()
    [55.0, 45.0]
    >>> balanced_areas(np.array([1.0, 1.0]), np.array([0.0, 500.0]), 100.0).round(3).tolist()
    [99.9, 0.1]
    """
    useful = np.ones(len(rates), bool)
    while True:
        floor = MIN_SHARE * total_m2 * np.count_nonzero(~useful)
        finish = (total_m2 - floor + np.sum(rates[useful] * transit_s[useful])) / np.sum(rates[useful])
        late = useful & (transit_s >= finish)  # never the earliest robot: F exceeds the mean transit
        if not late.any():
            break
        useful &= ~late
    return np.where(useful, np.maximum(rates * (finish - transit_s), MIN_SHARE * total_m2), MIN_SHARE * total_m2)


def straight_time_s(robot: RobotSpec, distance_m: float) -> float:
    """Minimum time over a straight line from rest to rest under v_max and a_lon (the executor's
    profile on a straight path), the transit estimate of :func:`_trial`.

    >>> from tests.fleets import robot
    >>> round(straight_time_s(robot("ground", "V1"), 100.0), 6)  # 5 s up, 15 s cruise, 5 s down
    25.0
    """
    v, a = robot.v_max_mps, robot.a_lon_max_mps2
    if distance_m >= v * v / a:
        return distance_m / v + v / a
    return 2.0 * math.sqrt(distance_m / a)


def _trial(fleet, starts, active, weights, partition: Partition, cover, score) -> Trial:
    regions, notes = partition(active, weights)
    all_regions: list = [Polygon() for _ in fleet]
    waypoints = [np.empty((0, 2)) for _ in fleet]
    finish, transit = np.zeros(len(fleet)), np.zeros(len(fleet))
    trajectories = []
    for j, region in zip(active, regions):
        robot = fleet[j]
        all_regions[j] = region
        waypoints[j] = cover(region, robot, starts[j])
        trajectory = execute(robot, starts[j], waypoints[j])
        trajectories.append(trajectory)
        finish[j] = trajectory.duration_s
        if len(waypoints[j]):
            transit[j] = straight_time_s(robot, math.dist(starts[j], waypoints[j][0]))
    return Trial(tuple(active), all_regions, waypoints, finish, transit, score(active, trajectories), notes)


def balance(fleet: Sequence[RobotSpec], starts, active: Sequence[int], partition: Partition, cover,
            score=None, first: Trial | None = None) -> Trial:
    """Partition among ``active`` robots with areas iterated to equal executed finish times
    (:func:`balanced_areas` on each round's measured sweep rates and transits), then
    ``SHRINK_FACTORS`` trials that take area from the robots finishing last; the trial with the
    smallest score (default: makespan) is kept. The first round has areas proportional to the
    robots' effective rates, or is ``first`` (a trial of these robots already run).

    Why the shrink trials: a robot's time is a step function of its area (one lane more when its
    piece grows past a multiple of its swath: +40 % of its time for an aerial_l with 3 lanes), so
    the fixed point can oscillate between a piece with one lane too many and one with one too few.
    """
    score = score or makespan_score
    idx = list(active)
    weights = np.array([effective_rate_m2ps(fleet[j]) for j in active])
    best = None
    for k in range(BALANCE_ROUNDS):
        trial = first if k == 0 and first is not None else _trial(fleet, starts, active, weights, partition, cover, score)
        if best is None or (trial.score_s, trial.makespan_s) < (best.score_s, best.makespan_s):
            best = trial
        finish = trial.finish_s[idx]
        if (finish.max() - finish.min()) <= BALANCE_TOLERANCE * finish.max():
            break
        weights = balanced_areas(trial.sweep_rates(), trial.transit_s[idx], sum(trial.regions[j].area for j in idx))
    if len(idx) > 1:
        areas = np.array([best.regions[j].area for j in idx])
        last = best.finish_s[idx] >= (1.0 - SHRINK_BAND) * best.makespan_s
        if not last.all():
            for factor in SHRINK_FACTORS:
                shrunk = np.where(last, factor * areas, areas)
                others = areas[~last].sum()
                shrunk[~last] *= (areas.sum() - shrunk[last].sum()) / others
                trial = _trial(fleet, starts, active, shrunk, partition, cover, score)
                if (trial.score_s, trial.makespan_s) < (best.score_s, best.makespan_s):
                    best = trial
    return best


def predicted_areas(trial: Trial, keep: Sequence[int]) -> np.ndarray:
    """Balanced areas of the robots ``keep`` (a subset of ``trial.active``, in that order)
    predicted from the trial's measured sweep rates and transits (:func:`balanced_areas`)."""
    rates = dict(zip(trial.active, trial.sweep_rates()))
    return balanced_areas(np.array([rates[j] for j in keep]), trial.transit_s[list(keep)],
                          sum(trial.regions[j].area for j in trial.active))


def predicted_finish_s(trial: Trial, keep: Sequence[int]) -> float:
    """Balanced finish time of the robots ``keep`` predicted before planning them."""
    rates = dict(zip(trial.active, trial.sweep_rates()))
    r = np.array([rates[j] for j in keep])
    return float(np.max(trial.transit_s[list(keep)] + predicted_areas(trial, keep) / r))


def plan_with_free_disposal(planner: str, fleet: Sequence[RobotSpec], starts, partition: Partition,
                            cover, geometry=lambda region: region, *, world: MapSpec | None = None,
                            coverage_target: float | None = None) -> Plan:
    """The balanced plan of the best robot subset found by greedy elimination (module doc, 3),
    scored by the time to ``coverage_target`` on ``world`` (:func:`coverage_time_scorer`)."""
    score = makespan_score if world is None else coverage_time_scorer(world, fleet, coverage_target)
    memo: dict = {}

    def rank(t: Trial):
        return (t.score_s, t.makespan_s)

    current = best_seen = balance(fleet, starts, tuple(range(len(fleet))), partition, cover, score)
    while len(current.active) > 1:
        groups: dict = {}  # (type, variant) -> active members, in fleet order
        for j in current.active:
            groups.setdefault((fleet[j].robot_type, fleet[j].variant), []).append(j)
        # Any single robot (which of a group to idle matters: their starts differ), best predicted
        # first, then each group's last robot (the sub-fleet with one robot fewer) and whole groups.
        singles = sorted(current.active, key=lambda k: predicted_finish_s(
            current, [j for j in current.active if j != k]))[:DISPOSAL_VERIFY]
        removals = [{k} for k in singles] + [{members[-1]} for members in groups.values()]
        removals += [set(members) for members in groups.values() if 1 < len(members) < len(current.active)]
        subsets = [s for s in dict.fromkeys(tuple(k for k in current.active if k not in gone) for gone in removals)
                   if s not in memo]
        if not subsets:
            break
        # Screen: two executed trials per subset, at its predicted balanced areas and at the shares
        # of its effective rates (the first round the sub-fleet would plan alone); balance the best.
        screened = [_trial(fleet, starts, keep, areas, partition, cover, score) for keep in subsets
                    for areas in (predicted_areas(current, keep), np.array([effective_rate_m2ps(fleet[j]) for j in keep]))]
        pick = min(screened, key=rank)
        current = memo[pick.active] = balance(fleet, starts, pick.active, partition, cover, score, first=pick)
        if current.score_s < (1.0 - DISPOSAL_GAIN) * best_seen.score_s:
            best_seen = current
        elif current.score_s > (1.0 + DISPOSAL_LOOKAHEAD) * best_seen.score_s:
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
