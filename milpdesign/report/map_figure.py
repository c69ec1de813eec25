"""Map figure: the area, its holes, no-go zones and depots, and each planner's regions on it.

One panel per plan: the boundary outline, holes in grey, no-go zones hatched (red: blocks ground
robots, blue: blocks aerial robots, purple: both), depots as black stars, each robot's region
shaded in its colour with its waypoints. A georeferenced map (an area given in longitude/latitude:
``MapSpec.origin``) is labelled in degrees: longitude ticks where the meridians cross the bottom
edge, latitude ticks where the parallels cross the left edge, and the graticule drawn faintly (in
a UTM projection meridians lean by the grid convergence, so the ticks are where each line meets
the edge). Writes one PNG and returns its path.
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
_DEGREE_STEPS = (1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)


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
    ax.set_xlabel(f"longitude (WGS84; map in {world.origin.crs}, grey: graticule)")
    ax.set_ylabel("latitude")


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
        if world.origin is None:
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
        else:
            _lonlat_axes(ax, world)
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
