"""One visual vocabulary: fixed planner colours and mix markers, never repeated within a figure,
read back from the artists of the PNG figures."""
from __future__ import annotations

import itertools

import matplotlib.colors as mcolors
import numpy as np
import pytest
from matplotlib.markers import MarkerStyle

from milpdesign.model.catalog import load_catalog
from milpdesign.model.front import Front, TypeDesign, evaluate_design
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.resources import design_robot
from milpdesign.report import figures
from milpdesign.report.palette import (
    CLASS_COLOURS,
    MARKERS,
    PAPER_MIXES,
    PLANNER_COLOURS,
    SCATTER3D_MARKERS,
    class_colours,
    mix_markers,
    planner_colours,
)

CATALOG = load_catalog()


def test_known_planners_and_paper_mixes_keep_their_encoding_whatever_else_is_drawn():
    alone = planner_colours(["DARP"])
    crowd = planner_colours(["MRTA", "DARP", "my planner", "AGD-W"])
    assert alone["DARP"] == crowd["DARP"] == PLANNER_COLOURS["DARP"]
    assert mix_markers([("aerial_l",)])[("aerial_l",)] == mix_markers(PAPER_MIXES)[("aerial_l",)] == MARKERS[1]


@pytest.mark.parametrize("n_types", [3, 4])
def test_markers_never_repeat_within_a_figure(n_types):
    types = ["aerial_m", "aerial_l", "ground", "rover"][:n_types]
    mixes = [m for k in range(1, n_types + 1) for m in itertools.combinations(types, k)]
    assert len(mixes) <= len(MARKERS)
    markers = mix_markers(mixes)
    drawn = {(m.matplotlib, m.filled) for m in markers.values()}  # a hollow circle is not a filled one
    assert len(drawn) == len({m.plotly for m in markers.values()}) == len(mixes)
    # a page with a 3-D scatter: seven symbols, never shared while a figure has at most seven mixes
    in_3d = mix_markers(mixes[:7], scatter3d=True)
    assert len(set(in_3d.values())) == len(in_3d) and set(in_3d.values()) <= set(MARKERS[:SCATTER3D_MARKERS])


def test_unknown_planners_get_distinct_spare_colours():
    names = [f"P{i}" for i in range(8)]
    colours = planner_colours(names)
    assert len(set(colours.values())) == len(names)
    assert not set(colours.values()) & set(PLANNER_COLOURS.values())


def test_phase_classes_keep_their_colour_across_diagrams():
    a = class_colours(["aerial_m only", "aerial_m + ground", "ground only"])
    b = class_colours(["aerial_m + ground", "aerial_l + ground", "aerial_m only"])
    assert a["aerial_m only"] == b["aerial_m only"] and a["aerial_m + ground"] == b["aerial_m + ground"]
    designs = class_colours([f"AGD: {i} ground V1" for i in range(1, 12)], "design")
    assert len(set(designs.values())) == 11 and set(designs.values()) <= set(CLASS_COLOURS)
    assert class_colours(["MRTA", "AGD"], "planner") == {"MRTA": PLANNER_COLOURS["MRTA"], "AGD": PLANNER_COLOURS["AGD"]}


def _front() -> Front:
    """Every planner x mix once, on a staircase (all nondominated)."""
    points = []
    for i, (planner, mix) in enumerate(itertools.product(["AGD", "DARP", "MRTA", "DARP-W"],
                                                         [("aerial_m",), ("ground",), ("aerial_l", "ground")])):
        types = {t: TypeDesign(1 if t in mix else 0, "V1" if t in mix else "",
                               design_robot(CATALOG, t, "V1", 20.0 + i).battery if t in mix else "",
                               20.0 + i if t in mix else 0.0) for t in CATALOG.robot_types}
        points.append(evaluate_design(CATALOG, planner, types, 1000.0 - 10 * i))
    return Front(OBJECTIVES, points)


def _path_key(marker: str):
    style = MarkerStyle(marker)
    return np.round(style.get_path().transformed(style.get_transform()).vertices, 6).tolist()


def test_front_figure_artists_use_the_palette(tmp_path, monkeypatch):
    front = _front()
    drawn = []
    real = figures.plt.Axes.scatter

    def spy(ax, x, y, **kw):
        drawn.append(kw)
        return real(ax, x, y, **kw)

    monkeypatch.setattr(figures.plt.Axes, "scatter", spy)
    figures.plot_front_projections({"f": front}, tmp_path / "f.png")
    colours = planner_colours(sorted({p.planner for p in front.points}))
    markers = mix_markers(figures.fleet_mix(p) for p in front.points)
    per_panel = len(front.points)
    assert len(drawn) == 3 * per_panel
    for kw, p in zip(drawn, front.points * 3):
        assert mcolors.to_hex(kw["color"]) == colours[p.planner]
        assert _path_key(kw["marker"]) == _path_key(markers[figures.fleet_mix(p)].matplotlib)
