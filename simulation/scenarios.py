"""Mission scenarios: what a real mission adds to the planned one, sampled as plain values.

A deterministic run (:class:`simulation.run.RunSpec` without a scenario) is one mission under
nominal conditions: evenly spaced (or depot) starts, catalog speeds and power draw, no failure,
the study's target placement. A mission under uncertainty differs in ways an operator knows when
planning and ways nobody knows until the robots fly:

- known to the planner: the starts (each displaced uniformly within ``start_jitter_m`` of its
  nominal place, clipped to the map; on a polygon map moved to the nearest point every kind may
  enter). A jittered start therefore changes the plan.
- unknown to the planner, so they perturb execution only (the plan of the nominal starts is
  flown as planned): a per-robot speed factor (wind, terrain) scaling the robot's top speed, a
  per-robot power factor scaling its energy draw at the same speed, and a dropout time
  (exponential with the kind's rate per hour) at which the robot stops and stops covering; and,
  on maps with targets, new target placements (the planner never reads them).
- what the fleet does about a dropout: with ``replan`` false (the default) nothing, the others fly
  on as planned; with ``replan`` true the survivors re-plan the uncovered remainder at each
  failure (:mod:`simulation.replanning`).

:class:`UncertaintyModel` holds the study's ``[uncertainty]`` values; :func:`sample_scenario`
draws scenario ``index`` for one fleet on one map as a :class:`ScenarioDraw` (the map with its
targets, the starts, and the execution-only :class:`Scenario` that enters the run key). Draws use
common random numbers: robot slot ``j`` of scenario ``i`` reads the stream ``(seed, i, j)``, so
every fleet and planner meets the same wind and the same failure times slot by slot, and the
targets of scenario ``i`` on a map are the same for every fleet. Scenarios are pure functions of
their inputs (same values on every machine and process).

Example
-------
>>> from simulation.model import MapSpec
>>> model = UncertaintyModel(scenarios=4, seed=1, speed_factor={"aerial": (0.75, 1.0)},
...                          dropout_per_hour={"aerial": 0.2})
>>> world = MapSpec("M", 400.0, 800.0)
>>> draw = sample_scenario(model, 0, world, ("aerial",), [(200.0, 0.0)])
>>> 0.75 <= draw.scenario.speed_factors[0] <= 1.0, draw.scenario.power_factors
(True, (1.0,))
>>> draw == sample_scenario(model, 0, world, ("aerial",), [(200.0, 0.0)])
True
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely

from simulation.geometry import common_area, free_area, nearest_points_in
from simulation.model import ROBOT_KINDS, MapSpec

_TARGET_STREAM = 2**31 - 1  # the slot number of the target-placement stream (robot slots count from 0)
_TARGET_TRIES = 10_000  # rejection draws per target on a polygon map before giving up


@dataclass(frozen=True)
class UncertaintyModel:
    """The study's ``[uncertainty]`` table as a value (ranges per robot kind; a kind not named is
    nominal: factor 1, no dropout). ``scenarios = 0`` is today's deterministic run only."""

    scenarios: int = 0
    seed: int = 0
    start_jitter_m: float = 0.0
    speed_factor: dict = field(default_factory=dict)  # kind -> (low, high), uniform per robot
    power_factor: dict = field(default_factory=dict)  # kind -> (low, high), uniform per robot
    dropout_per_hour: dict = field(default_factory=dict)  # kind -> rate of an exponential failure time
    resample_targets: bool = False
    replan: bool = False  # survivors re-plan the uncovered remainder after a dropout

    def __hash__(self):  # dict fields: hash the frozen content
        return hash((self.scenarios, self.seed, self.start_jitter_m, *(tuple(sorted(d.items())) for d in (
            self.speed_factor, self.power_factor, self.dropout_per_hour)), self.resample_targets, self.replan))


@dataclass(frozen=True)
class Scenario:
    """The execution-only part of one sampled mission, per robot in fleet order (the part of a
    scenario the run key must name besides the starts and targets it already holds). ``index``
    is the sampled mission's number, or :data:`COMMANDED` for a failure set by hand
    (:func:`commanded_failure`). ``replan``: the survivors re-plan after each dropout."""

    index: int
    speed_factors: tuple[float, ...]  # top-speed multipliers
    power_factors: tuple[float, ...]  # energy-draw multipliers at the same speed
    dropout_s: tuple[float, ...]  # time the robot stops for good (inf: never)
    replan: bool = False

    def canonical(self) -> dict:
        """JSON-ready content for the run key (an infinite dropout time as null); ``replan``
        only when true, as :data:`REPLAN_VERSION`, so the keys of missions without replanning
        stay as they were and a changed replanning is simulated anew."""
        out = {"index": int(self.index), "speed_factors": [float(v) for v in self.speed_factors],
               "power_factors": [float(v) for v in self.power_factors],
               "dropout_s": [None if math.isinf(v) else float(v) for v in self.dropout_s]}
        if self.replan:
            out["replan"] = REPLAN_VERSION
        return out


COMMANDED = -1  # the index of a commanded failure (not a sampled mission)
# Version of simulation.planners.replan, the key of every replanned mission: bump it when a change
# alters how survivors re-plan, so stores re-simulate those missions (others keep their keys).
REPLAN_VERSION = 1


def commanded_failure(n_robots: int, failed: Sequence[int], time_s: float, *, replan: bool = True) -> Scenario:
    """The robots at fleet positions ``failed`` stop at ``time_s`` (s, >= 0); no other
    perturbation (nominal speeds and draw). The scenario of a fault-tolerance check.

    >>> commanded_failure(3, [1], 60.0).dropout_s
    (inf, 60.0, inf)
    """
    if not (time_s >= 0.0 and math.isfinite(time_s)):
        raise ValueError(f"failure time must be finite and >= 0, got {time_s!r}")
    if not all(0 <= j < n_robots for j in failed):
        raise ValueError(f"failed robots {list(failed)} outside 0..{n_robots - 1}")
    dropouts = tuple(float(time_s) if j in set(failed) else math.inf for j in range(n_robots))
    return Scenario(COMMANDED, (1.0,) * n_robots, (1.0,) * n_robots, dropouts, replan)


@dataclass(frozen=True)
class ScenarioDraw:
    """Scenario ``index`` of one run: the map (targets resampled or not), the starts the planner
    gets, and the execution perturbations."""

    world: MapSpec
    starts_xy: tuple[tuple[float, float], ...]
    scenario: Scenario


def _uniform(ranges: dict, kind: str, u: float) -> float:
    low, high = ranges.get(kind, (1.0, 1.0))
    return float(low + (high - low) * u)


def _jittered(world: MapSpec, xy, radius_m: float, rng: np.random.Generator) -> tuple[float, float]:
    """``xy`` moved uniformly within a disk of ``radius_m`` and clipped to the map box."""
    r, angle = radius_m * math.sqrt(rng.random()), 2.0 * math.pi * rng.random()
    x = min(max(xy[0] + r * math.cos(angle), 0.0), world.width_m)
    y = min(max(xy[1] + r * math.sin(angle), 0.0), world.height_m)
    return float(x), float(y)


def sample_targets(world: MapSpec, seed: int, index: int) -> tuple[tuple[float, float], ...]:
    """As many targets as ``world`` has, uniform over its free area (boundary minus holes), from
    the scenario's target stream. A rectangle draws directly, a polygon by rejection."""
    n = len(world.targets_xy)
    rng = np.random.default_rng([seed, index, _TARGET_STREAM])
    if world.is_rectangle:
        return tuple((float(x), float(y)) for x, y in rng.uniform((0, 0), (world.width_m, world.height_m), (n, 2)))
    area = free_area(world)
    shapely.prepare(area)
    out = []
    for _ in range(n * _TARGET_TRIES):
        if len(out) == n:
            break
        x, y = rng.uniform((0, 0), (world.width_m, world.height_m))
        if area.intersects(shapely.Point(x, y)):
            out.append((float(x), float(y)))
    if len(out) < n:
        raise ValueError(f"map {world.name!r}: could not place {n} targets in its free area")
    return tuple(out)


def sample_scenario(model: UncertaintyModel, index: int, world: MapSpec, kinds: Sequence[str],
                    starts_xy: Sequence[tuple[float, float]]) -> ScenarioDraw:
    """Scenario ``index`` (0-based) for a fleet whose robots have ``kinds`` (fleet order) starting
    at ``starts_xy`` (nominal) on ``world``. O(robots) (plus the targets)."""
    if not 0 <= index < model.scenarios:
        raise ValueError(f"scenario index {index} outside 0..{model.scenarios - 1}")
    if len(kinds) != len(starts_xy):
        raise ValueError(f"{len(kinds)} robots but {len(starts_xy)} starts")
    speeds, powers, dropouts, starts = [], [], [], []
    for slot, (kind, xy) in enumerate(zip(kinds, starts_xy)):
        if kind not in ROBOT_KINDS:
            raise ValueError(f"unknown robot kind {kind!r}")
        rng = np.random.default_rng([model.seed, index, slot])
        u_speed, u_power, u_drop = rng.random(3)  # drawn in a fixed order: one stream, one meaning per draw
        speeds.append(_uniform(model.speed_factor, kind, u_speed))
        powers.append(_uniform(model.power_factor, kind, u_power))
        rate_per_s = model.dropout_per_hour.get(kind, 0.0) / 3600.0
        dropouts.append(-math.log1p(-u_drop) / rate_per_s if rate_per_s > 0 else math.inf)
        starts.append(_jittered(world, xy, model.start_jitter_m, rng) if model.start_jitter_m > 0
                      else (float(xy[0]), float(xy[1])))
    if model.start_jitter_m > 0 and not world.is_rectangle:
        starts = nearest_points_in(common_area(world), starts)
    if model.resample_targets and world.targets_xy:
        world = MapSpec(world.name, world.width_m, world.height_m, sample_targets(world, model.seed, index),
                        world.boundary_xy, world.holes_xy, world.no_go, world.starts_xy)
    scenario = Scenario(index, tuple(speeds), tuple(powers), tuple(dropouts), model.replan)
    return ScenarioDraw(world, tuple(starts), scenario)
