"""Figure: a detection map with its hidden targets, one fleet's trajectories and when each target
is detected (Case Study IV, map M2).

Like the other worked examples (``examples.py``) it re-runs one cheap simulation (plan, execute,
exposure) for the picture; no front depends on it. A target counts as detected when the fleet's
cumulative exposure reaches ``-ln(1 - delta)``, i.e. ``P_hit >= delta``, located exactly as the
design table does (``Evaluation.time_to_detect_s`` on that target alone).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simulation.evaluator import Evaluation, exposure_curves
from simulation.run import execute_plan, plan_run

from milpdesign.model.catalog import Catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import Study
from milpdesign.report.figures import _save, pyplot
from milpdesign.report.map_figure import draw_area, robot_colour, robot_label
from milpdesign.tables.design_table import study_run_spec


@dataclass(frozen=True)
class Detection:
    """When and by whom one target is detected (``time_s`` inf: never)."""

    target_xy: tuple[float, float]
    time_s: float
    robot: int | None  # index of the robot nearest the target at that moment (None: never detected)


def detection_map(study: Study, map_name: str | None = None) -> tuple[str, float]:
    """(map, delta): the first map with targets (or ``map_name``) and the delta a task asks on it
    (0.95 when no task asks for detection there)."""
    if map_name is None:
        map_name = next((m.name for m in study.maps.values() if m.targets_xy), None)
        if map_name is None:
            raise ValueError(f"study {study.name} has no map with targets")
    deltas = [r.detect_delta for t in study.tasks for r in t.requirements
              if r.map == map_name and r.detect_delta is not None]
    return map_name, deltas[0] if deltas else 0.95


def simulate_detections(study: Study, catalog: Catalog, planner: str, fleet: Fleet, map_name: str, delta: float):
    """Plan and execute ``fleet`` on the map; return (world, robots, trajectories, t grid, P_hit per
    target over the grid, detections)."""
    spec = study_run_spec(study, catalog, planner, fleet, map_name)
    world, robots, sim = spec.world, list(spec.robots), study.simulation
    trajectories = execute_plan(spec, plan_run(spec))
    horizon_s = max(t.duration_s for t in trajectories)
    t_grid = np.arange(math.ceil(horizon_s / sim.dt_s) + 1) * sim.dt_s
    exposure = exposure_curves(world.targets_xy, robots, trajectories, t_grid)
    detections = []
    for i, xy in enumerate(world.targets_xy):
        alone = Evaluation(np.zeros(1), np.zeros(1), 0.0, t_grid, exposure[i:i + 1])
        time_s = alone.time_to_detect_s(1, delta)
        robot = None
        if math.isfinite(time_s):
            where = [(np.interp(time_s, tr.t_s, tr.x_m), np.interp(time_s, tr.t_s, tr.y_m)) for tr in trajectories]
            robot = int(np.argmin([math.dist(w, xy) for w in where]))
        detections.append(Detection(tuple(xy), time_s, robot))
    return world, robots, trajectories, t_grid, 1.0 - np.exp(-exposure), detections


def plot_detections(study: Study, catalog: Catalog, out: Path | str, *, planner: str = "DARP",
                    fleet: Fleet | None = None, map_name: str | None = None) -> Path:
    """Left: the map, the fleet's trajectories and its targets labelled with their detection times
    (the robot nearest each target at that moment marked); right: P_hit(t) per target against delta.
    Writes ``out`` (PNG) and returns its path."""
    from milpdesign.report.analysis import example_fleet

    fleet = fleet or example_fleet(study, catalog)
    map_name, delta = detection_map(study, map_name)
    simulated = simulate_detections(study, catalog, planner, fleet, map_name, delta)
    return plot_simulated_detections(simulated, planner, fleet, delta, out)


def plot_simulated_detections(simulated: tuple, planner: str, fleet: Fleet, delta: float, out: Path | str) -> Path:
    """:func:`plot_detections` from the value of :func:`simulate_detections` (what the report uses, so
    its sentence and the figure read one simulation)."""
    world, robots, trajectories, t_grid, p_hit, detections = simulated
    fig, (ax, ax2) = pyplot().subplots(1, 2, figsize=(11, 5.6), gridspec_kw={"width_ratios": [1, 1.15]})
    for i, (robot, traj) in enumerate(zip(robots, trajectories)):
        ax.plot(traj.x_m, traj.y_m, color=robot_colour(i), lw=0.8, alpha=0.8, label=robot_label(i, robot))
        ax.plot(traj.x_m[0], traj.y_m[0], "o", color=robot_colour(i), ms=5)
    for j, d in enumerate(detections):
        found = math.isfinite(d.time_s)
        ax.plot(*d.target_xy, marker="*", ms=15, color="gold" if found else "lightgrey", mec="k", mew=0.8, zorder=5)
        left = d.target_xy[0] > 0.75 * world.width_m  # keep labels of targets near the right edge inside
        ax.annotate(f"T{j + 1}: {d.time_s:,.0f} s" if found else f"T{j + 1}: not detected", d.target_xy,
                    xytext=(-7 if left else 7, 7), textcoords="offset points", fontsize=8, zorder=6,
                    ha="right" if left else "left",
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.6", "alpha": 0.9})
        if found:
            tr = trajectories[d.robot]
            x, y = np.interp(d.time_s, tr.t_s, tr.x_m), np.interp(d.time_s, tr.t_s, tr.y_m)
            ax.plot([x, d.target_xy[0]], [y, d.target_xy[1]], ":", color=robot_colour(d.robot), lw=1.2, zorder=4)
            ax.plot(x, y, "o", mfc="white", mec=robot_colour(d.robot), ms=6, mew=1.5, zorder=5)
    draw_area(ax, world)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, frameon=False)
    ax.set_title(f"{world.name}: trajectories, targets (stars) and the detecting robot's position (circle)",
                 fontsize=9)
    for j, d in enumerate(detections):
        ax2.plot(t_grid, p_hit[j], lw=1.3, label=f"T{j + 1}")
        if math.isfinite(d.time_s):
            ax2.plot(d.time_s, delta, "o", color="k", ms=4, zorder=4)
    ax2.axhline(delta, color="grey", ls="--", lw=0.8)
    ax2.text(t_grid[-1], delta, f" delta {delta:g}", va="bottom", ha="right", fontsize=8, color="grey")
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("P(hit) = 1 - exp(-cumulative exposure)")
    ax2.set_ylim(0, 1.02)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower right")
    n_found = sum(math.isfinite(d.time_s) for d in detections)
    ax2.set_title(f"detection confidence per target ({n_found} of {len(detections)} detected)", fontsize=9)
    fig.suptitle(f"{planner} plan for {fleet.label} on {world.name} "
                 f"({world.width_m:g} m x {world.height_m:g} m), executed", fontsize=10)
    fig.tight_layout()
    return _save(fig, out)
