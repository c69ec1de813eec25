"""The runs of a study, built once per job: :class:`StudyRuns`.

A study's design tables, its simulation, its sampled missions and its figures all read the same
runs: one per fleet (``Study.fleets``: the main design space and every comparison) x planner x
map used by any task. Robots are in fleet order (types in ``milpdesign.model.fleet.type_order``,
as ``Fleet.robots``), starts by ``simulation.model.default_starts_xy``, cell / time step / path
step / seed from the study's ``[simulation]`` table; a planner that stops at a coverage target
(MRTA) gets the largest coverage the study's tasks require on that map plus a margin
(``simulation.planners.coverage_target``). With ``[uncertainty] scenarios = N`` every nominal run
has N sampled missions (:func:`simulation.scenarios.sample_scenario` on the run's robots and
nominal starts).

A job (``milpdesign run``, a solve, a query) builds one :class:`StudyRuns` and passes it to every
stage below it; nothing caches runs behind the caller's back.

>>> from milpdesign.model.catalog import load_catalog
>>> from milpdesign.model.study import load_study
>>> runs = StudyRuns.build(load_study("cs1"), load_catalog())
>>> len(runs.nominal), len(runs.specs())          # 342 fleets x 3 planners x 1 map, no missions
(1026, 1026)
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from simulation.planners import coverage_target
from simulation.run import RunSpec
from simulation.scenarios import sample_scenario

from milpdesign.model.catalog import Catalog
from milpdesign.model.errors import InputError
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import Study

Run = tuple[Fleet, str, str, RunSpec]  # (fleet, planner, map name, spec)


def required_coverage(study: Study) -> dict[str, float]:
    """Map -> the largest coverage any task of the study requires there (a targeted planner's stop)."""
    required: dict[str, float] = {}
    for t in study.tasks:
        for r in t.requirements:
            if r.coverage is not None:
                required[r.map] = max(required.get(r.map, 0.0), r.coverage)
    return required


def run_spec(study: Study, planner: str, robots, map_name: str, required: dict[str, float]) -> RunSpec:
    """The spec of one run of the study: its map, settings and the planner's coverage target."""
    sim = study.simulation
    return RunSpec.build(study.maps[map_name], planner, list(robots), cell_m=sim.cell_m, dt_s=sim.dt_s,
                         ds_m=sim.ds_m, seed=sim.seed,
                         coverage_target=coverage_target(planner, required.get(map_name)))


def scenario_spec(study: Study, spec: RunSpec, index: int) -> RunSpec:
    """Mission ``index`` of the nominal run ``spec``: its map (targets resampled when asked), the
    starts the planner gets, and the execution perturbations."""
    draw = sample_scenario(study.uncertainty, index, spec.world, [r.kind for r in spec.robots], spec.starts_xy)
    return replace(spec, world=draw.world, starts_xy=draw.starts_xy, scenario=draw.scenario)


def study_run_spec(study: Study, catalog: Catalog, planner: str, fleet: Fleet, map_name: str | None = None) -> RunSpec:
    """The spec of the study's run of ``planner`` x ``fleet`` on ``map_name`` (default: the first
    task map), for any fleet of the catalog: the very run its design tables read (same key) when
    the fleet is the study's. InputError for a planner or map the study does not have."""
    if planner not in study.planners:
        raise InputError(study.path, f"planner {planner!r} is not among the study's planners "
                         f"({', '.join(study.planners)})", field="--planner")
    map_name = map_name or study.task_maps()[0]
    if map_name not in study.maps:
        raise InputError(study.path, f"unknown map {map_name!r}; maps: {', '.join(study.maps)}", field="--map")
    robots = [catalog.robot_spec(t, v) for t, v in fleet.robots()]
    return run_spec(study, planner, robots, map_name, required_coverage(study))


@dataclass(frozen=True)
class StudyRuns:
    """Every run a study needs, as one value.

    ``nominal``: (fleet, planner, map, spec) in planner, fleet, map order over the maps of the
    study's tasks; ``missions[i]``: sampled mission i of each nominal run, aligned with
    ``nominal`` (empty without ``[uncertainty] scenarios``); ``legs``: the nominal runs on the
    maps of tasks with ``launch_and_return``, flown with the study's launch and return legs
    (``Study.launch``; empty without such a task). O(fleets x planners x maps x (1 + missions))
    to build.
    """

    study: Study
    catalog: Catalog
    nominal: tuple[Run, ...]
    missions: tuple[tuple[Run, ...], ...]
    legs: tuple[Run, ...] = ()

    @classmethod
    def build(cls, study: Study, catalog: Catalog) -> StudyRuns:
        required = required_coverage(study)
        robot_specs: dict = {}
        fleets = study.fleets(catalog)
        maps = study.task_maps()
        nominal = []
        for planner in study.planners:
            for fleet in fleets:
                robots = []
                for t, v in fleet.robots():
                    if (t, v) not in robot_specs:
                        robot_specs[(t, v)] = catalog.robot_spec(t, v)
                    robots.append(robot_specs[(t, v)])
                for map_name in maps:
                    nominal.append((fleet, planner, map_name, run_spec(study, planner, robots, map_name, required)))
        missions = tuple(tuple((f, p, m, scenario_spec(study, s, i)) for f, p, m, s in nominal)
                         for i in range(study.uncertainty.scenarios))
        leg_maps = {r.map for t in study.tasks if t.launch_and_return for r in t.requirements}
        legs = tuple((f, p, m, replace(s, legs=study.launch)) for f, p, m, s in nominal if m in leg_maps)
        return cls(study, catalog, tuple(nominal), missions, legs)

    def on_maps(self, maps=None) -> list[Run]:
        """The nominal runs on ``maps`` (default: every task map), in ``nominal`` order."""
        return list(self.nominal) if maps is None else [r for r in self.nominal if r[2] in set(maps)]

    def missions_on_maps(self, maps=None) -> list[list[Run]]:
        """Per sampled mission, its runs on ``maps`` (default: every task map)."""
        keep = None if maps is None else set(maps)
        return [[r for r in mission if keep is None or r[2] in keep] for mission in self.missions]

    def legs_on_maps(self, maps) -> list[Run]:
        """The runs with launch and return legs on ``maps``, in ``nominal`` order."""
        return [r for r in self.legs if r[2] in set(maps)]

    def specs(self) -> list[RunSpec]:
        """Every run to simulate: each nominal run followed by its missions and its run with legs
        (the order a worker plans once per plan: they fly the nominal run's plan)."""
        legs = {(f, p, m): s for f, p, m, s in self.legs}
        out = []
        for i, (f, p, m, spec) in enumerate(self.nominal):
            out.append(spec)
            out.extend(mission[i][3] for mission in self.missions)
            if (f, p, m) in legs:
                out.append(legs[(f, p, m)])
        return out


# For scripts, tests and benchmarks that need one list once; a job builds one StudyRuns and passes it.

def study_runs(study: Study, catalog: Catalog, maps=None) -> list[Run]:
    """``StudyRuns.build(study, catalog).on_maps(maps)``."""
    return StudyRuns.build(study, catalog).on_maps(maps)


def study_specs(study: Study, catalog: Catalog) -> list[RunSpec]:
    """``StudyRuns.build(study, catalog).specs()``."""
    return StudyRuns.build(study, catalog).specs()


def scenario_runs(study: Study, catalog: Catalog, maps=None) -> list[list[Run]]:
    """``StudyRuns.build(study, catalog).missions_on_maps(maps)``."""
    return StudyRuns.build(study, catalog).missions_on_maps(maps)
