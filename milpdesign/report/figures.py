"""Front figures for the reports (pairwise projections), and what every figure shares: saving,
and the inputs digest that spares redrawing an unchanged figure (maps: ``map_figure``).

Every function writes one PNG and returns its path. Matplotlib runs headless (Agg) and is imported
only when a figure is drawn (:func:`pyplot`), so a report whose figures are all unchanged never
loads it.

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
import struct
import zlib
from importlib.metadata import version
from pathlib import Path

import numpy as np

from milpdesign.model.front import Front, FrontPoint, point_json
from milpdesign.model.objectives import nondominated_mask
from milpdesign.report.palette import FRONT_COLOURS, mix_markers, planner_colours

AXIS_LABELS = {"cost_usd": "total cost (USD)", "energy_wh": "total energy (Wh)", "time_s": "mission time (s)"}
LEGEND_ROW_IN = 0.24  # height of one legend row under the panels
PROJECTIONS = (("cost_usd", "time_s"), ("cost_usd", "energy_wh"), ("time_s", "energy_wh"))


@functools.cache
def pyplot():
    """``matplotlib.pyplot`` on the headless Agg backend, imported on the first figure drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def __getattr__(name: str):
    if name == "plt":  # ``figures.plt``: pyplot, loaded on first use
        return pyplot()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
    plt = pyplot()
    single = len(fronts) == 1 and colour_by_planner
    planners = sorted({p.planner for f in fronts.values() for p in f.points})
    colour_of = planner_colours(planners)
    mixes = sorted({fleet_mix(p) for f in fronts.values() for p in f.points}, key=lambda m: (len(m), m))
    marker_of = mix_markers(mixes)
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
                c = colour_of[p.planner] if single else colour
                marker = marker_of[fleet_mix(p)]
                # a hollow marker's outline carries the colour; a filled one gets a thin dark rim
                ax.scatter(x, y, color=c, marker=marker.matplotlib, s=36, facecolor=c if marker.filled else "none",
                           edgecolor="k" if marker.filled else c, linewidth=0.3 if marker.filled else 1.1,
                           alpha=0.85, zorder=3)
        ax.set_xlabel(AXIS_LABELS[xk])
        ax.set_ylabel(AXIS_LABELS[yk])
        ax.grid(alpha=0.3)
    if single:
        colours = [plt.Line2D([], [], color=colour_of[pl], marker="o", ls="", label=pl) for pl in planners]
    else:
        colours = [plt.Line2D([], [], color=FRONT_COLOURS[i % len(FRONT_COLOURS)], marker="o", ls="", label=lbl)
                   for i, lbl in enumerate(fronts)]
    markers = [plt.Line2D([], [], color="grey", marker=marker_of[m].matplotlib, ls="", label=" + ".join(m),
                          markerfacecolor="grey" if marker_of[m].filled else "none") for m in mixes]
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
    if annotate:  # placed once the layout is final: label boxes are measured where they are drawn
        for ax, (xk, yk) in zip(axes[0], projections):
            place_labels(ax, _merged_labels(annotate, xk, yk))
    return _save(fig, path, digest)


# Label offsets tried around a point, in points: rings of growing radius, each from the upper right
# round the compass; the first whose box meets no label placed before, stays inside the axes and
# covers no marker wins (a covered marker weighs less than a clash: crowded panels still place).
_LABEL_RINGS_PT = (9.0, 18.0, 30.0, 45.0, 62.0)
_LABEL_DIRECTIONS = ((1, 1), (1, -1), (-1, 1), (-1, -1), (0, 1), (0, -1), (1, 0), (-1, 0))
LABEL_PAD_PT = 1.5  # white box around a label's text
_CLASH = 100  # a label over another or beyond the axes counts as this many covered markers


def _merged_labels(annotate: dict[str, FrontPoint], xk: str, yk: str) -> list[tuple[str, tuple[float, float]]]:
    """One label per distinct point of the panel: the names of picks that coincide joined."""
    out: dict[tuple[float, float], list[str]] = {}
    for name, p in annotate.items():
        out.setdefault((getattr(p, xk), getattr(p, yk)), []).append(name)
    return [(", ".join(names), xy) for xy, names in out.items()]


def label_box(annotation, renderer):
    """The display-space box of an annotation's text with its white box (not its leader line)."""
    from matplotlib.text import Text
    annotation.update_positions(renderer)
    pad_px = LABEL_PAD_PT * annotation.figure.dpi / 72.0
    return Text.get_window_extent(annotation, renderer).padded(pad_px)


def place_labels(ax, labels: list[tuple[str, tuple[float, float]]]) -> list:
    """Annotate each (text, (x, y)) on ``ax`` with a leader line, at the first offset (rings and
    directions above) whose box overlaps no box placed before, lies inside the axes and covers no
    marker; when none does, at the candidate with the fewest clashes (labels and the axes' edge
    weigh ``_CLASH`` markers). Returns the annotations. O(labels x candidates x (labels + markers))."""
    renderer = ax.figure.canvas.get_renderer()
    inside = ax.get_window_extent(renderer)
    offsets = [c.get_offsets() for c in ax.collections if len(c.get_offsets())]
    markers = ax.transData.transform(np.vstack(offsets)) if offsets else np.empty((0, 2))
    placed, out = [], []
    for text, xy in labels:
        ann = ax.annotate(text, xy, xytext=(0, 0), textcoords="offset points", fontsize=8, zorder=4,
                          arrowprops={"arrowstyle": "-", "lw": 0.6, "shrinkA": 0, "shrinkB": 2},
                          bbox={"boxstyle": f"square,pad={LABEL_PAD_PT / 8:g}", "fc": "white", "ec": "none",
                                "alpha": 0.8})
        ann.set_in_layout(False)
        best = None
        for radius in _LABEL_RINGS_PT:
            for dx, dy in _LABEL_DIRECTIONS:
                norm = (dx * dx + dy * dy) ** 0.5
                ann.xyann = (radius * dx / norm, radius * dy / norm)
                ann.set_ha({1: "left", -1: "right", 0: "center"}[dx])
                ann.set_va({1: "bottom", -1: "top", 0: "center"}[dy])
                box = label_box(ann, renderer)
                covered = int(np.count_nonzero((markers[:, 0] >= box.x0) & (markers[:, 0] <= box.x1)
                                               & (markers[:, 1] >= box.y0) & (markers[:, 1] <= box.y1)))
                overlapping = sum(box.overlaps(other) for other in placed) + (not _contains(inside, box))
                clashes = _CLASH * overlapping + covered
                if best is None or clashes < best[0]:
                    best = (clashes, ann.xyann, ann.get_ha(), ann.get_va())
                if clashes == 0:
                    break
            if best[0] == 0:
                break
        _, ann.xyann, ha, va = best
        ann.set_ha(ha)
        ann.set_va(va)
        placed.append(label_box(ann, renderer))
        out.append(ann)
    return out


def _contains(outer, inner) -> bool:
    return outer.x0 <= inner.x0 and inner.x1 <= outer.x1 and outer.y0 <= inner.y0 and inner.y1 <= outer.y1


DIGEST_KEY = "milpdesign-inputs"  # the PNG text chunk holding a figure's inputs digest
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """The report package's source and matplotlib's version: what draws the figures (the version
    from the package metadata, so checking a digest does not import matplotlib)."""
    h = hashlib.sha256(version("matplotlib").encode())
    for source in sorted(Path(__file__).parent.glob("*.py")):
        h.update(source.read_bytes())
    return h.hexdigest()


def inputs_digest(kind: str, *inputs) -> str:
    """Digest of a figure's kind and inputs (JSON values; anything else by ``str``) and of the
    drawing code."""
    text = json.dumps([kind, *inputs], sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256((_code_digest() + text).encode()).hexdigest()


def drawn_from(path: Path | str, digest: str) -> bool:
    """True when the PNG at ``path`` was drawn from inputs with this digest: its ``tEXt`` chunk
    ``DIGEST_KEY`` (what :func:`_save` writes) holds it. Reads the chunks before the image data,
    each checked against its CRC; a missing, truncated or damaged file is not drawn from anything."""
    try:
        with open(path, "rb") as f:
            if f.read(8) != PNG_SIGNATURE:
                return False
            while True:
                length, kind = struct.unpack(">I4s", f.read(8))
                if kind in (b"IDAT", b"IEND"):  # the text chunks matplotlib writes come first
                    return False
                data, (crc,) = f.read(length), struct.unpack(">I", f.read(4))
                if len(data) != length or zlib.crc32(kind + data) != crc:
                    return False
                if kind == b"tEXt" and data.partition(b"\0")[0] == DIGEST_KEY.encode("latin-1"):
                    return data.partition(b"\0")[2] == digest.encode("latin-1")
    except (OSError, struct.error):
        return False


def _front_inputs(fronts: dict[str, Front]) -> list:
    return [[label, [point_json(p) for p in front.points]] for label, front in fronts.items()]


def _save(fig, path: Path, digest: str | None = None) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, metadata={DIGEST_KEY: digest} if digest else None)
    pyplot().close(fig)
    return path
