"""Figures for the reports: front projections, planner waypoints, an executed trajectory.

Every function writes one PNG and returns its path. Matplotlib runs headless (Agg).

Unchanged figures are not redrawn. A figure whose inputs are expensive to recompute or to draw
(the worked example re-plans and executes its runs, the projections draw hundreds of markers)
carries in a PNG text chunk the digest of what it was drawn from (:func:`inputs_digest`: its
inputs, the report package's source and the matplotlib version); when the file on disk already
carries the digest of the new inputs (:func:`drawn_from`), the figure is left as it is. A warm
``milpdesign run`` then redraws nothing it drew before, and a code change redraws everything.
"""
from __future__ import annotations

import functools
import hashlib
import json
import zlib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from milpdesign.model.front import Front, FrontPoint, point_json  # noqa: E402
from milpdesign.model.objectives import nondominated_mask  # noqa: E402

PLANNER_COLOURS = {"AGD": "tab:blue", "DARP": "tab:orange", "MRTA": "tab:green"}
FRONT_COLOURS = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:brown"]
# Marker by which robot types the fleet contains.
MIX_MARKERS = {("aerial_m",): "o", ("aerial_l",): "^", ("ground",): "s", ("aerial_m", "aerial_l"): "D",
               ("aerial_m", "ground"): "P", ("aerial_l", "ground"): "X", ("aerial_m", "aerial_l", "ground"): "*"}
AXIS_LABELS = {"cost_usd": "total cost (USD)", "energy_wh": "total energy (Wh)", "time_s": "mission time (s)"}
LEGEND_ROW_IN = 0.24  # height of one legend row under the panels
PROJECTIONS = (("cost_usd", "time_s"), ("cost_usd", "energy_wh"), ("time_s", "energy_wh"))


SPARE_MARKERS = ("v", "<", ">", "p", "h", "d", "8", "H")  # mixes with a catalog's other types


def mix_marker(mix: tuple[str, ...]) -> str:
    """The paper's marker for a mix of its types; any other mix (a catalog's own types) a spare
    marker chosen by a checksum of its name, so it keeps its marker across figures and runs."""
    if mix in MIX_MARKERS:
        return MIX_MARKERS[mix]
    return SPARE_MARKERS[zlib.crc32(" + ".join(mix).encode()) % len(SPARE_MARKERS)]


def fleet_mix(point: FrontPoint) -> tuple[str, ...]:
    return tuple(t for t, d in point.types.items() if d.count > 0)


def _staircase(ax, xs: np.ndarray, ys: np.ndarray, colour: str) -> None:
    """The 2-D nondominated subset of the projected points, drawn as a step line."""
    pts = np.column_stack([xs, ys])
    front = pts[nondominated_mask(pts)]
    front = front[np.argsort(front[:, 0])]
    if len(front):
        ax.step(front[:, 0], front[:, 1], where="post", color=colour, alpha=0.45, lw=1.2)


def plot_front_projections(fronts: dict[str, Front], path: Path, *, annotate: dict[str, FrontPoint] | None = None,
                           colour_by_planner: bool = True, projections=PROJECTIONS, title: str = "") -> Path:
    """Pairwise projections of one or more 3-objective fronts.

    With one front and ``colour_by_planner``, colours are planners and markers fleet mixes; with several
    fronts, colours are fronts. ``annotate`` labels chosen points (e.g. cheapest, fastest, knee).
    Not redrawn when ``path`` was drawn from the same inputs (module docstring).
    """
    digest = inputs_digest("front projections", _front_inputs(fronts),
                           {k: point_json(p) for k, p in (annotate or {}).items()}, colour_by_planner,
                           projections, title)
    if drawn_from(path, digest):
        return Path(path)
    single = len(fronts) == 1 and colour_by_planner
    legend_rows = 2 + (1 if single else len(fronts))
    fig, axes = plt.subplots(1, len(projections), squeeze=False,
                             figsize=(5.2 * len(projections), 3.8 + LEGEND_ROW_IN * legend_rows))
    for ax, (xk, yk) in zip(axes[0], projections):
        for i, front in enumerate(fronts.values()):
            colour = FRONT_COLOURS[i % len(FRONT_COLOURS)]
            if not front.points:
                continue
            xs = np.array([getattr(p, xk) for p in front.points])
            ys = np.array([getattr(p, yk) for p in front.points])
            _staircase(ax, xs, ys, "grey" if single else colour)
            for p, x, y in zip(front.points, xs, ys):
                c = PLANNER_COLOURS.get(p.planner, "k") if single else colour
                ax.scatter(x, y, color=c, marker=mix_marker(fleet_mix(p)), s=36,
                           edgecolor="k", linewidth=0.3, alpha=0.85, zorder=3)
        for name, p in (annotate or {}).items():
            ax.annotate(name, (getattr(p, xk), getattr(p, yk)), xytext=(8, 8), textcoords="offset points",
                        fontsize=8, arrowprops={"arrowstyle": "-", "lw": 0.6}, zorder=4)
        ax.set_xlabel(AXIS_LABELS[xk])
        ax.set_ylabel(AXIS_LABELS[yk])
        ax.grid(alpha=0.3)
    if single:
        planners = sorted({p.planner for f in fronts.values() for p in f.points})
        colours = [plt.Line2D([], [], color=PLANNER_COLOURS.get(pl, "k"), marker="o", ls="", label=pl)
                   for pl in planners]
    else:
        colours = [plt.Line2D([], [], color=FRONT_COLOURS[i % len(FRONT_COLOURS)], marker="o", ls="", label=lbl)
                   for i, lbl in enumerate(fronts)]
    mixes = sorted({fleet_mix(p) for f in fronts.values() for p in f.points}, key=lambda m: (len(m), m))
    markers = [plt.Line2D([], [], color="grey", marker=mix_marker(m), ls="", label=" + ".join(m))
               for m in mixes]
    # Legends under the panels: fleet-mix markers at the bottom, colours (planners or fronts) above.
    colour_cols = len(colours) if single else 1
    colour_rows, marker_rows = -(-len(colours) // colour_cols), -(-len(markers) // 4)
    row = LEGEND_ROW_IN / fig.get_figheight()
    fig.legend(handles=markers, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=4, fontsize=8, frameon=False)
    fig.legend(handles=colours, loc="lower center", bbox_to_anchor=(0.5, marker_rows * row), ncol=colour_cols,
               fontsize=8, frameon=False)
    bottom = (marker_rows + colour_rows) * row + 0.02
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, bottom, 1, 0.95 if title else 1))
    return _save(fig, path, digest)


def plot_plans(world, fleet, plans: list, path: Path, title: str = "", digest: str | None = None) -> Path:
    """Waypoints of several planners for one fleet, side by side, regions shaded per robot
    (``digest``: of the inputs the plans came from, see :func:`drawn_from`)."""
    from shapely.geometry import MultiPolygon, Polygon

    fig, axes = plt.subplots(1, len(plans), figsize=(4.0 * len(plans), 6.2), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for ax, plan in zip(axes[0], plans):
        for i, (robot, wps) in enumerate(zip(fleet, plan.waypoints)):
            colour = cmap(i % 10)
            region = plan.regions[i] if i < len(plan.regions) else None
            polys = [] if region is None else (list(region.geoms) if isinstance(region, MultiPolygon)
                                               else [region] if isinstance(region, Polygon) else [])
            for poly in polys:
                xs, ys = poly.exterior.xy
                ax.fill(xs, ys, color=colour, alpha=0.15, lw=0)
            wps = np.asarray(wps)
            if len(wps):
                ax.plot(wps[:, 0], wps[:, 1], "-", color=colour, lw=0.7)
                ax.plot(wps[:, 0], wps[:, 1], ".", color=colour, ms=2.5,
                        label=f"{robot.robot_type} {robot.variant} ({len(wps)} wp)")
        ax.set_xlim(0, world.width_m)
        ax.set_ylim(0, world.height_m)
        ax.set_aspect("equal")
        ax.set_title(plan.planner + (f"\n{plan.notes}" if plan.notes else ""), fontsize=9)
        ax.legend(fontsize=6, loc="upper right")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path, digest)


def plot_trajectory(world, robots, trajectories, coverage_t_s, coverage_fraction, path: Path, title: str = "",
                    coverage_target: float | None = None, digest: str | None = None) -> Path:
    """Trajectories coloured by speed (left) and the fleet's coverage over time (right), with the
    task's coverage threshold as a dashed line when it has one (``digest``: see :func:`drawn_from`)."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 6), gridspec_kw={"width_ratios": [1, 1.2]})
    v_max = max(float(np.max(np.abs(t.v_mps))) for t in trajectories) or 1.0
    for traj in trajectories:
        pts = np.column_stack([traj.x_m, traj.y_m])
        segments = np.stack([pts[:-1], pts[1:]], axis=1)
        lc = LineCollection(segments, cmap="viridis", norm=plt.Normalize(0, v_max), lw=1.0)
        lc.set_array(np.abs(traj.v_mps[:-1]))
        ax.add_collection(lc)
    fig.colorbar(lc, ax=ax, label="speed (m/s)", shrink=0.8)
    ax.set_xlim(0, world.width_m)
    ax.set_ylim(0, world.height_m)
    ax.set_aspect("equal")
    ax.set_title("executed trajectories, coloured by speed", fontsize=9)
    ax2.plot(coverage_t_s, coverage_fraction, color="tab:blue")
    if coverage_target is not None:
        ax2.axhline(coverage_target, color="grey", ls="--", lw=0.8)
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("covered fraction of the map")
    ax2.set_ylim(0, 1.02)
    ax2.grid(alpha=0.3)
    ax2.set_title("coverage over time", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path, digest)


DIGEST_KEY = "milpdesign-inputs"  # the PNG text chunk holding a figure's inputs digest


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """The report package's source and matplotlib's version: what draws the figures."""
    h = hashlib.sha256(matplotlib.__version__.encode())
    for source in sorted(Path(__file__).parent.glob("*.py")):
        h.update(source.read_bytes())
    return h.hexdigest()


def inputs_digest(kind: str, *inputs) -> str:
    """Digest of a figure's kind and inputs (JSON values; anything else by ``str``) and of the
    drawing code."""
    text = json.dumps([kind, *inputs], sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256((_code_digest() + text).encode()).hexdigest()


def drawn_from(path: Path | str, digest: str) -> bool:
    """True when the PNG at ``path`` was drawn from inputs with this digest (reads its header only)."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            return getattr(image, "text", {}).get(DIGEST_KEY) == digest
    except (OSError, UnidentifiedImageError, SyntaxError, ValueError):
        return False


def _front_inputs(fronts: dict[str, Front]) -> list:
    return [[label, [point_json(p) for p in front.points]] for label, front in fronts.items()]


def _save(fig, path: Path, digest: str | None = None) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, metadata={DIGEST_KEY: digest} if digest else None)
    plt.close(fig)
    return path
