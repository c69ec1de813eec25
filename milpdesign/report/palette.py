"""One visual vocabulary for every figure and page: a colour per planner, a marker per fleet mix,
a colour per phase class, a colour per robot of a fleet.

The PNGs (matplotlib), the explorer page (plotly) and the phase diagrams all read these, so a
planner, a fleet mix or a phase class looks the same wherever it is drawn:

- planners: the paper's and the heterogeneity-aware ones have fixed colours; any other planner
  takes a spare colour, never one already used in the same figure;
- fleet mixes (which robot types a fleet contains): the paper's seven mixes have fixed markers;
  a mix with a catalog's own types takes the next marker not used by another mix of the figure,
  so two mixes never share a marker within one figure (up to ``len(MARKERS)`` mixes); a page
  with a 3-D scatter draws from the first ``SCATTER3D_MARKERS``, the paper's mixes' own;
- phase classes: a fleet-mix class has its mix's colour, a planner class its planner's, any
  other class (exact designs) a colour chosen by a checksum of its name and probed until unused
  in that diagram.

Plain data and functions: no plotting library is imported here.

>>> planner_colours(["MRTA", "AGD"])["MRTA"] == PLANNER_COLOURS["MRTA"]
True
>>> markers = mix_markers([("aerial_l",), ("rover",), ("aerial_m", "rover")])
>>> markers[("aerial_l",)].plotly, len(set(markers.values()))
('circle-open', 3)
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass

PLANNER_COLOURS = {"AGD": "#1f77b4", "DARP": "#ff7f0e", "MRTA": "#2ca02c", "DARP-W": "#d62728",
                   "AGD-W": "#9467bd"}
SPARE_COLOURS = ("#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#393b79", "#637939", "#8c6d31",
                 "#843c39", "#7b4173")
# Several fronts in one figure (e.g. a comparison): a colour per front, in order.
FRONT_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b")
# Robots of one fleet in trajectory and plan figures, by fleet index.
ROBOT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                 "#bcbd22", "#17becf")


@dataclass(frozen=True)
class Marker:
    """One marker in every library: matplotlib's code (drawn hollow when not ``filled``), plotly's
    symbol and a text glyph for legends in HTML."""

    matplotlib: str
    plotly: str
    glyph: str
    filled: bool = True


MARKERS = (
    # the seven symbols plotly's 3-D scatter draws (as text glyphs; its 'x' is an emoji that
    # headless browsers show as an empty box): the paper's mixes, so both views of a page agree
    Marker("o", "circle", "\u25CF"),
    Marker("o", "circle-open", "\u25CB", filled=False),
    Marker("s", "square", "\u25A0"),
    Marker("D", "diamond", "\u25C6"),
    Marker("P", "cross", "\u271A"),
    Marker("s", "square-open", "\u25A1", filled=False),
    Marker("D", "diamond-open", "\u25C7", filled=False),
    Marker("^", "triangle-up", "\u25B2"),
    Marker("X", "x", "\u2716"),
    Marker("*", "star", "\u2605"),
    Marker("v", "triangle-down", "\u25BC"),
    Marker("<", "triangle-left", "\u25C0"),
    Marker(">", "triangle-right", "\u25B6"),
    Marker("p", "pentagon", "\u2B1F"),
    Marker("h", "hexagon", "\u2B22"),
)
SCATTER3D_MARKERS = 7  # MARKERS[:7] are drawn alike by matplotlib, plotly's 2-D and its 3-D scatter
# The paper's fleet mixes, each with the marker of the same position in MARKERS.
PAPER_MIXES = (("aerial_m",), ("aerial_l",), ("ground",), ("aerial_m", "aerial_l"), ("aerial_m", "ground"),
               ("aerial_l", "ground"), ("aerial_m", "aerial_l", "ground"))
# Phase classes beyond mixes and planners (exact designs): tab20's colours, darker half first.
CLASS_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                 "#bcbd22", "#17becf", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5", "#c49c94",
                 "#f7b6d2", "#c7c7c7", "#dbdb8d", "#9edae5")
MIX_COLOURS = dict(zip(PAPER_MIXES, CLASS_COLOURS))


def _probe(preferred: int, used: set, n: int) -> int:
    """``preferred``, or the next index after it (cyclically) not in ``used`` (``preferred`` if all are)."""
    for step in range(n):
        index = (preferred + step) % n
        if index not in used:
            return index
    return preferred % n


def _checksum(name: str) -> int:
    return zlib.crc32(name.encode())


def planner_colours(planners) -> dict[str, str]:
    """Colour per planner of one figure: fixed for the known planners, spare colours (by name,
    never repeated within the figure) for others."""
    out = {p: PLANNER_COLOURS[p] for p in planners if p in PLANNER_COLOURS}
    used: set = set()
    for planner in sorted(p for p in dict.fromkeys(planners) if p not in PLANNER_COLOURS):
        index = _probe(_checksum(planner), used, len(SPARE_COLOURS))
        used.add(index)
        out[planner] = SPARE_COLOURS[index]
    return out


def mix_markers(mixes, *, scatter3d: bool = False) -> dict[tuple, Marker]:
    """Marker per fleet mix (a tuple of robot types) of one figure: the paper's mixes fixed, any
    other mix a spare marker chosen by a checksum of its name and probed until no other mix of the
    figure has it (the paper's markers stay theirs while spare ones remain). ``scatter3d``: only
    the ``SCATTER3D_MARKERS`` a 3-D scatter draws, the paper's mixes still theirs; other mixes take
    those no mix of the figure has, and share one when more than that many mixes are drawn."""
    pool = MARKERS[:SCATTER3D_MARKERS] if scatter3d else MARKERS
    mixes = list(dict.fromkeys(tuple(m) for m in mixes))
    out = {m: pool[PAPER_MIXES.index(m)] for m in mixes if m in PAPER_MIXES}
    used = {PAPER_MIXES.index(m) for m in out}
    reserved = set(range(len(PAPER_MIXES)))
    n_spare = len(pool) - len(PAPER_MIXES)
    for mix in sorted((m for m in mixes if m not in PAPER_MIXES), key=lambda m: (len(m), m)):
        taken = used | reserved if len(used | reserved) < len(pool) else used
        checksum = _checksum(" + ".join(mix))
        preferred = len(PAPER_MIXES) + checksum % n_spare if n_spare else checksum % len(pool)
        index = _probe(preferred, taken, len(pool))
        used.add(index)
        out[mix] = pool[index]
    return out


def class_colours(classes, kind: str = "fleet-mix") -> dict[str, str]:
    """Colour per phase class of one diagram (classes as ``phase.classify_design`` names them:
    ``aerial_m only``, ``aerial_m + ground``, a planner, or ``planner: fleet``); a class keeps its
    colour in every diagram where it is a paper mix or a planner."""
    out, used = {}, set()
    for name in classes:
        mix = tuple(name.removesuffix(" only").split(" + ")) if kind == "fleet-mix" else None
        if mix in MIX_COLOURS:
            out[name] = MIX_COLOURS[mix]
        elif kind == "planner" and name in PLANNER_COLOURS:
            out[name] = PLANNER_COLOURS[name]
        else:
            continue
        used.add(out[name])
    for name in (c for c in classes if c not in out):
        index = _probe(_checksum(name), {CLASS_COLOURS.index(c) for c in used if c in CLASS_COLOURS},
                       len(CLASS_COLOURS))
        out[name] = CLASS_COLOURS[index]
        used.add(out[name])
    return out
