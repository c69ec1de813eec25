"""Map figure: the area, its holes, no-go zones and depots, and each planner's regions on it.

One panel per plan: the boundary outline, holes in grey, no-go zones hatched (red: blocks ground
robots, blue: blocks aerial robots, purple: both), depots as black stars, each robot's region
shaded in its colour with its waypoints. Writes one PNG and returns its path.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from shapely.geometry import Polygon  # noqa: E402

from simulation.geometry import boundary_polygon  # noqa: E402

from milpdesign.report.figures import _save  # noqa: E402

ZONE_COLOURS = {("ground",): "tab:red", ("aerial",): "tab:blue", ("aerial", "ground"): "tab:purple"}


def _polygons(geometry) -> list[Polygon]:
    if geometry is None or geometry.is_empty:
        return []
    if geometry.geom_type == "Polygon":
        return [geometry]
    return [g for g in getattr(geometry, "geoms", []) if g.geom_type == "Polygon"]


def _draw_area(ax, world) -> None:
    xs, ys = boundary_polygon(world).exterior.xy
    ax.plot(xs, ys, color="black", lw=1.2)
    for k, hole in enumerate(world.holes_xy):
        xs, ys = Polygon(hole).exterior.xy
        ax.fill(xs, ys, color="0.75", lw=0.8, ec="0.3", label="hole (no coverage)" if k == 0 else None)
    seen = set()
    for zone in world.no_go:
        colour = ZONE_COLOURS.get(zone.blocks, "tab:purple")
        xs, ys = Polygon(zone.polygon_xy).exterior.xy
        label = f"no-go for {' + '.join(zone.blocks)}" if zone.blocks not in seen else None
        seen.add(zone.blocks)
        ax.fill(xs, ys, fill=False, hatch="///", ec=colour, lw=1.0, label=label)
    if world.starts_xy:
        starts = np.asarray(world.starts_xy)
        ax.plot(starts[:, 0], starts[:, 1], "*", color="black", ms=11, label="depot")


def plot_map(world, fleet, plans: list, path: Path, title: str = "") -> Path:
    """The map with each plan's regions and waypoints (one panel per plan; a bare map if none)."""
    panels = plans or [None]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 5.0 * world.height_m / world.width_m + 1.0),
                             squeeze=False)
    cmap = plt.get_cmap("tab10")
    for ax, plan in zip(axes[0], panels):
        if plan is not None:
            for i, (robot, wps) in enumerate(zip(fleet, plan.waypoints)):
                colour = cmap(i % 10)
                for poly in _polygons(plan.regions[i] if i < len(plan.regions) else None):
                    xs, ys = poly.exterior.xy
                    ax.fill(xs, ys, color=colour, alpha=0.18, lw=0)
                wps = np.asarray(wps).reshape(-1, 2)
                if len(wps):
                    ax.plot(wps[:, 0], wps[:, 1], "-", color=colour, lw=0.6,
                            label=f"{robot.robot_type} {robot.variant}")
        _draw_area(ax, world)
        ax.set_xlim(-0.02 * world.width_m, 1.02 * world.width_m)
        ax.set_ylim(-0.02 * world.height_m, 1.02 * world.height_m)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(world.name if plan is None else plan.planner + (f"\n{plan.notes}" if plan.notes else ""),
                     fontsize=9)
        ax.legend(fontsize=6, loc="upper right")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_study_map(study, catalog, out: Path, fleet) -> Path:
    """The study's first task map with every planner's plan for ``fleet``."""
    from simulation.run import plan_run

    from milpdesign.report.examples import _specs
    fleet, specs = _specs(study, catalog, fleet, study.planners)
    world = specs[0].world
    return plot_map(world, list(specs[0].robots), [plan_run(spec) for spec in specs], out,
                    title=f"{fleet.label} on {world.name}")
