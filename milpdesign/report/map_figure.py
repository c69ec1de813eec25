"""Figures drawn on a map: every planner's plan for one fleet, and one plan executed.

Every panel shows the map as it is: the boundary, holes in grey, no-go zones hatched (red: blocks
ground robots, blue: blocks aerial robots, purple: both), depots as black stars, axes in metres.
Robots keep one colour per fleet index in every panel (``palette.ROBOT_COLOURS``) and are named in
the legend (``R1 aerial_m V1``); legends sit outside the panels, so they never cover the map.
A georeferenced map (an area given in longitude/latitude: ``MapSpec.origin``) is labelled in
degrees instead: longitude ticks where the meridians cross the bottom edge, latitude ticks where the
parallels cross the left edge, and the graticule drawn faintly (in a UTM projection meridians lean
by the grid convergence, so the ticks are where each line meets the edge). Each function writes
one PNG and returns its path (see ``figures`` for the inputs digest that spares redrawing an
unchanged figure).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from shapely.geometry import Polygon

from simulation.geometry import boundary_polygon

from milpdesign.report.figures import _save, pyplot
from milpdesign.report.palette import ROBOT_COLOURS

ZONE_COLOURS = {("ground",): "tab:red", ("aerial",): "tab:blue", ("aerial", "ground"): "tab:purple"}
PANEL_IN = 4.2  # width of one map panel (inches)
_DEGREE_STEPS = (1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)


def _polygons(geometry) -> list[Polygon]:
    if geometry is None or geometry.is_empty:
        return []
    if geometry.geom_type == "Polygon":
        return [geometry]
    return [g for g in getattr(geometry, "geoms", []) if g.geom_type == "Polygon"]


def robot_colour(index: int) -> str:
    return ROBOT_COLOURS[index % len(ROBOT_COLOURS)]


def robot_label(index: int, robot) -> str:
    return f"R{index + 1} {robot.robot_type} {robot.variant}"


def _degree_label(value: float, step: float, positive: str, negative: str) -> str:
    decimals = max(0, -int(np.floor(np.log10(step) + 1e-9)))
    return f"{abs(value):.{decimals}f}\N{DEGREE SIGN}{positive if value >= 0 else negative}"


def _nice_values(low: float, high: float, max_ticks: int = 6) -> tuple[np.ndarray, float]:
    step = next((s for s in _DEGREE_STEPS if (high - low) / s <= max_ticks), _DEGREE_STEPS[-1])
    return np.arange(np.ceil(low / step) * step, high + 1e-12, step), step


def _crossings(along: np.ndarray, values_deg: np.ndarray, targets: np.ndarray) -> list[tuple[float, float]]:
    """(position, target) where the monotone degree values along one edge reach each target."""
    order = np.argsort(values_deg)
    return [(float(np.interp(t, values_deg[order], along[order])), float(t)) for t in targets
            if values_deg.min() <= t <= values_deg.max()]


def _lonlat_axes(ax, world) -> None:
    """Degree ticks on the bottom and left edges and a faint graticule (see the module docstring)."""
    from milpdesign.model.georef import from_lonlat, to_lonlat
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    xs, ys = np.linspace(x0, x1, 200), np.linspace(y0, y1, 200)
    corners_lon, corners_lat = to_lonlat(world.origin, [x0, x1, x1, x0], [y0, y0, y1, y1])
    lons, lon_step = _nice_values(corners_lon.min(), corners_lon.max())
    lats, lat_step = _nice_values(corners_lat.min(), corners_lat.max())
    lat_span = np.linspace(corners_lat.min(), corners_lat.max(), 50)
    lon_span = np.linspace(corners_lon.min(), corners_lon.max(), 50)
    for lon in lons:
        ax.plot(*from_lonlat(world.origin, np.full_like(lat_span, lon), lat_span), color="0.6", lw=0.4, zorder=0)
    for lat in lats:
        ax.plot(*from_lonlat(world.origin, lon_span, np.full_like(lon_span, lat)), color="0.6", lw=0.4, zorder=0)
    bottom = _crossings(xs, to_lonlat(world.origin, xs, np.full_like(xs, y0))[0], lons)
    left = _crossings(ys, to_lonlat(world.origin, np.full_like(ys, x0), ys)[1], lats)
    ax.set_xticks([p for p, _ in bottom], [_degree_label(v, lon_step, "E", "W") for _, v in bottom], fontsize=7)
    ax.set_yticks([p for p, _ in left], [_degree_label(v, lat_step, "N", "S") for _, v in left], fontsize=7)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel("longitude (WGS84)")
    ax.set_ylabel("latitude (WGS84)")


def draw_area(ax, world) -> None:
    """Boundary, holes, no-go zones and depots of ``world`` on ``ax``, with axis labels in metres
    (in degrees for a georeferenced map)."""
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
        ax.plot(starts[:, 0], starts[:, 1], "*", color="black", ms=11, label="depot", zorder=5)
    ax.set_xlim(-0.02 * world.width_m, 1.02 * world.width_m)
    ax.set_ylim(-0.02 * world.height_m, 1.02 * world.height_m)
    ax.set_aspect("equal")
    if world.origin is None:
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    else:
        _lonlat_axes(ax, world)


def _legend_below(fig, axes, ncol: int = 4) -> None:
    """One legend under the panels with every distinct label of ``axes``."""
    handles = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    if handles:
        fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=ncol, fontsize=7, frameon=False)


def _figure(n_panels: int, world, extra_width_in: float = 0.0, legend_rows: int = 2):
    aspect = world.height_m / world.width_m
    height = min(PANEL_IN * aspect, 7.0) + 0.9 + 0.22 * legend_rows
    fig, axes = pyplot().subplots(1, n_panels, figsize=(PANEL_IN * n_panels + extra_width_in, height), squeeze=False)
    return fig, axes[0], 0.22 * legend_rows / height + 0.03


ROUTE_NOTE = "lines: each robot's plan as flown, from its launch point and around the areas it may not enter"


def plot_plans(world, fleet, plans: list, routes: list, path: Path, title: str = "", digest: str | None = None) -> Path:
    """One panel per planner on the map: each robot's region shaded in its colour, its waypoints
    as dots and its route as a line (``routes``: per plan, each robot's polyline as flown,
    ``decisions.examples.flown_routes``; ``digest``: of the inputs the plans came from, see
    ``figures.drawn_from``)."""
    legend_rows = -(-(len(fleet) + 3) // 4)
    fig, axes, bottom = _figure(len(plans), world, legend_rows=legend_rows)
    for ax, plan, plan_routes in zip(axes, plans, routes):
        for i, (robot, wps, route) in enumerate(zip(fleet, plan.waypoints, plan_routes)):
            colour = robot_colour(i)
            for poly in _polygons(plan.regions[i] if i < len(plan.regions) else None):
                xs, ys = poly.exterior.xy
                ax.fill(xs, ys, color=colour, alpha=0.15, lw=0)
            route = np.asarray(route).reshape(-1, 2)
            ax.plot(route[:, 0], route[:, 1], "-", color=colour, lw=0.7, label=robot_label(i, robot))
            wps = np.asarray(wps).reshape(-1, 2)
            ax.plot(wps[:, 0], wps[:, 1], ".", color=colour, ms=2.5)
        draw_area(ax, world)
        ax.set_title(plan.planner + (f"\n{plan.notes}" if plan.notes else ""), fontsize=9)
    _legend_below(fig, axes)
    fig.suptitle(f"{title}\n{ROUTE_NOTE}" if title else ROUTE_NOTE, fontsize=10)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    return _save(fig, path, digest)


def plot_trajectory(world, robots, trajectories, coverage_t_s, coverage_fraction, path: Path, title: str = "",
                    coverage_target: float | None = None, digest: str | None = None) -> Path:
    """Left: the map and every executed trajectory coloured by speed, each robot's start (circle)
    and end (square) in its colour; right: the fleet's coverage over time, with the task's
    coverage threshold dashed when it has one (``digest``: see ``figures.drawn_from``)."""
    from matplotlib.collections import LineCollection

    plt = pyplot()
    legend_rows = -(-(len(robots) + 3) // 4)
    fig, (ax, ax2), bottom = _figure(2, world, extra_width_in=1.2, legend_rows=legend_rows)
    v_max = max(float(np.max(np.abs(t.v_mps))) for t in trajectories) or 1.0
    lc = None
    for i, (robot, traj) in enumerate(zip(robots, trajectories)):
        pts = np.column_stack([traj.x_m, traj.y_m])
        lc = LineCollection(np.stack([pts[:-1], pts[1:]], axis=1), cmap="viridis", norm=plt.Normalize(0, v_max),
                            lw=1.0)
        lc.set_array(np.abs(traj.v_mps[:-1]))
        ax.add_collection(lc)
        ax.plot(traj.x_m[0], traj.y_m[0], "o", ms=7, mfc=robot_colour(i), mec="black", mew=0.6, zorder=6,
                label=robot_label(i, robot) + " (start o, end \u25a1)")
        ax.plot(traj.x_m[-1], traj.y_m[-1], "s", ms=6, mfc=robot_colour(i), mec="black", mew=0.6, zorder=6)
    if lc is not None:
        fig.colorbar(lc, ax=ax, label="speed (m/s)", shrink=0.8)
    draw_area(ax, world)
    ax.set_title("executed trajectories, coloured by speed", fontsize=9)
    ax2.plot(coverage_t_s, coverage_fraction, color="tab:blue")
    if coverage_target is not None:
        ax2.axhline(coverage_target, color="grey", ls="--", lw=0.8)
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("covered fraction of the map")
    ax2.set_ylim(0, 1.02)
    ax2.grid(alpha=0.3)
    ax2.set_title("coverage over time", fontsize=9)
    ax2.set_box_aspect(min(world.height_m / world.width_m, 1.5))
    _legend_below(fig, [ax])
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    return _save(fig, path, digest)
