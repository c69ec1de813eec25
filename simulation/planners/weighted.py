"""Shared core of the heterogeneity-aware planners (DARP-W, AGD-W): measured coverage rates,
finish-time balancing and free disposal.

A planner built on this module supplies ``make_partition(starts, fleet)``, for a fleet at those starts
the function ``partition(active, weights) -> (regions, notes)``: a region per active robot (any
value with an ``area`` in m^2) with area shares proportional to ``weights``;
``cover(region, robot, start) -> waypoints`` (its lanes, :mod:`.lanes`); and
``geometry(region)``, the shapely geometry reported in the plan (built for the final plan only).
Everything else is common:

1. **Effective rate** (:func:`effective_rate_m2ps`). A robot's coverage rate is measured, not
   assumed: its own lanes (:mod:`.lanes`) over a ``REFERENCE_STRIP_M`` rectangle, flown by the
   real executor (Reeds-Shepp turns, speed profile), give area / duration. Cached per robot
   spec (one executor call). The paper's v_max x r_s ignores turns and acceleration:
   measured on the catalog's robots, the strip rate is 0.58 (aerial_l V1) to 0.71 (ground V1)
   of 2 r_s v_max, so weights by v_max r_s overload the fast aerial_l.
2. **Score** (:func:`coverage_time_scorer`). A plan is judged by what the design table measures:
   the time at which the executed trajectories reach the run's coverage target (the task's
   required coverage, passed as ``coverage_target`` like MRTA's; ``simulation.planners``), by the
   evaluator's own first-visit raster at ``SCORE_CELL_M``; the makespan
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
   mission slower (a slow robot far from its region, a share too small for a lane). An idle
   robot stays at its start; the planner chooses which robots to idle (and, with the default
   starts, where the active ones launch), so that a fleet is not slower than a sub-fleet (fewer robots of some spec)
   planned by the same planner, the design table's comparison. The time to 95 % is a rugged
   function of the fleet (measured, DARP-W on Case Study I: 3 aerial_l V1 + 2 ground V2 + 2
   aerial_m V2 balances to 78.7 s, its neighbours with one robot more or fewer to 88-93 s), so
   a greedy search over subsets planned at the larger fleet's starts missed the sub-fleet's own
   plan (the worst row, 1 aerial_m V1 + 2 aerial_l V2 + 2 ground V2: 161 s vs 132 s without the
   aerial_m, with the same pieces: only the lane order from the other starts differed).

   * With the map's default starts (the design table's) and at most ``LATTICE_NODES`` sub-fleets,
     *every* sub-fleet (the first robots of each spec) is planned as its own run would plan it:
     balanced (3.) at the default starts of a fleet of its size and scored there
     (:func:`_subfleet_balance`). So the search of a fleet contains the search of each of its
     sub-fleets, and its best planned score is never above theirs. These plans are pure
     functions of (planner, map, seed, target, robots) and memoised per process: the fleets of a
     study share them (a study plans each about once per worker). Sub-fleets that cannot be
     finalists even at their ideal rate (:func:`coverage_lower_bound_s`) are skipped: a cold run
     of 3 + 3 + 3 robots on Case Study I plans 37 of its 63.
   * Otherwise (other starts, larger fleets): greedy backward elimination
     (:func:`_greedy_descent`) from the whole fleet: each step screens each spec's last robot, whole
     groups and, at the run's own starts, the ``DISPOSAL_VERIFY`` single robots whose removal is
     predicted best (:func:`predicted_finish_s`; which member is idled matters there) by two
     executed trials (the subset's first balancing round and its predicted balanced areas),
     balances the best and goes on while that is within ``DISPOSAL_LOOKAHEAD`` of its parent's.
   * Finalists: the ``FINALISTS`` best plans and the whole fleet's are flown (:func:`_fly_finalists`)
     and scored at ``FINAL_SCORE_CELL_M``, the design table's raster (the 4 m search raster was up
     to 5 % off the evaluator's time to 95 %). A sub-fleet's plan is flown from the run's own
     starts (each piece by the robot of the same spec with the least transit to it, along its
     waypoints or lanes re-ordered from its own start) and, with the map's default starts, also
     *deployed* as the sub-fleet deploys itself: its robots launched from the default starts of a
     fleet of its size (``Plan.starts_xy``). The best with idle robots replaces the whole fleet's
     plan only if faster by more than ``DISPOSAL_GAIN``.

   Idle robots stay at their depot (no waypoints, no energy; they still count in the fleet's
   cost) and are named in the notes, as is a deployment at a sub-fleet's launch points.

Polygon maps (holes, no-go zones per kind, depots; :mod:`.weighted_polygon`): the partitions divide
each robot's domain (what its kind may cover, reachable from its start) class by class, the
trials are executed on the map (links round what blocks a robot take the executor's detours, so
the scores are the run's), and a fleet that cannot see the coverage target at all is planned
anyway with ``Plan.feasible`` false and the reason first in its notes. With depots the robots
launch from their own depots: a sub-fleet's plan is flown from the run's starts, never relaunched.

Why the launch points may move. Without depots, the default starts are a convention (evenly
spaced along the bottom edge for the whole fleet), not a constraint of the mission: an operator
who fields 6 of 9 robots places those 6 where 6 robots would start. Flown from the larger
fleet's starts instead, the sub-fleet's plan has other transits and no subset reproduces the
smaller fleet's run (cs1-hetero's rows more than 1 % slower than a sub-fleet, launched either
way: docs/performance.md, Heterogeneity). The paper's planners keep the
run's starts. What remains (``benchmarks/bench_hetero.py``): the finalists are the best by the
4 m search score, so a sub-fleet's best plan at the 2 m raster can be missed (within 4 %).
"""
from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.optimize import linear_sum_assignment
from shapely.geometry import Polygon, box

from simulation.evaluator import first_visit_times_s, free_cell_mask
from simulation.executor import execute
from simulation.geometry import boundary_polygon, default_starts_xy
from simulation.model import MapSpec, Plan, RobotSpec
from simulation.planners import LATTICE_NODES
from simulation.planners.lanes import lane_waypoints
from simulation.planners.weighted_polygon import infeasibility

REFERENCE_STRIP_M = (150.0, 400.0)  # width x length: about one robot's piece of a 400 m x 800 m map
BALANCE_ROUNDS = 3
SHRINK_FACTORS = (0.94,)  # area kept by the robots finishing last, in the shrink trials
SHRINK_BAND = 0.05  # robots finishing within this fraction of the makespan count as last
BALANCE_TOLERANCE = 0.02  # stop balancing when (max - min) / max finish time is below this
DISPOSAL_GAIN = 0.002  # a subset replaces the best plan only if it is faster by more than this fraction
DISPOSAL_LOOKAHEAD = 0.05  # the descent goes on while its best subset is within this of the best plan
DISPOSAL_VERIFY = 1  # single-robot removals screened per descent step (best predicted first)
SCORE_CELL_M = 4.0  # raster of the planner's time-to-coverage score during the search
FINAL_SCORE_CELL_M = 2.0  # the finalists' raster: the design table's (the 4 m one was up to 5 % off its times to 95 %)
FINALISTS = 3  # best trials of the search re-flown from the run's own starts and re-scored
SUBFLEET_MEMO_SIZE = 4096  # sub-fleet plans kept per process
LOWER_BOUND_SLACK = 0.1  # coverage_lower_bound_s counts 10 % more covered area than swept
MIN_SHARE = 1e-3  # a robot whose transit alone outlasts the others' finish keeps only this share

Partition = Callable[[Sequence[int], np.ndarray], tuple[list, str]]


@functools.cache
def effective_rate_m2ps(robot: RobotSpec) -> float:
    """Area per second the robot achieves sweeping its own lanes over the reference strip."""
    width_m, length_m = REFERENCE_STRIP_M
    start = (0.5 * width_m, 0.0)
    waypoints = lane_waypoints(box(0.0, 0.0, width_m, length_m), robot.sensing_radius_m, start)
    return width_m * length_m / execute(robot, start, waypoints).duration_s


def makespan_score(active, trajectories) -> float:
    """The plan score for full coverage: the last robot's finish time."""
    return max(t.duration_s for t in trajectories)


def coverage_time_scorer(world: MapSpec, fleet: Sequence[RobotSpec], coverage_target: float | None,
                         cell_m: float = SCORE_CELL_M):
    """``score(active, trajectories) -> s``: the time at which the executed trajectories of the
    ``active`` robots (fleet indices) reach
    ``coverage_target`` of the map's free area, by the evaluator's own first-visit raster
    (:func:`simulation.evaluator.first_visit_times_s`) at ``cell_m``; the makespan when
    the target is None or 1 (full coverage: a raster time would ignore the last sliver)."""
    if coverage_target is None or coverage_target >= 1.0:
        return makespan_score
    free = free_cell_mask(world, cell_m)
    rank = max(0, math.ceil(coverage_target * int(free.sum()) - 1e-9) - 1)
    radii = [r.sensing_radius_m for r in fleet]

    def score(active, trajectories) -> float:
        times = first_visit_times_s(world, trajectories, [radii[j] for j in active], cell_m)[free]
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
    trajectories: list = field(default_factory=list, repr=False)  # of the active robots, in ``active`` order
    starts: tuple | None = None  # every robot's launch point when not the run's own (a sub-fleet deployed)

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

    >>> from tests.support.fleets import robot
    >>> round(straight_time_s(robot("ground", "V1"), 100.0), 6)  # 5 s up, 15 s cruise, 5 s down
    25.0
    """
    v, a = robot.v_max_mps, robot.a_lon_max_mps2
    if distance_m >= v * v / a:
        return distance_m / v + v / a
    return 2.0 * math.sqrt(distance_m / a)


def _fly(fleet, starts, active, regions, waypoints, score, notes="", world: MapSpec | None = None) -> Trial:
    """Execute the ``active`` robots' waypoints (one array per active robot) from their starts, on
    ``world`` (so links around what blocks a robot take the executor's detours, as in the run); score."""
    all_regions: list = [Polygon() for _ in fleet]
    all_waypoints = [np.empty((0, 2)) for _ in fleet]
    finish, transit = np.zeros(len(fleet)), np.zeros(len(fleet))
    trajectories = []
    for j, region, wps in zip(active, regions, waypoints):
        robot = fleet[j]
        all_regions[j], all_waypoints[j] = region, wps
        trajectory = execute(robot, starts[j], wps, world=world)
        trajectories.append(trajectory)
        finish[j] = trajectory.duration_s
        if len(wps):
            transit[j] = straight_time_s(robot, math.dist(starts[j], wps[0]))
    return Trial(tuple(active), all_regions, all_waypoints, finish, transit, score(active, trajectories), notes,
                 trajectories)


def _trial(fleet, starts, active, weights, partition: Partition, cover, score, world=None) -> Trial:
    regions, notes = partition(active, weights)
    waypoints = [cover(region, fleet[j], starts[j]) for j, region in zip(active, regions)]
    return _fly(fleet, starts, active, regions, waypoints, score, notes, world)


def balance(fleet: Sequence[RobotSpec], starts, active: Sequence[int], partition: Partition, cover,
            score=None, first: Trial | None = None, world: MapSpec | None = None) -> Trial:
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
        trial = (first if k == 0 and first is not None
                 else _trial(fleet, starts, active, weights, partition, cover, score, world))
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
                trial = _trial(fleet, starts, active, shrunk, partition, cover, score, world)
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


def plan_with_free_disposal(planner: str, fleet: Sequence[RobotSpec], starts, make_partition, cover,
                            geometry=lambda region: region, *, world: MapSpec | None = None,
                            coverage_target: float | None = None, seed: int = 0) -> Plan:
    """The best plan of a robot subset (module doc, 4), scored by the time to ``coverage_target``
    on ``world`` (:func:`coverage_time_scorer`). ``make_partition(starts, fleet)`` is the planner's
    partition function for ``fleet`` at those starts (one start per robot)."""
    score = makespan_score if world is None else coverage_time_scorer(world, fleet, coverage_target)
    final_score = (makespan_score if world is None
                   else coverage_time_scorer(world, fleet, coverage_target, FINAL_SCORE_CELL_M))
    n = len(fleet)
    groups: dict = {}  # robot spec -> its robots, in fleet order
    for j, robot in enumerate(fleet):
        groups.setdefault(robot, []).append(j)
    # With the map's default starts, a subset is planned at the default starts of a fleet of its
    # size: as the design table's sub-fleet plans itself (module doc, 4).
    as_subfleet = world is not None and np.allclose(np.asarray(starts, float), default_starts_xy(world, n))
    # Launching a sub-fleet from its own default starts is a convention of maps without depots;
    # where the map has depots, every robot launches from its own depot (the run's starts).
    deploy = as_subfleet and not world.starts_xy

    def plan_starts(keep) -> list:
        out = list(starts)
        if as_subfleet and len(keep) < n:
            for j, xy in zip(keep, default_starts_xy(world, len(keep))):
                out[j] = xy
        return out

    def rank(t: Trial):
        return (t.score_s, t.makespan_s)

    if as_subfleet and math.prod(len(m) + 1 for m in groups.values()) <= LATTICE_NODES:
        # Every sub-fleet (its first robots of each spec), planned as its own run would be.
        subsets = [tuple(sorted(j for m, c in zip(groups.values(), counts) for j in m[:c]))
                   for counts in itertools.product(*[range(len(m) + 1) for m in groups.values()])][1:]
        pool = []
        # Most capable first; a sub-fleet that cannot beat the FINALISTS-th best plan so far even at
        # its ideal rate (:func:`coverage_lower_bound_s`) cannot be a finalist: not planned.
        for keep in sorted(subsets, key=lambda k: -sum(_ideal_rate_m2ps(fleet[j]) for j in k)):
            specs = tuple(fleet[j] for j in keep)
            if (len(pool) >= FINALISTS and len(keep) < n and coverage_lower_bound_s(world, specs, coverage_target)
                    > sorted(t.score_s for t in pool)[FINALISTS - 1]):
                continue
            pool.append(_in_fleet(_subfleet_balance((planner, world, seed, coverage_target, specs),
                                                    make_partition, cover), keep, n))
        whole = next(t for t in pool if len(t.active) == n)
    else:
        pool = _greedy_descent(fleet, starts, plan_starts, make_partition, cover, score, as_subfleet, world)
        whole = pool[0]
    whole, others = _fly_finalists(fleet, starts, plan_starts, [*sorted(pool, key=rank)[:FINALISTS], whole],
                                   cover, final_score, deploy=deploy, world=world)
    other = min(others, key=rank) if others else whole
    chosen = other if other.score_s < (1.0 - DISPOSAL_GAIN) * whole.score_s else whole
    idle = [j for j in range(n) if j not in chosen.active]
    notes = [chosen.notes] if chosen.notes else []
    if idle:
        notes.append("idle at depot (free disposal): " + ", ".join(f"robot {j} ({fleet[j].label})" for j in idle))
    if chosen.starts is not None:
        notes.append(f"active robots launched from the default starts of a {len(chosen.active)}-robot fleet")
    regions = [geometry(r) if j in chosen.active else r for j, r in enumerate(chosen.regions)]
    infeasible = "" if world is None or world.is_rectangle else infeasibility(world, fleet, starts, coverage_target)
    if infeasible:
        notes.insert(0, infeasible)
    return Plan(planner=planner, waypoints=chosen.waypoints, regions=regions, notes="; ".join(notes),
                starts_xy=chosen.starts, feasible=not infeasible)


def _ideal_rate_m2ps(robot: RobotSpec) -> float:
    """The most area per second a sensing disk can sweep: its width 2 r_s at v_max."""
    return 2.0 * robot.sensing_radius_m * robot.v_max_mps


def coverage_lower_bound_s(world: MapSpec, fleet: Sequence[RobotSpec], coverage_target: float | None) -> float:
    """A lower bound of any plan's time to ``coverage_target`` (None: 1) of the map's free area:
    by then the disks have swept at most their start disks plus 2 r_s v_max per second each;
    ``LOWER_BOUND_SLACK`` absorbs the raster's cell centres near the swept boundary.

    >>> from tests.support.fleets import robot
    >>> round(coverage_lower_bound_s(MapSpec("m", 100.0, 100.0), [robot("ground", "V1")], 1.0), 3)
    20.878
    """
    target = 1.0 if coverage_target is None else coverage_target
    free_m2 = float(free_cell_mask(world, SCORE_CELL_M).sum()) * SCORE_CELL_M ** 2
    start_m2 = sum(math.pi * r.sensing_radius_m ** 2 for r in fleet)
    return max(0.0, target * free_m2 / (1.0 + LOWER_BOUND_SLACK) - start_m2) / sum(_ideal_rate_m2ps(r) for r in fleet)


_SUBFLEET_PLANS: dict = {}  # (planner, map, seed, target, robot specs) -> balanced Trial, per process


def clear_subfleet_plans() -> None:
    """Empty the per-process memo of sub-fleet plans (a cold start, e.g. for timing one run)."""
    _SUBFLEET_PLANS.clear()


def _subfleet_balance(key, make_partition, cover) -> Trial:
    """:func:`balance` of the fleet ``key[-1]`` (all robots active) at the map's default starts
    for it, scored by the time to the target: a pure function of ``key``, memoised per process
    (without trajectories), since every fleet of a study plans its sub-fleets again."""
    if key not in _SUBFLEET_PLANS:
        _, world, _, target, specs = key
        sub_starts = default_starts_xy(world, len(specs))
        trial = balance(list(specs), sub_starts, tuple(range(len(specs))), make_partition(sub_starts, specs), cover,
                        coverage_time_scorer(world, specs, target), world=world)
        if len(_SUBFLEET_PLANS) >= SUBFLEET_MEMO_SIZE:
            _SUBFLEET_PLANS.clear()
        _SUBFLEET_PLANS[key] = dataclasses.replace(trial, trajectories=[])
    return _SUBFLEET_PLANS[key]


def _in_fleet(sub: Trial, keep: Sequence[int], n: int) -> Trial:
    """A trial of the sub-fleet ``keep`` (its robots numbered 0..k-1) with fleet indices."""
    regions: list = [Polygon() for _ in range(n)]
    waypoints = [np.empty((0, 2)) for _ in range(n)]
    finish, transit = np.zeros(n), np.zeros(n)
    for i, j in enumerate(keep):
        regions[j], waypoints[j] = sub.regions[i], sub.waypoints[i]
        finish[j], transit[j] = sub.finish_s[i], sub.transit_s[i]
    return Trial(tuple(keep[i] for i in sub.active), regions, waypoints, finish, transit, sub.score_s, sub.notes)


def _greedy_descent(fleet, starts, plan_starts, make_partition, cover, score, as_subfleet, world=None) -> list[Trial]:
    """The trials of a greedy backward elimination from the whole fleet (module doc, 4), the
    whole fleet's balanced plan first."""
    n = len(fleet)
    first_rounds: dict = {}  # subset -> its trial at effective-rate shares (its balancing's first round)
    balanced: dict = {}  # subset -> its balanced trial

    def first_round(keep) -> Trial:
        if keep not in first_rounds:
            rates = np.array([effective_rate_m2ps(fleet[j]) for j in keep])
            at = plan_starts(keep)
            first_rounds[keep] = _trial(fleet, at, keep, rates, make_partition(at, fleet), cover, score, world)
        return first_rounds[keep]

    def balanced_plan(keep) -> Trial:
        if keep not in balanced:
            at = plan_starts(keep)
            balanced[keep] = balance(fleet, at, keep, make_partition(at, fleet), cover, score, first=first_round(keep),
                                     world=world)
        return balanced[keep]

    current = balanced_plan(tuple(range(n)))
    pool = [current]
    while len(current.active) > 1:
        groups: dict = {}  # robot spec -> active members, in fleet order
        for j in current.active:
            groups.setdefault(fleet[j], []).append(j)
        # Each group's last robot (the sub-fleet with one robot of that type fewer) and whole groups;
        # at the run's own starts, also the single robot whose removal is predicted best (which
        # member is idled matters there: their starts differ).
        removals = [{members[-1]} for members in groups.values()]
        removals += [set(members) for members in groups.values() if 1 < len(members) < len(current.active)]
        if not as_subfleet:
            removals += [{k} for k in sorted(current.active, key=lambda k: predicted_finish_s(
                current, [j for j in current.active if j != k]))[:DISPOSAL_VERIFY]]
        subsets = list(dict.fromkeys(tuple(k for k in current.active if k not in gone) for gone in removals))
        # Screen: two trials per subset, its balancing's first round and its predicted balanced areas.
        screened = []
        for keep in subsets:
            at = plan_starts(keep)
            screened += [first_round(keep),
                         _trial(fleet, at, keep, predicted_areas(current, keep), make_partition(at, fleet), cover,
                                score, world)]
        pick = min(screened, key=lambda t: (t.score_s, t.makespan_s))
        parent, current = current, balanced_plan(pick.active)
        pool += [*screened, current]
        if min(pick.score_s, current.score_s) > (1.0 + DISPOSAL_LOOKAHEAD) * parent.score_s:
            break
    return pool


def _fly_finalists(fleet, starts, plan_starts, finalists: list[Trial], cover, score,
                   deploy: bool = False, world: MapSpec | None = None) -> tuple[Trial, list[Trial]]:
    """The finalists flown and scored by ``score``: the whole fleet's best (the last finalist's)
    and, best first, the best of each subset with idle robots. A finalist planned at other starts
    (a sub-fleet's) gives its pieces to the robots of the same spec with the least total transit
    to them (linear assignment), which fly either its waypoints or lanes re-ordered from their own
    starts; with ``deploy`` also from the sub-fleet's own launch points (module doc, 4)."""
    flown: dict = {}
    for trial in finalists:
        if trial.active in flown and flown[trial.active][0] is trial:
            continue
        active, planned_at = list(trial.active), plan_starts(trial.active)
        if all(planned_at[j] == starts[j] for j in active):
            options = [_fly(fleet, starts, active, [trial.regions[j] for j in active],
                            [trial.waypoints[j] for j in active], score, trial.notes, world)]
        else:
            members = {}
            for j in active:
                members.setdefault(fleet[j], []).append(j)
            robot_of = {}  # active robot (planned at a sub-fleet start) -> the fleet robot flying its piece
            for spec, slots in members.items():
                pool = [k for k in range(len(fleet)) if fleet[k] == spec]
                cost = np.array([[straight_time_s(spec, math.dist(starts[k], trial.waypoints[j][0]))
                                  if len(trial.waypoints[j]) else 0.0 for k in pool] for j in slots])
                rows, cols = linear_sum_assignment(cost)
                robot_of.update({slots[r]: pool[c] for r, c in zip(rows, cols)})
            flyers = sorted(active, key=robot_of.get)
            regions = [trial.regions[j] for j in flyers]
            real = [robot_of[j] for j in flyers]
            options = [_fly(fleet, starts, real, regions, [trial.waypoints[j] for j in flyers], score, trial.notes,
                            world),
                       _fly(fleet, starts, real, regions,
                            [cover(r, fleet[k], starts[k]) for r, k in zip(regions, real)],
                            score, trial.notes, world)]
            if deploy:  # or deploy the sub-fleet as it would deploy itself: its own launch points
                launched = _fly(fleet, planned_at, active, [trial.regions[j] for j in active],
                                [trial.waypoints[j] for j in active], score, trial.notes, world)
                options.append(dataclasses.replace(launched, starts=tuple(planned_at)))
        flown.setdefault(trial.active, (trial, []))[1].extend(options)
    plans = [p for _, options in flown.values() for p in options]
    whole = finalists[-1].active
    best: dict = {}  # active robots -> their best flown plan
    for p in sorted(plans, key=lambda t: (t.score_s, t.makespan_s)):
        best.setdefault(p.active, p)
    return best.pop(whole), list(best.values())


def share_anchors(world: MapSpec, starts: Sequence[tuple[float, float]]):
    """``anchors(active, shares) -> points``: for a fleet at ``starts`` on ``world``'s boundary polygon,
    one boundary point per active robot (in ``active`` order), placed by
    :func:`share_anchor_params`. The partitioners of DARP-W (region seeds) and AGD-W (piece
    anchors) both grow their regions from these."""
    boundary = boundary_polygon(world).exterior  # the rectangle's box on a plain map
    start_params = np.array([boundary.project(shapely.Point(s)) for s in starts])
    vertex_params = np.array([boundary.project(shapely.Point(v)) for v in boundary.coords[:-1]])

    def anchors(active: Sequence[int], shares: np.ndarray) -> list[tuple[float, float]]:
        params = share_anchor_params(start_params, active, shares, vertex_params, boundary.length)
        return [tuple(boundary.interpolate(p).coords[0]) for p in params]

    return anchors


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
