"""Figure: a detection map with its hidden targets, one fleet's trajectories and when each target
is detected (Case Study IV, map M2).

The simulation it draws is a value of :func:`milpdesign.decisions.examples.simulate_detections`;
no front depends on it. The figure carries the digest of the stored run it flies again
(``figures.drawn_from``), so :func:`detections_current` tells the caller whether the simulation is
needed at all.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from milpdesign.decisions.examples import SimulatedDetections, StoredDetections
from milpdesign.model.fleet import Fleet
from milpdesign.model.text import slug
from milpdesign.report.figures import _save, drawn_from, inputs_digest, pyplot
from milpdesign.report.map_figure import draw_area, robot_colour, robot_label


def detections_png(out_dir: Path | str, detections: StoredDetections) -> Path:
    """Where a report in ``out_dir`` keeps the figure of these detections."""
    return Path(out_dir) / f"detections_{slug(detections.map_name)}.png"


def _digest(detections: StoredDetections, planner: str, fleet: Fleet) -> str:
    return inputs_digest("detections", detections.spec.key, planner, fleet.label, detections.delta)


def detections_current(detections: StoredDetections, planner: str, fleet: Fleet, out_dir: Path | str) -> bool:
    """True when the figure in ``out_dir`` was drawn from this run (no simulation needed)."""
    return drawn_from(detections_png(out_dir, detections), _digest(detections, planner, fleet))


def plot_detections(detections: StoredDetections, simulated: SimulatedDetections | None, planner: str,
                    fleet: Fleet, out_dir: Path | str) -> Path:
    """The figure of ``detections`` in ``out_dir`` (:func:`detections_png`), drawn from
    ``simulated`` (its run flown again) unless the file there was drawn from the same run;
    ``simulated`` may be None only then."""
    out, digest = detections_png(out_dir, detections), _digest(detections, planner, fleet)
    if drawn_from(out, digest):
        return out
    if simulated is None:
        raise ValueError(f"{out}: the simulated detections are needed to draw it")
    return plot_simulated_detections(simulated, planner, fleet, detections.delta, out, digest=digest)


def plot_simulated_detections(simulated: SimulatedDetections, planner: str, fleet: Fleet, delta: float,
                              out: Path | str, *, digest: str | None = None) -> Path:
    """Left: the map, the fleet's trajectories and its targets labelled with their detection times
    (the robot nearest each target at that moment marked); right: P_hit(t) per target against delta.
    From :func:`milpdesign.decisions.examples.simulate_detections`. Writes ``out`` (PNG, carrying
    ``digest`` when given) and returns its path."""
    world, robots, trajectories = simulated.world, simulated.robots, simulated.trajectories
    t_grid, p_hit, detections = simulated.t_grid, simulated.p_hit, simulated.detections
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
    return _save(fig, out, digest)
